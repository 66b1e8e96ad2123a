"""The Python code passes ruff with the project's config (pyproject.toml)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_python_code_passes_ruff():
    ruff = Path(sys.executable).parent / "ruff"
    if not ruff.exists():
        pytest.skip(f"ruff is not installed beside {sys.executable} (python/requirements-dev.txt installs it)")
    r = subprocess.run(["bash", str(ROOT / "tools" / "lint.sh")], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "RUFF": str(ruff)})
    assert r.returncode == 0, r.stdout + r.stderr
