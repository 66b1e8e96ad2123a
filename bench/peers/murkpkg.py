"""murk.runs for the bench scripts, measuring a given murk binary.

The bench venvs (bench/peers/.venv: Mitsuba, Debian's numpy) do not install
the murk package; the package built with a binary sits beside it
(BUILD/tools/murk -> BUILD/python, as `murk sweep` finds it), so that goes
first on sys.path and MURK_BIN names the binary that murk.runs measures.
"""
import os
import pathlib
import sys


def runs_for(murk_bin):
    """The murk.runs module, with MURK_BIN = murk_bin (a path to the murk binary)."""
    binary = pathlib.Path(murk_bin).resolve()
    if not os.access(binary, os.X_OK):
        sys.exit(f"murk binary not found at {binary}; build it (cmake --build build) or pass --murk PATH")
    os.environ["MURK_BIN"] = str(binary)
    pkg = binary.parents[1] / "python"
    if (pkg / "murk").is_dir() and str(pkg) not in sys.path:
        sys.path.insert(0, str(pkg))
    try:
        from murk import runs
    except ImportError as e:
        sys.exit(f"cannot import the murk package built with {binary} (looked in {pkg}): {e}")
    return runs
