"""murk preview FILE.vdb: framing, density scale for optical depth ~4, ground,
sun and sky, --write-scene, on generated grids and on every VDB of the shared
third-party data (skipped where ../shared/data is absent)."""
import json
import math
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

murk = pytest.importorskip("murk")

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = pathlib.Path(os.environ.get("MURK_SHARED_DATA") or ROOT.parent / "shared" / "data")


def env():
    return dict(os.environ, MURK_PYTHON=sys.executable)


def preview(murk_bin, vdb, out, *extra):
    r = subprocess.run([murk_bin, "preview", str(vdb), "-o", str(out), *extra], capture_output=True, text=True,
                       env=env(), timeout=600)
    assert r.returncode == 0, r.stderr
    return r


def project(cam, p):
    """Pinhole projection of docs/scene-format.md: NDC x, y in [-1, 1] inside the frame."""
    pos, look = np.array(cam["position"]), np.array(cam["look_at"])
    fwd = (look - pos) / np.linalg.norm(look - pos)
    right = np.cross(fwd, cam["up"])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    w, h = cam["resolution"]
    t = math.tan(math.radians(cam["fov"]) / 2)
    d = np.asarray(p, float) - pos
    z = d @ fwd
    return (d @ right) / (z * t * w / h), (d @ up) / (z * t), z


@pytest.fixture(scope="module")
def cloud(murk_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("preview")
    vdb = d / "cloud.vdb"
    subprocess.run([murk_bin, "gen-cloud", str(vdb), "--resolution", "40"], check=True, capture_output=True)
    return vdb


@pytest.mark.parametrize("view", ["3q", "front", "side", "top"])
def test_preview_frames_scales_and_lights_a_generated_cloud(murk_bin, cloud, tmp_path, view):
    out, scene_path = tmp_path / "p.exr", tmp_path / "s.json"
    r = preview(murk_bin, cloud, out, "--view", view, "--write-scene", str(scene_path), "--resolution", "48x36",
                "--spp", "2")
    m = re.search(r"density_scale ([0-9.eE+-]+)", r.stdout)
    assert m, r.stdout
    scene = json.loads(scene_path.read_text())
    med = scene["media"][0]
    assert float(m.group(1)) == pytest.approx(med["density_scale"], rel=1e-5)
    # The optical depth through the thickest column along the view axes is 4
    # (sigma_t = sigma_s + sigma_a = 1 per unit density).
    dens, _, mat = murk.read_vdb(str(cloud))
    axes = {"3q": [0, 2], "front": [2], "side": [0], "top": [1]}[view]
    tau = max(dens.sum(axis=a, dtype=np.float64).max() * np.linalg.norm(mat[:3, a]) for a in axes)
    assert med["sigma_s"] + med["sigma_a"] == pytest.approx(1.0)
    assert tau * med["density_scale"] == pytest.approx(4.0, rel=1e-4)
    # Every corner of the active bounding box is in the frame, and the box
    # fills a good part of it.
    info = next(g for g in murk.vdb_info(str(cloud)) if g["name"] == "density")
    lo, hi = np.array(info["world_min"]), np.array(info["world_max"])
    xs, ys = [], []
    for c in [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]:
        x, y, zc = project(scene["camera"], c)
        assert zc > 0 and abs(x) <= 1 and abs(y) <= 1, (c, x, y)
        xs.append(x), ys.append(y)
    assert max(max(xs) - min(xs), max(ys) - min(ys)) > 1.2
    # Sun, sky and a ground plane facing up just under the box.
    kinds = sorted(l["type"] for l in scene["lights"])
    assert kinds == ["directional", "environment"]
    quad = scene["shapes"][0]
    assert quad["type"] == "quad" and np.cross(quad["u"], quad["v"])[1] > 0
    assert quad["corner"][1] <= lo[1]
    rgb, _, meta = murk.read_exr(out)
    assert rgb.shape == (36, 48, 3) and np.isfinite(rgb).all()
    assert meta["murk:colorspace"] == "lin_rec709_srgb"


def visible_difference(murk_bin, vdb, tmp_path, *extra):
    """Mean |difference| in the middle third between the preview and the same
    scene with the medium scaled to 0: the medium is in view and shows."""
    a, b = tmp_path / "with.exr", tmp_path / "without.exr"
    r = preview(murk_bin, vdb, a, *extra)
    preview(murk_bin, vdb, b, *extra, "--density-scale", "0")
    ia, _, _ = murk.read_exr(a)
    ib, _, _ = murk.read_exr(b)
    h, w = ia.shape[:2]
    mid = (slice(h // 3, 2 * h // 3), slice(w // 3, 2 * w // 3))
    return float(np.abs(ia[mid] - ib[mid]).mean()), ia, r


def test_preview_cloud_shows_the_medium(murk_bin, cloud, tmp_path):
    diff, img, _ = visible_difference(murk_bin, cloud, tmp_path, "--resolution", "48x36", "--spp", "4")
    assert diff > 0.05, diff


@pytest.mark.slow
def test_preview_default_output_names_and_errors(murk_bin, cloud, tmp_path):
    r = subprocess.run([murk_bin, "preview", str(cloud), "--resolution", "16x12", "--spp", "1", "-q"], cwd=tmp_path,
                       capture_output=True, text=True, env=env(), timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "cloud.preview.exr").exists() and (tmp_path / "cloud.preview.png").exists()
    r = subprocess.run([murk_bin, "preview", str(cloud), "--grid", "nope", "-o", str(tmp_path / "x.exr")],
                       capture_output=True, text=True, env=env(), timeout=300)
    assert r.returncode == 1 and "nope" in r.stderr and "density" in r.stderr
    r = subprocess.run([murk_bin, "preview", str(tmp_path / "missing.vdb")], capture_output=True, text=True,
                       env=env(), timeout=300)
    assert r.returncode == 1 and "missing.vdb" in r.stderr
    # A grid with no active voxel (scenes/generated/empty.vdb of the stability suite) has nothing to show.
    murk.write_vdb(str(tmp_path / "empty.vdb"), np.zeros((4, 4, 4), np.float32), 0.25)
    r = subprocess.run([murk_bin, "preview", str(tmp_path / "empty.vdb"), "-o", str(tmp_path / "e.exr")],
                       capture_output=True, text=True, env=env(), timeout=300)
    assert r.returncode == 1 and "no scalar grid with active voxels" in r.stderr


def test_preview_of_a_one_voxel_thick_slab(murk_bin, tmp_path):
    vdb = tmp_path / "slab.vdb"
    murk.write_vdb(str(vdb), np.ones((20, 1, 20), np.float32), 0.1)
    r = preview(murk_bin, vdb, tmp_path / "s.exr", "--view", "front", "--resolution", "16x12", "--spp", "1")
    # Columns along z hold 20 voxels of density 1, 0.1 long: tau = 2 at scale 1.
    assert "density_scale 2 " in r.stdout


def test_preview_z_up_puts_the_ground_under_z(murk_bin, cloud, tmp_path):
    s = tmp_path / "s.json"
    preview(murk_bin, cloud, tmp_path / "z.exr", "--up", "z", "--write-scene", str(s), "--resolution", "16x12",
            "--spp", "1")
    scene = json.loads(s.read_text())
    q = scene["shapes"][0]
    assert np.cross(q["u"], q["v"])[2] > 0 and scene["camera"]["up"][2] == 1.0


SHARED_VDBS = sorted(SHARED.rglob("*.vdb")) if SHARED.is_dir() else []


@pytest.mark.skipif(not SHARED_VDBS, reason=f"no third-party VDB files in {SHARED} (set MURK_SHARED_DATA)")
@pytest.mark.parametrize("vdb", SHARED_VDBS, ids=lambda p: p.name)
def test_preview_every_shared_vdb(murk_bin, tmp_path, vdb):
    diff, img, r = visible_difference(murk_bin, vdb, tmp_path, "--resolution", "64x48", "--spp", "2")
    assert np.isfinite(img).all()
    assert diff > 0.02, (vdb.name, diff)
    assert "density_scale" in r.stdout


SMOKE = SHARED / "smoke-seq" / "fluid_data_0159.vdb"


@pytest.mark.skipif(not SMOKE.exists(), reason=f"{SMOKE} absent (set MURK_SHARED_DATA)")
def test_preview_uses_flame_temperature_and_velocity_when_the_parser_has_them(monkeypatch):
    from murk import preview as pv
    info = {g["name"]: g for g in murk.vdb_info(str(SMOKE))}
    # Whatever this build's parser says, the choice follows it.
    monkeypatch.setattr(pv, "parser_accepts", lambda medium, camera=None: True)
    scene, summary = pv.build_preview_scene(str(SMOKE), motion_blur=True)
    med = scene["media"][0]
    if info["flame"]["value_range"][1] > 0:
        assert med["emission"]["grid"] == "flame"
        assert ("blackbody" in med["emission"]) == (info["temperature"]["value_range"][1] > 500)
    assert med["velocity"] == {"grid": "velocity", "scale": 1.0}
    assert scene["camera"]["shutter"] == [0.0, 1.0 / 48.0]
    # Motion blur is on by default; --no-motion-blur lists the grid as unused.
    scene, summary = pv.build_preview_scene(str(SMOKE))
    assert scene["media"][0]["velocity"] == {"grid": "velocity", "scale": 1.0}
    scene, summary = pv.build_preview_scene(str(SMOKE), motion_blur=False)
    assert "velocity" not in scene["media"][0] and "shutter" not in scene["camera"]
    assert any(u.startswith("velocity (motion blur is off") for u in summary["unused_grids"])
    monkeypatch.setattr(pv, "parser_accepts", lambda medium, camera=None: False)
    scene, summary = pv.build_preview_scene(str(SMOKE), motion_blur=True)
    assert "emission" not in scene["media"][0] and "velocity" not in scene["media"][0]
    assert "shutter" not in scene["camera"]
    assert any(u.startswith("velocity") for u in summary["unused_grids"])


def test_parser_capability_check_is_real():
    from murk import preview as pv
    # Keys of format 1 are accepted, a made-up key is not.
    assert pv.parser_accepts({"density_scale": 2.0})
    assert not pv.parser_accepts({"no_such_key": 1})
