"""murk: a renderer for smoke, clouds and other participating media in OpenVDB grids.

The compiled extension ``murk._murk`` does the work; this package re-exports
it and adds :class:`Medium`, a convenience for media made from numpy arrays.
See docs/python.md for a tutorial.

    >>> import murk
    >>> scene = murk.Scene.load("scenes/cloud.json", overrides={"render.spp": 4})
    >>> result = murk.render(scene)
    >>> result.beauty.shape          # (height, width, 3), float32
"""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from typing import Any, Dict, Optional, Sequence, Union

from . import _murk
from ._murk import (  # noqa: F401  (re-exports)
    Error,
    RenderResult,
    Scene,
    SceneError,
    compare_exr,
    read_exr,
    read_vdb,
    reference,
    render,
    unfinished_output,
    vdb_info,
    write_exr,
    write_vdb,
)

from .preview_png import repr_png as _repr_png  # noqa: E402

# Jupyter shows a RenderResult as its sRGB preview (the same tone mapping as
# the CLI's --preview PNG).
RenderResult._repr_png_ = _repr_png

_scene_load_json = Scene.load


def _scene_load(path: "PathLike", overrides: Any = None) -> Scene:
    """Load and validate a scene file: murk JSON, or a USD stage (.usd, .usda,
    .usdc, .usdz; converted at its start time code through murk.usd, which
    needs usd-core). overrides: as for the JSON form."""
    if str(os.fspath(path)).lower().endswith((".usd", ".usda", ".usdc", ".usdz")):
        from .usd import scene_from_usd
        return scene_from_usd(path, overrides=overrides)
    return _scene_load_json(path, overrides)


Scene.load = staticmethod(_scene_load)

from .sequence import has_frame_pattern, parse_frames, render_sequence, scene_for_frame, substitute_frame  # noqa: E402

version: str = _murk.version
__version__: str = _murk.__version__

__all__ = [
    "Error",
    "Medium",
    "RenderResult",
    "Scene",
    "SceneError",
    "compare_exr",
    "read_exr",
    "read_vdb",
    "reference",
    "render",
    "render_sequence",
    "unfinished_output",
    "scene_for_frame",
    "substitute_frame",
    "parse_frames",
    "has_frame_pattern",
    "vdb_info",
    "version",
    "write_exr",
    "write_vdb",
]

PathLike = Union[str, "os.PathLike[str]"]

_temp_dir: Optional[str] = None


def _managed_temp_dir() -> str:
    """A folder for VDB files murk writes on the user's behalf, removed at exit."""
    global _temp_dir
    if _temp_dir is None or not os.path.isdir(_temp_dir):
        _temp_dir = tempfile.mkdtemp(prefix="murk-media-")
        atexit.register(shutil.rmtree, _temp_dir, True)
    return _temp_dir


class Medium:
    """Helpers that make entries for a scene's ``media`` list."""

    @staticmethod
    def from_numpy(
        density: Any,
        voxel_size: float,
        origin: Sequence[float] = (0.0, 0.0, 0.0),
        path: Optional[PathLike] = None,
        sigma_a: Any = 0.0,
        sigma_s: Any = 1.0,
        density_scale: float = 1.0,
        phase: Optional[Dict[str, Any]] = None,
        grid: str = "density",
        half: bool = False,
        **extra: Any,
    ) -> Dict[str, Any]:
        """Write ``density`` as a VDB file and return the scene dict of a ``vdb`` medium.

        The grid goes through a file on disk: murk's renderer reads media only
        from OpenVDB files, so the array is written with :func:`write_vdb`
        (indexed ``density[x, y, z]``, voxel centres at
        ``origin + voxel_size * (x, y, z)``; zeros stay inactive, i.e. the
        grid is sparse) and the returned dict names that file. With
        ``path=None`` the file goes to a temporary folder that this process
        removes at exit (so a scene using it cannot be rendered by another
        process later); give ``path`` to keep it.

        sigma_a, sigma_s: absorption/scattering per unit density (a number or
        [r, g, b]); density_scale multiplies the grid; phase e.g.
        ``{"type": "hg", "g": 0.5}``; further keyword arguments (e.g.
        ``transform``) are copied into the dict unchanged.

        Returns e.g. ``{"type": "vdb", "file": "/tmp/.../medium-0.vdb",
        "grid": "density", "sigma_a": 0.0, "sigma_s": 1.0, "density_scale": 1.0}``,
        to be appended to ``scene_dict["media"]`` (or set with
        ``scene.set("media", [...])``).
        """
        if path is None:
            folder = _managed_temp_dir()
            fd, tmp = tempfile.mkstemp(prefix="medium-", suffix=".vdb", dir=folder)
            os.close(fd)
            path = tmp
        path = os.path.abspath(os.fspath(path))
        write_vdb(path, density, voxel_size, origin=tuple(origin), grid=grid, half=half)
        d: Dict[str, Any] = {
            "type": "vdb",
            "file": path,
            "grid": grid,
            "sigma_a": _plain(sigma_a),
            "sigma_s": _plain(sigma_s),
            "density_scale": float(density_scale),
        }
        if phase is not None:
            d["phase"] = dict(phase)
        d.update(extra)
        return d


def _plain(v: Any) -> Any:
    """numpy scalars/arrays -> Python numbers/lists (JSON-friendly)."""
    return v.tolist() if hasattr(v, "tolist") else v
