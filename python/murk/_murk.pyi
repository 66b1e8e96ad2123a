"""Type stubs for murk._murk, the compiled part of the murk package.

Arrays are numpy float32; images are (H, W, 3) / (H, W) with row 0 at the
top; VDB densities are indexed density[x, y, z].
"""
from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_F32 = npt.NDArray[np.float32]

version: str
"""murk's version (the CMake project version), e.g. "0.1.0"."""
__version__: str
"""Same as version."""

class Error(RuntimeError):
    """Any error reported by murk's C++ library (bad input file, failed render,
    I/O). The message is the library's, naming the file, JSON path, grid or voxel."""

class SceneError(Error, ValueError):
    """An invalid scene: bad JSON, unknown key, wrong value. The message names
    the source and the JSON path, e.g. '<dict>: render.spp: expected an integer >= 1'."""

class Scene:
    """A validated scene description (the JSON format of docs/scene-format.md).

    Create with Scene.load(path) or Scene.from_dict(d); change with
    scene.set("dotted.key", value). Every change is re-validated; an invalid
    change raises SceneError and leaves the scene unchanged. VDB and OBJ files
    are opened only when rendering."""

    @staticmethod
    def load(path: _Path, overrides: Union[Sequence[str], Mapping[str, Any], None] = None) -> Scene:
        """Load and validate a scene file. overrides: a list of "dotted.key=VALUE"
        strings (as the CLI's --set; VALUE parsed as JSON, else a string) or a dict
        {dotted.key: JSON-serialisable value}. Relative paths resolve against the
        file's folder. Raises SceneError."""
    @staticmethod
    def from_dict(d: Mapping[str, Any], base_dir: _Path = ".", name: str = "<dict>") -> Scene:
        """Build a scene from a dict shaped like a scene file (serialised with json
        and validated like a file). Relative paths resolve against base_dir; name
        appears in error messages. Raises SceneError."""
    def set(self, key: str, value: Any) -> None:
        """Set one setting by dotted path ("render.spp", "media.0.sigma_s"; array
        indices as numbers) to any JSON-serialisable value (numpy scalars/arrays
        accepted). Re-validates; raises SceneError (a ValueError) naming the JSON
        path and leaves the scene unchanged on error."""
    def to_dict(self) -> Dict[str, Any]:
        """The effective scene (after overrides and set()) as a dict."""
    def to_json(self) -> str:
        """The effective scene as compact JSON (the EXR header's murk:scene)."""
    def copy(self) -> Scene:
        """An independent copy."""
    def __copy__(self) -> Scene: ...
    def __deepcopy__(self, memo: Any) -> Scene: ...
    @property
    def resolution(self) -> Tuple[int, int]:
        """(width, height) in pixels; assigning sets camera.resolution."""
    @resolution.setter
    def resolution(self, value: Sequence[int]) -> None: ...
    @property
    def spp(self) -> int:
        """Samples per pixel (render.spp); assignable."""
    @spp.setter
    def spp(self, value: int) -> None: ...
    @property
    def integrator(self) -> str:
        """"path" or "photon" (render.integrator); assignable."""
    @integrator.setter
    def integrator(self, value: str) -> None: ...
    @property
    def seed(self) -> int:
        """Random seed (render.seed); assignable."""
    @seed.setter
    def seed(self, value: int) -> None: ...
    @property
    def source(self) -> str:
        """The scene file's name as given, or '<dict>'; used in messages."""
    @property
    def base_dir(self) -> str:
        """Folder that relative file paths resolve against."""

class RenderResult:
    """The outcome of render()."""

    @property
    def beauty(self) -> _F32:
        """float32 (H, W, 3), linear RGB, row 0 at the top."""
    @property
    def alpha(self) -> _F32:
        """float32 (H, W): 1 on surfaces, else 1 - transmittance."""
    @property
    def passes(self) -> Dict[str, _F32]:
        """Named image passes; for now {"beauty": ..., "alpha": ...}."""
    @property
    def stats(self) -> Dict[str, Any]:
        """Every statistic of the render, as the EXR header's murk:stats:*
        attributes hold them, as numbers: samples, rays, camera_paths,
        scatter_events, tracking_steps, flights, nan_samples, march_halvings,
        cache_lookups, pixel_samples_max, passes, passes_discarded, threads,
        *_seconds, samples_per_second, peak_rss_bytes, media_memory_bytes,
        photons.* (photon integrator); the distributions march_steps and
        photons_per_lookup as NAME_count, _mean, _min, _max, _sum
        (docs/statistics.md)."""
    @property
    def stats_json(self) -> str:
        """The statistics with kind, unit and description: the JSON text
        `murk render --stats-json` writes."""
    @property
    def settings(self) -> Dict[str, Any]:
        """Every setting that shaped the image: integrator, spp, max_depth,
        seed, resolution [w, h], and the integrator's effective settings."""
    @property
    def metadata(self) -> Dict[str, str]:
        """The murk:* EXR header attributes the CLI writes for this render."""
    def write_exr(self, path: _Path) -> None:
        """Write beauty + alpha + metadata as a float RGBA EXR, like `murk render -o`."""

def render(scene: Scene, threads: int = 0, progress: bool = False, passes: bool = False, crop: Optional[Tuple[int, int, int, int]] = None) -> RenderResult:
    """Render scene. threads: 0 = all cores (the image does not depend on it);
    progress: progress bar on stderr. Same scene + seed give the same pixels as
    `murk render`. Releases the GIL; Ctrl-C (SIGINT) stops the render and raises
    KeyboardInterrupt. Raises Error (e.g. missing VDB file)."""

def write_exr(
    path: _Path,
    rgb: npt.ArrayLike,
    alpha: Optional[npt.ArrayLike] = None,
    metadata: Optional[Mapping[str, Any]] = None,
) -> None:
    """Write an image atomically. rgb (H, W, 3), alpha optional (H, W), both
    converted to float32. metadata keys become EXR string attributes (non-str
    values stored as JSON). .exr = linear float; .png = sRGB preview (no
    metadata). Raises Error."""

def compare_exr(a: _Path, b: _Path) -> Dict[str, Any]:
    """Metrics of image a against reference b as `murk compare --json` gives
    them (width, height, rmse, relmse, mae, ssim, mean_a, mean_b,
    nonfinite_a, nonfinite_b, rmse_noise_corrected, relmse_noise_corrected:
    None unless b has murk reference's per-pixel "noise" layer), without
    FLIP. Raises Error on size mismatch."""

def unfinished_output(path: _Path) -> Optional[str]:
    """Why an existing output would not count as done (missing, truncated,
    corrupt, a checkpoint), or None when it reads back as a finished image:
    the test --skip-existing makes."""

def read_exr(path: _Path) -> Tuple[_F32, Optional[_F32], Dict[str, str]]:
    """Read an image as linear float: (rgb (H, W, 3), alpha (H, W) or None,
    metadata: every header attribute as str)."""

def vdb_info(path: _Path) -> List[Dict[str, Any]]:
    """The grids of a VDB file: dicts with name, type, class, active_voxels,
    index_min, index_max, world_min, world_max, voxel_size, value_range
    ((min, max) or None), background, memory_bytes."""

def write_vdb(
    path: _Path,
    density: npt.ArrayLike,
    voxel_size: float,
    origin: Sequence[float] = (0.0, 0.0, 0.0),
    grid: str = "density",
    half: bool = False,
) -> None:
    """Write a 3-D array indexed density[x, y, z] as a sparse float fog-volume
    grid: voxel (x, y, z) is centred at origin + voxel_size * (x, y, z); zeros
    stay inactive. half: 16-bit floats on disk. Atomic."""


def read_vdb(path: Union[str, "os.PathLike[str]"], grid: str = "density") -> Tuple[np.ndarray, Tuple[int, int, int], np.ndarray]:
    """Read a scalar grid densely: (density[x, y, z] float32, index_min, 4x4 index-to-world)."""
    ...
