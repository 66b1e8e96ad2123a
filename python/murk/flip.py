"""FLIP (NVIDIA's perceptual image difference) of a render against a reference.

HDR-FLIP (Andersson et al. 2021) through the ``flip-evaluator`` package, on
linear RGB: the mean over pixels of the per-pixel FLIP error, 0 for identical
images, at FLIP's default viewing condition (67 pixels per degree) and the
exposure range it derives from the reference. ``murk compare`` runs
``python -m murk.flip A.exr B.exr`` and reads one line: ``ok VALUE`` or
``unavailable REASON``.
"""
from __future__ import annotations

import sys
from typing import Optional

import numpy as np

INSTALL_HINT = "pip install flip-evaluator"


def available() -> Optional[str]:
    """None when FLIP can be computed, else why not."""
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        return f"flip-evaluator is not installed for {sys.executable} ({INSTALL_HINT})"
    return None


def flip_error(test: np.ndarray, reference: np.ndarray) -> float:
    """Mean HDR-FLIP of ``test`` against ``reference`` (H x W x 3 linear float arrays of the same shape)."""
    import flip_evaluator

    if test.shape != reference.shape:
        raise ValueError(f"image shapes differ: {test.shape} against {reference.shape}")
    if not (np.isfinite(test).all() and np.isfinite(reference).all()):
        raise ValueError("non-finite pixel values")
    # FLIP wants non-negative, C-contiguous float32 HxWx3.
    t = np.ascontiguousarray(np.maximum(test[..., :3], 0), dtype=np.float32)
    r = np.ascontiguousarray(np.maximum(reference[..., :3], 0), dtype=np.float32)
    _, mean, _ = flip_evaluator.evaluate(r, t, "HDR", applyMagma=False)
    return float(mean)


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m murk.flip TEST.exr REFERENCE.exr", file=sys.stderr)
        return 2
    why = available()
    if why:
        print("unavailable " + why)
        return 0
    try:
        from ._murk import read_exr

        a, b = read_exr(args[0])[0], read_exr(args[1])[0]
        print(f"ok {flip_error(a, b):.9g}")
    except Exception as e:  # noqa: BLE001 - reported to the caller in one line
        print(f"unavailable {args[0]} against {args[1]}: {e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
