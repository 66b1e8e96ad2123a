"""`murk preview FILE.vdb`: a sensible image of any VDB cache with no scene file.

The scene it builds (and can write with --write-scene for editing):
- the medium: the file's `density` grid (else its first scalar grid with
  active voxels), sigma_s 0.95 and sigma_a 0.05 per unit density (albedo 0.95,
  sigma_t 1), and a density_scale chosen so that the optical depth through
  the thickest part, seen along the view, is about 4 (printed, so the user can
  keep it): tau_max = max over voxel columns along the view axis of
  sum(density) * voxel length, density_scale = 4 / tau_max. For the
  three-quarter view the larger of the two horizontal axes' maxima is used.
- the camera: framed on the world bounding box of the active voxels that
  hold more than 1e-3 of the maximum (every corner
  inside the frustum, 8% margin), from the front (+z), the side (+x), the top
  (+y) or a three-quarter view (azimuth 40 degrees, elevation 15 degrees, the
  default); y is up unless --up z.
- a sun (directional light from the upper left, behind the camera) and a sky
  (constant blue-grey environment), and a grey diffuse ground plane just under
  the bounding box.
- grids of the usual names (flame/heat, temperature; vel/velocity with
  velocity unless --no-motion-blur) become the medium's emission and velocity when this build's
  scene parser accepts the keys of format 1.1 (checked by validating a scene that uses them; where the
  parser does not, the grids are listed as unused and the preview is the
  density alone).

The render is the unbiased path tracer at a small size (400x300, 32 spp,
max_depth 24), a few seconds on two cores for the caches tested.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

import murk

TARGET_OPTICAL_DEPTH = 4.0
VIEWS = ("3q", "front", "side", "top")

EMISSION_NAMES = ("flame", "heat", "fire", "emission")
TEMPERATURE_NAMES = ("temperature", "temp")
VELOCITY_NAMES = ("vel", "velocity", "v")

def _norm(v: Sequence[float]) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _scalar_grid(info: List[Dict[str, Any]], name: Optional[str]) -> Dict[str, Any]:
    scalar = [g for g in info if g["type"].split()[0] in ("float", "double", "half")]
    if name is not None:
        for g in info:
            if g["name"] == name:
                if g not in scalar:
                    raise murk.Error(f"grid \"{name}\" is of type {g['type']}; preview needs a scalar grid")
                return g
        raise murk.Error(f"no grid named \"{name}\"; the file has: {', '.join(g['name'] for g in info)}")
    for g in scalar:
        if g["name"] == "density" and g["active_voxels"] > 0:
            return g
    for g in scalar:
        if g["active_voxels"] > 0:
            return g
    raise murk.Error("no scalar grid with active voxels (grids: "
                     + ", ".join(f"{g['name']} ({g['type']})" for g in info) + ")")


def _find(info: List[Dict[str, Any]], names: Sequence[str], vector: bool) -> Optional[str]:
    for want in names:
        for g in info:
            is_vec = g["type"].startswith("vec3")
            if g["name"].lower() == want and is_vec == vector and g["active_voxels"] > 0:
                return g["name"]
    return None


def parser_accepts(medium_extra: Dict[str, Any], camera_extra: Optional[Dict[str, Any]] = None) -> bool:
    """True when this build's scene parser accepts the given keys (format 1.1
    emission / velocity / shutter), checked by validating a tiny scene.
    Validation opens no file, so the path need not exist."""
    medium = {"type": "vdb", "file": "probe.vdb", "grid": "density"}
    medium.update(medium_extra)
    camera = {"position": [0, 0, 3], "look_at": [0, 0, 0]}
    camera.update(camera_extra or {})
    try:
        murk.Scene.from_dict({"camera": camera, "media": [medium]})
        return True
    except murk.SceneError:
        return False


def column_optical_depth(density: np.ndarray, index_to_world: np.ndarray, axis: int) -> float:
    """max over voxel columns along index axis `axis` of sum(density) * voxel
    length along that axis (world units): the optical depth at density_scale 1,
    sigma_t 1 (a Riemann sum of the integral of density along the column)."""
    length = float(np.linalg.norm(np.asarray(index_to_world)[:3, axis]))
    if density.size == 0:
        return 0.0
    return float(density.sum(axis=axis, dtype=np.float64).max()) * length


def view_axes(view: str, up_axis: str) -> Tuple[np.ndarray, np.ndarray, List[int]]:
    """(direction from the target towards the camera, camera up, index axes
    whose columns the view looks along) for a y-up or z-up world."""
    if view == "front":
        d, axes = np.array([0.0, 0.0, 1.0]), [2]
    elif view == "side":
        d, axes = np.array([1.0, 0.0, 0.0]), [0]
    elif view == "top":
        d, axes = np.array([0.0, 1.0, 0.0]), [1]
    elif view == "3q":
        az, el = math.radians(40.0), math.radians(15.0)
        d, axes = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)]), [0, 2]
    else:
        raise ValueError(f"unknown view {view!r}; use one of {', '.join(VIEWS)}")
    up = np.array([0.0, 0.0, -1.0]) if view == "top" else np.array([0.0, 1.0, 0.0])
    if up_axis == "z":  # rotate y-up to z-up: (x, y, z) -> (x, -z, y)... keep right-handed
        rot = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
        d, up = rot @ d, rot @ up
        axes = [{0: 0, 1: 2, 2: 1}[a] for a in axes]
    return d, up, axes


def visible_bounds(density: np.ndarray, index_to_world: np.ndarray, index_min: Sequence[int],
                   rel_threshold: float = 1e-3):
    """World bounding box of the voxels whose value exceeds rel_threshold x the
    maximum (active voxels that hold ~0, as simulation caches have in
    abundance, do not count), grown by half a voxel (a voxel's value sits at
    its centre); (None, None) for an all-zero grid."""
    vmax = float(density.max()) if density.size else 0.0
    if not vmax > 0:
        return None, None
    idx = np.argwhere(density > rel_threshold * vmax)
    lo = idx.min(axis=0) + np.asarray(index_min) - 0.5
    hi = idx.max(axis=0) + np.asarray(index_min) + 0.5
    m = np.asarray(index_to_world, float)
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    w = (m @ corners.T).T[:, :3]
    return w.min(axis=0), w.max(axis=0)


def frame_camera(bmin: np.ndarray, bmax: np.ndarray, toward_cam: np.ndarray, up: np.ndarray,
                 fov_deg: float, aspect: float, margin: float = 1.08) -> Tuple[np.ndarray, np.ndarray]:
    """Camera position and look-at point such that every corner of the box is
    inside the frustum (pinhole, vertical fov, width/height = aspect)."""
    c = 0.5 * (bmin + bmax)
    fwd = -_norm(toward_cam)
    right = _norm(np.cross(fwd, up))
    upv = np.cross(right, fwd)
    tv = math.tan(math.radians(fov_deg) / 2) / margin
    th = tv * aspect
    dist = 0.0
    for ix in (0, 1):
        for iy in (0, 1):
            for iz in (0, 1):
                p = np.array([(bmin, bmax)[ix][0], (bmin, bmax)[iy][1], (bmin, bmax)[iz][2]]) - c
                x, y, z = p @ right, p @ upv, p @ fwd
                # depth of the corner is dist + z; need |x| <= th * depth, |y| <= tv * depth
                dist = max(dist, abs(x) / th - z, abs(y) / tv - z)
    half_diag = 0.5 * float(np.linalg.norm(bmax - bmin))
    dist = max(dist, half_diag * 1.05)  # never inside the box
    return c - fwd * dist, c


def build_preview_scene(path: str, view: str = "3q", grid: Optional[str] = None, width: int = 400,
                        height: int = 300, spp: int = 32, up_axis: str = "y", motion_blur: bool = True) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """The preview scene dict for a VDB file and a summary of the choices made
    (density_scale, optical depth, grids used and not used)."""
    path = os.path.abspath(path)
    info = murk.vdb_info(path)
    g = _scalar_grid(info, grid)
    density, _imin, m = murk.read_vdb(path, g["name"])
    bmin, bmax = visible_bounds(density, m, _imin)
    if bmin is None:
        raise murk.Error(f"{path}: grid \"{g['name']}\" is zero everywhere; nothing to preview")
    toward, up, axes = view_axes(view, up_axis)
    tau = max(column_optical_depth(density, m, a) for a in axes)
    if not tau > 0:
        raise murk.Error(f"{path}: grid \"{g['name']}\" is zero everywhere; nothing to preview")
    scale = TARGET_OPTICAL_DEPTH / tau
    fov = 35.0
    pos, look = frame_camera(bmin, bmax, toward, up, fov, width / height)
    size = float(np.linalg.norm(bmax - bmin))
    up_i = 2 if up_axis == "z" else 1
    ground = float(bmin[up_i]) - 1e-3 * size
    centre = 0.5 * (bmin + bmax)
    half = 6.0 * size
    if up_axis == "z":
        corner = [centre[0] - half, centre[1] - half, ground]
        u, v = [2 * half, 0, 0], [0, 2 * half, 0]
        sun = _norm([-0.35, -0.45, -1.0])
    else:
        corner = [centre[0] - half, ground, centre[2] + half]
        u, v = [2 * half, 0, 0], [0, 0, -2 * half]  # cross(u, v) = +y: faces up
        sun = _norm([-0.45, -1.0, -0.35])
    medium: Dict[str, Any] = {
        "type": "vdb", "file": path, "grid": g["name"],
        "sigma_s": 0.95, "sigma_a": 0.05, "density_scale": round(scale, 6 - int(math.floor(math.log10(scale)))),
    }
    summary: Dict[str, Any] = {"grid": g["name"], "tau_at_scale_1": tau, "density_scale": medium["density_scale"],
                               "unused_grids": []}
    # Format 1.1 keys, only where the parser has them.
    flame = _find(info, EMISSION_NAMES, vector=False)
    temp = _find(info, TEMPERATURE_NAMES, vector=False)
    vel = _find(info, VELOCITY_NAMES, vector=True)
    frange = next((x.get("value_range") for x in info if x["name"] == flame), None) if flame else None
    if flame and frange is not None and not frange[1] > 0:
        summary["unused_grids"].append(f"{flame} (zero everywhere)")
        flame = None
    if flame and flame != g["name"]:
        fdens, _, fm = murk.read_vdb(path, flame)
        ftau = max(column_optical_depth(fdens, fm, a) for a in axes)
        emission: Dict[str, Any] = {"grid": flame, "scale": 1.0}
        if ftau > 0:
            # Radiance through the brightest column about 3 (the sunlit smoke
            # is about 1): eps integrated along the column = scale * ftau.
            emission["scale"] = float(f"{3.0 / ftau:.4g}")
        trange = next((x.get("value_range") for x in info if x["name"] == temp), None) if temp else None
        if temp and trange and trange[1] > 500:  # looks like kelvin
            emission["blackbody"] = {"grid": temp}
        else:
            emission["color"] = [1.0, 0.42, 0.12]
        if parser_accepts({"emission": emission}):
            medium["emission"] = emission
            summary["emission"] = emission
        else:
            summary["unused_grids"].append(f"{flame} (this build's scene format has no emission)")
    elif temp and temp != g["name"]:
        summary["unused_grids"].append(f"{temp} (temperature without a flame/heat grid is not shown)")
    shutter = [0.0, 1.0 / 48.0]  # a 180-degree shutter at 24 fps
    if vel and not motion_blur:
        summary["unused_grids"].append(f"{vel} (motion blur is off: --no-motion-blur)")
    elif vel:
        vkey = {"velocity": {"grid": vel, "scale": 1.0}}
        if parser_accepts(vkey, {"shutter": shutter}):
            medium.update(vkey)
            summary["velocity"] = vel
        else:
            summary["unused_grids"].append(f"{vel} (this build's scene format has no velocity / shutter)")
    camera: Dict[str, Any] = {"position": [float(x) for x in pos], "look_at": [float(x) for x in look],
                              "up": [float(x) for x in up], "fov": fov, "resolution": [width, height]}
    if "velocity" in medium:
        camera["shutter"] = shutter
    scene = {
        "camera": camera,
        "lights": [
            {"type": "directional", "direction": [float(x) for x in sun], "irradiance": [3.0, 2.85, 2.6]},
            {"type": "environment", "radiance": [0.14, 0.19, 0.27]},
        ],
        "materials": {"ground": {"type": "diffuse", "albedo": 0.3}},
        "shapes": [{"type": "quad", "corner": [float(x) for x in corner], "u": u, "v": v, "material": "ground"}],
        "media": [medium],
        "render": {"integrator": "path", "spp": spp, "max_depth": 24},
    }
    return scene, summary


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="murk preview", description=(
        "Render a sensible image of any VDB file with no scene: camera framed on the active voxels, sun, sky, "
        "ground plane, density scale for an optical depth of about 4 through the thickest part (printed)."))
    ap.add_argument("file", help="the .vdb file")
    ap.add_argument("-o", "--output", help="output image (.exr or .png); default FILE's name + .preview.exr "
                    "in the current folder, with a .png beside it")
    ap.add_argument("--preview", help="also write this sRGB PNG")
    ap.add_argument("--view", choices=VIEWS, default="3q", help="camera: three-quarter (default), front, side, top")
    ap.add_argument("--up", choices=("y", "z"), default="y", help="the world's up axis (Houdini: y, Blender: z)")
    ap.add_argument("--grid", help="density grid (default: 'density', else the first scalar grid)")
    ap.add_argument("--resolution", default="400x300", help="WxH (default 400x300)")
    ap.add_argument("--spp", type=int, default=None,
                    help="samples per pixel (default 32; 16 with motion blur, which costs more per sample)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--no-motion-blur", dest="motion_blur", action="store_false",
                    help="ignore the velocity grid (vel/velocity); by default it gives motion blur over a 1/48 s "
                    "shutter, which costs about 3.5x the time of a still preview")
    ap.add_argument("--motion-blur", dest="motion_blur", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--density-scale", type=float, help="use this density_scale instead of the chosen one")
    ap.add_argument("--display", metavar="HOST:PORT", help="stream the image to the tev viewer as it renders")
    ap.add_argument("--write-scene", metavar="SCENE.json", help="also write the scene for editing "
                    "(render it with murk render SCENE.json -o OUT.exr)")
    ap.add_argument("-q", "--quiet", action="store_true")
    a = ap.parse_args(argv)
    say = (lambda msg: None) if a.quiet else (lambda msg: print(f"murk preview: {msg}", file=sys.stderr))
    try:
        w, h = (int(x) for x in a.resolution.lower().split("x"))
        if w < 1 or h < 1:
            raise ValueError
    except ValueError:
        print(f"murk preview: --resolution expects WxH, got \"{a.resolution}\"", file=sys.stderr)
        return 2
    if a.spp is not None and a.spp < 1:
        print("murk preview: --spp must be >= 1", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    try:
        scene_d, summary = build_preview_scene(a.file, view=a.view, grid=a.grid, width=w, height=h,
                                               spp=a.spp or 32, up_axis=a.up, motion_blur=a.motion_blur)
        if a.spp is None and summary.get("velocity"):
            a.spp = scene_d["render"]["spp"] = 16  # keeps a blurred preview within a few seconds
        a.spp = scene_d["render"]["spp"]
        if a.density_scale is not None:
            scene_d["media"][0]["density_scale"] = a.density_scale
        scene_d["render"]["seed"] = a.seed
        ds = scene_d["media"][0]["density_scale"]
        # The one line to keep: stdout, so scripts can read it.
        print(f"density_scale {ds:g}  (grid \"{summary['grid']}\": optical depth {summary['tau_at_scale_1'] * ds:.3g} "
              f"through the thickest part along the view; {summary['tau_at_scale_1']:.4g} at scale 1)", flush=True)
        for u in summary["unused_grids"]:
            say(f"not used: {u}")
        if "emission" in summary:
            say(f"emission from grid \"{summary['emission']['grid']}\"")
        if "velocity" in summary:
            say(f"motion blur from grid \"{summary['velocity']}\" (shutter 1/48 s)")
        if a.write_scene:
            with open(a.write_scene, "w") as f:
                json.dump(scene_d, f, indent=2)
                f.write("\n")
            say(f"wrote {a.write_scene}")
        out = a.output
        png = a.preview
        if out is None:
            stem = os.path.basename(a.file)
            stem = stem[:-4] if stem.lower().endswith(".vdb") else stem
            out = stem + ".preview.exr"
            png = png or stem + ".preview.png"
        scene = murk.Scene.from_dict(scene_d, base_dir=os.getcwd(), name=f"<preview of {a.file}>")
        murk_bin = os.environ.get("MURK_BIN")
        if murk_bin and os.access(murk_bin, os.X_OK):
            # `murk preview` from the CLI: the binary that was invoked renders
            # the scene (the same EXR header as murk render; --display works).
            with tempfile.TemporaryDirectory(prefix="murk-preview-") as tmp:
                sp = os.path.join(tmp, "preview.json")
                with open(sp, "w") as f:
                    json.dump(scene_d, f)
                cmd = [murk_bin, "render", sp, "-o", out, "-q", "--threads", str(a.threads)]
                cmd += (["--preview", png] if png else []) + (["--display", a.display] if a.display else [])
                rc = subprocess.call(cmd)
            if rc != 0:
                return rc
        else:
            res = murk.render(scene, threads=a.threads)
            if out.lower().endswith(".png"):
                murk.write_exr(out, res.beauty)
            else:
                res.write_exr(out)
            if png:
                murk.write_exr(png, res.beauty)
        say(f"wrote {out}{' and ' + png if png else ''} ({w}x{h}, {a.spp} spp, "
            f"{time.monotonic() - t0:.1f} s)")
    except (murk.Error, OSError, RuntimeError, ValueError) as e:
        print(f"murk preview: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
