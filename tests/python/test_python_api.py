"""The Python module murk (python/): scenes, renders, EXR and VDB I/O, Ctrl-C,
agreement with the CLI, and the snippets of docs/python.md.

`import murk` must work: tools/bootstrap.sh puts build/python on the venv's
path with a .pth file. Set MURK_TEST_PIP_INSTALL=1 to also check that
`pip install .` builds and installs a working module into a fresh venv (slow:
a full build of murk_lib).
"""
import copy
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

try:
    import murk
except ImportError as e:  # pragma: no cover - reported as a failure below
    murk = None
    IMPORT_ERROR = e

TINY = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [16, 12]},
    "lights": [{"type": "environment", "radiance": 0.5}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.5}],
    "render": {"integrator": "path", "spp": 2},
}

# Surfaces, a chromatic medium and two light types: exercises most of the
# path tracer, still tiny.
FOGGY = {
    "camera": {"position": [0, 0.5, 3], "look_at": [0, 0.3, 0], "fov": 45, "resolution": [24, 16]},
    "lights": [
        {"type": "environment", "radiance": 0.3},
        {"type": "point", "position": [1, 2, 1], "intensity": 5},
    ],
    "materials": {"floor": {"type": "diffuse", "albedo": 0.6}},
    "shapes": [
        {"type": "quad", "corner": [-2, 0, 2], "u": [4, 0, 0], "v": [0, 0, -4], "material": "floor"},
        {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.4},
    ],
    "media": [{"type": "homogeneous", "min": [-2, 0, -2], "max": [2, 1.5, 2],
               "sigma_a": 0.05, "sigma_s": [0.3, 0.4, 0.5]}],
    "render": {"integrator": "path", "spp": 3, "max_depth": 6},
}


@pytest.fixture(scope="module", autouse=True)
def _module_imports():
    if murk is None:
        pytest.fail(f"import murk failed ({IMPORT_ERROR}); build the _murk target and put "
                    f"<build>/python on sys.path (tools/bootstrap.sh does both)")


def test_import_and_version():
    assert isinstance(murk.version, str) and re.match(r"^\d+\.\d+\.\d+", murk.version)
    assert murk.__version__ == murk.version
    assert issubclass(murk.SceneError, murk.Error) and issubclass(murk.SceneError, ValueError)
    for name in ("Scene", "render", "RenderResult", "write_exr", "read_exr", "vdb_info", "write_vdb", "Medium"):
        obj = getattr(murk, name)
        assert obj.__doc__ and len(obj.__doc__.strip()) > 20, name
    assert murk.Medium.from_numpy.__doc__


def test_render_tiny_scene_shapes_and_dtypes():
    scene = murk.Scene.from_dict(TINY)
    assert scene.resolution == (16, 12) and scene.spp == 2 and scene.integrator == "path"
    r = murk.render(scene, threads=2)
    assert r.beauty.shape == (12, 16, 3) and r.beauty.dtype == np.float32
    assert r.alpha.shape == (12, 16) and r.alpha.dtype == np.float32
    assert set(r.passes) == {"beauty", "alpha"}
    assert np.array_equal(r.passes["beauty"], r.beauty)
    assert np.isfinite(r.beauty).all() and r.beauty.mean() > 0
    # The sphere covers the centre (alpha 1), not the corners (alpha 0).
    assert r.alpha[6, 8] == 1.0 and r.alpha[0, 0] == 0.0
    assert r.stats["samples"] == 16 * 12 * 2 and r.stats["threads"] == 2
    assert r.settings["spp"] == 2 and r.settings["resolution"] == [16, 12]
    assert r.settings["integrator"] == "path" and r.settings["max_depth"] == 64
    assert r.metadata["murk:spp"] == "2"


def test_load_with_overrides_and_properties(tmp_path):
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(TINY))
    a = murk.Scene.load(p, overrides=["render.spp=3", "camera.resolution=[8,6]"])
    b = murk.Scene.load(str(p), overrides={"render.spp": 3, "camera.resolution": [8, 6]})
    assert a.to_dict() == b.to_dict()
    assert a.spp == 3 and a.resolution == (8, 6) and a.source == str(p)
    assert a.base_dir == str(tmp_path)
    a.spp = 5
    a.resolution = (10, 4)
    a.integrator = "photon"
    a.seed = np.uint64(9)
    assert (a.spp, a.resolution, a.integrator, a.seed) == (5, (10, 4), "photon", 9)
    d = a.to_dict()
    assert d["render"]["spp"] == 5 and d["camera"]["resolution"] == [10, 4]
    c = copy.copy(a)
    c.spp = 1
    assert a.spp == 5
    assert murk.Scene.from_dict(d).to_dict() == d


def test_set_errors_name_the_json_path():
    s = murk.Scene.from_dict(TINY)
    with pytest.raises(murk.SceneError, match=r"render\.spp"):
        s.set("render.spp", -1)
    with pytest.raises(ValueError, match=r"camera.*unknown key \"fovv\""):
        s.set("camera.fovv", 30)
    with pytest.raises(ValueError, match=r"shapes\[0\]\.radius"):
        s.set("shapes.0.radius", "big")
    with pytest.raises(ValueError, match=r"shapes"):
        s.set("shapes.3.radius", 1)
    with pytest.raises(TypeError):
        s.set("render.spp", object())
    # A failed set leaves the scene unchanged.
    assert s.to_dict() == murk.Scene.from_dict(TINY).to_dict()
    with pytest.raises(murk.SceneError, match=r"render\.integrator"):
        murk.Scene.from_dict(dict(TINY, render={"integrator": "nope"}))
    with pytest.raises(murk.SceneError, match="cannot open scene file"):
        murk.Scene.load("/nonexistent/scene.json")


def test_cli_and_python_give_identical_pixels(murk_bin, tmp_path):
    p = tmp_path / "foggy.json"
    p.write_text(json.dumps(FOGGY))
    out = tmp_path / "cli.exr"
    r = subprocess.run([murk_bin, "render", str(p), "-o", str(out), "--seed", "7", "--threads", "2", "-q"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rgb, alpha, meta = murk.read_exr(out)

    scene = murk.Scene.load(p, overrides=["render.seed=7"])
    res = murk.render(scene, threads=1)  # a different thread count: same pixels
    assert rgb.dtype == np.float32 and rgb.shape == res.beauty.shape
    assert np.array_equal(rgb, res.beauty)
    assert np.array_equal(alpha, res.alpha)
    assert res.beauty.mean() > 0
    for key in ("murk:scene", "murk:settings", "murk:seed", "murk:spp", "murk:integrator", "murk:version"):
        assert meta[key] == res.metadata[key], key
    assert json.loads(meta["murk:settings"])["seed"] == 7

    # RenderResult.write_exr writes the same pixels and header.
    mine = tmp_path / "py.exr"
    res.write_exr(mine)
    rgb2, alpha2, meta2 = murk.read_exr(mine)
    assert np.array_equal(rgb2, rgb) and np.array_equal(alpha2, alpha)
    assert meta2["murk:scene"] == meta["murk:scene"] and meta2["murk:scene_file"] == meta["murk:scene_file"]

    # A different seed gives a different image.
    scene.seed = 8
    assert not np.array_equal(murk.render(scene).beauty, rgb)


def sphere_grid(n=20, radius=0.8):
    x, y, z = np.meshgrid(*[np.linspace(-1, 1, n)] * 3, indexing="ij")
    d = np.where(x**2 + y**2 + z**2 < radius**2, 1.0 - np.sqrt(x**2 + y**2 + z**2) / 2, 0.0)
    return d.astype(np.float32)


def test_write_vdb_is_sparse_and_indexed_xyz(tmp_path):
    dens = sphere_grid()
    # An off-centre blob marks the axes: index x=18, y=1, z=2.
    dens[18, 1, 2] = 2.5
    path = tmp_path / "sphere.vdb"
    murk.write_vdb(path, dens, voxel_size=0.1, origin=(1.0, 2.0, 3.0))
    (g,) = murk.vdb_info(path)
    assert g["name"] == "density" and g["type"] == "float"
    assert g["active_voxels"] == np.count_nonzero(dens)
    assert g["voxel_size"] == pytest.approx((0.1, 0.1, 0.1))
    assert g["value_range"][1] == pytest.approx(2.5)
    nz = np.argwhere(dens != 0)
    assert g["index_min"] == tuple(int(v) for v in nz.min(axis=0))
    assert g["index_max"] == tuple(int(v) for v in nz.max(axis=0))
    assert g["index_max"][0] == 18  # the blob at x=18 sets the x extent: array[x, y, z]
    assert g["world_min"][0] == pytest.approx(1.0 + 0.1 * nz.min(axis=0)[0], abs=0.051)
    # Non-contiguous / float64 input and other options.
    murk.write_vdb(tmp_path / "h.vdb", dens.astype(np.float64)[::2, ::2, ::2], 0.2, grid="smoke", half=True)
    (h,) = murk.vdb_info(tmp_path / "h.vdb")
    assert h["name"] == "smoke" and h["active_voxels"] == np.count_nonzero(dens[::2, ::2, ::2])
    with pytest.raises(ValueError):
        murk.write_vdb(tmp_path / "bad.vdb", np.zeros((3, 3)), 0.1)
    with pytest.raises(ValueError):
        murk.write_vdb(tmp_path / "bad.vdb", dens, 0.0)


def test_render_with_numpy_medium(tmp_path):
    dens = sphere_grid(16)
    keep = tmp_path / "m.vdb"
    medium = murk.Medium.from_numpy(dens, voxel_size=1 / 16, origin=(-0.5, -0.5, -0.5), path=keep,
                                    sigma_s=np.array([6.0, 8.0, 10.0]), sigma_a=0.5,
                                    phase={"type": "hg", "g": 0.3})
    assert medium["type"] == "vdb" and medium["file"] == str(keep) and keep.exists()
    assert murk.vdb_info(keep)[0]["active_voxels"] == np.count_nonzero(dens)
    scene = murk.Scene.from_dict(dict(TINY, shapes=[], media=[medium]))
    r = murk.render(scene)
    assert np.isfinite(r.beauty).all()
    assert r.alpha[6, 8] > 0.5 and r.alpha[0, 0] == 0.0  # smoke in the middle, nothing in the corner
    assert r.stats["flights"] > 0

    temp = murk.Medium.from_numpy(dens, voxel_size=1 / 16)
    assert os.path.exists(temp["file"]) and temp["file"].endswith(".vdb")
    # A missing VDB file is a murk.Error naming the file and JSON path.
    scene.set("media.0.file", str(tmp_path / "missing.vdb"))
    with pytest.raises(murk.Error, match=r"missing\.vdb.*|media\[0\]"):
        murk.render(scene)


def test_exr_round_trip_with_metadata(tmp_path):
    rng = np.random.default_rng(3)
    rgb = rng.random((5, 7, 3), dtype=np.float32) * 10
    alpha = rng.random((5, 7), dtype=np.float32)
    p = tmp_path / "x.exr"
    murk.write_exr(p, rgb, alpha, {"who": "test", "n": 3, "list": [1, 2]})
    rgb2, alpha2, meta = murk.read_exr(p)
    assert np.array_equal(rgb, rgb2) and np.array_equal(alpha, alpha2)
    assert meta["who"] == "test" and meta["n"] == "3" and json.loads(meta["list"]) == [1, 2]
    # Without alpha; float64 and non-contiguous input are converted.
    q = tmp_path / "y.exr"
    murk.write_exr(str(q), rgb.astype(np.float64)[:, ::-1])
    rgb3, alpha3, _ = murk.read_exr(q)
    assert alpha3 is None and np.array_equal(rgb3, rgb[:, ::-1])
    murk.write_exr(tmp_path / "y.png", rgb)
    assert (tmp_path / "y.png").stat().st_size > 0
    with pytest.raises(ValueError):
        murk.write_exr(tmp_path / "z.exr", rgb[..., :2])
    with pytest.raises(murk.Error, match="does not exist"):
        murk.write_exr(tmp_path / "nope" / "z.exr", rgb)
    with pytest.raises(murk.Error):
        murk.read_exr(tmp_path / "nothing.exr")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["x.exr", "y.exr", "y.png"]  # no temp files


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(),
                    reason="signals reach only the main thread")
def test_ctrl_c_interrupts_a_render():
    # The renderer checks for cancellation between 16x16 tiles, so use many
    # cheap tiles: minutes of work in total, a few ms per tile.
    scene = murk.Scene.from_dict(dict(FOGGY, camera=dict(FOGGY["camera"], resolution=[2048, 2048])))
    scene.spp = 32
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            murk.render(scene, threads=2)
    finally:
        timer.cancel()
    elapsed = time.monotonic() - t0
    assert elapsed < 5.0, f"render took {elapsed:.1f} s to stop"
    # The module still works afterwards.
    scene.spp = 1
    scene.resolution = (64, 48)
    assert murk.render(scene).beauty.shape == (48, 64, 3)


def test_render_releases_the_gil():
    scene = murk.Scene.from_dict(dict(FOGGY, camera=dict(FOGGY["camera"], resolution=[32, 32])))
    scene.spp = 64
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        t0 = time.monotonic()
        murk.render(scene, threads=1)
        t1 = time.monotonic()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if t0 < x < t1]
    if t1 - t0 > 0.1:
        assert len(during) >= 3, "another Python thread should run during a render"


def python_blocks(markdown):
    return re.findall(r"^```python\n(.*?)^```", markdown, re.S | re.M)


def test_docs_python_md_snippets_run(tmp_path, monkeypatch):
    blocks = python_blocks((ROOT / "docs" / "python.md").read_text())
    assert len(blocks) >= 5
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__docs__"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/python.md (python block {i + 1})", "exec"), ns)


@pytest.mark.skipif(os.environ.get("MURK_TEST_PIP_INSTALL") != "1",
                    reason="set MURK_TEST_PIP_INSTALL=1 to build and install with `pip install .` (slow)")
def test_pip_install(tmp_path):
    """`pip install .` into a fresh venv builds a module that imports and renders.

    Run by hand: MURK_TEST_PIP_INSTALL=1 .venv/bin/python -m pytest -k pip_install tests/python
    (needs network for scikit-build-core and pybind11 from PyPI, and a few minutes)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    r = subprocess.run([str(py), "-m", "pip", "install", "--disable-pip-version-check", "-q", str(ROOT)],
                       capture_output=True, text=True, timeout=1800, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    code = ("import json, murk; s = murk.Scene.from_dict(json.loads(%r)); r = murk.render(s); "
            "print(murk.__version__, r.beauty.shape, murk.__file__)") % json.dumps(TINY)
    r = subprocess.run([str(py), "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "(12, 16, 3)" in r.stdout and str(venv) in r.stdout


def test_passes_sum_to_beauty_and_match_the_cli(tmp_path):
    import numpy as np
    scene = murk.Scene.from_dict({
        "camera": {"position": [0, 0.3, 3], "look_at": [0, 0, 0], "resolution": [16, 12]},
        "lights": [{"type": "point", "position": [0.5, 2, 1], "intensity": 5}, {"type": "environment", "radiance": 0.2}],
        "shapes": [{"type": "quad", "corner": [-3, -0.5, 3], "u": [6, 0, 0], "v": [0, 0, -6]}],
        "media": [{"type": "homogeneous", "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5], "sigma_s": 2}],
        "render": {"integrator": "path", "spp": 4},
    })
    r = murk.render(scene, threads=2, passes=True)
    names = ["emission", "volume_direct", "volume_indirect", "surface_direct", "surface_indirect", "caustics"]
    total = sum(r.passes[n] for n in names)
    np.testing.assert_allclose(total, r.beauty, rtol=1e-5, atol=1e-6)
    assert r.passes["depth"].shape == (12, 16)
    assert r.passes["volume_indirect"].sum() > 0 and r.passes["surface_direct"].sum() > 0


def test_read_vdb_round_trips_write_vdb(tmp_path):
    import numpy as np
    d = np.zeros((6, 5, 4), np.float32)
    d[1:4, 2:5, 1:3] = np.arange(18, dtype=np.float32).reshape(3, 3, 2) + 1
    path = tmp_path / "g.vdb"
    murk.write_vdb(str(path), d, voxel_size=0.5, origin=(1, 2, 3))
    a, index_min, m = murk.read_vdb(str(path))
    assert index_min == (1, 2, 1)
    np.testing.assert_array_equal(a, d[1:4, 2:5, 1:3])
    np.testing.assert_allclose(m[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(np.diag(m)[:3], [0.5, 0.5, 0.5])
    with pytest.raises(murk.Error, match="density"):
        murk.read_vdb(str(path), "nope")


def test_reference_in_process_matches_cli(murk_bin, tmp_path):
    """murk.reference renders in this process what `murk reference` renders, and shares its cache."""
    import json as _json
    import subprocess as _sp

    import murk

    scene = tmp_path / "s.json"
    scene.write_text(_json.dumps({
        "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 40, "resolution": [12, 9]},
        "lights": [{"type": "environment", "radiance": 1.0}],
        "media": [{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_s": 1.0, "sigma_a": 0.2}],
        "render": {"integrator": "photon"}}))
    cache = tmp_path / "cache"
    a = murk.reference(str(scene), spp=8, overrides=["render.max_depth=4"], cache=str(cache),
                       output=str(tmp_path / "a.exr"))
    assert a["cached"] is False and a["spp"] == 8 and a["noise_rmse"] > 0
    assert a["reference"] == str(tmp_path / "a.exr") and a["cache_file"].startswith(str(cache))
    r = _sp.run([murk_bin, "reference", str(scene), "--spp", "8", "--set", "render.max_depth=4", "--cache", str(cache),
                 "-o", str(tmp_path / "b.exr"), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    info = _json.loads(r.stdout)
    assert info["cached"] is True and info["noise_rmse"] == pytest.approx(a["noise_rmse"], rel=1e-6)
    ia, ib = murk.read_exr(str(tmp_path / "a.exr"))[0], murk.read_exr(str(tmp_path / "b.exr"))[0]
    assert (ia == ib).all()
    # A different spp is another cache entry; errors name the scene file.
    b = murk.reference(str(scene), spp=4, cache=str(cache))
    assert b["cached"] is False and b["cache_file"] != a["cache_file"]
    with pytest.raises(murk.Error, match="spp"):
        murk.reference(str(scene), spp=1, cache=str(cache))
    with pytest.raises(murk.Error, match="nope.json"):
        murk.reference(str(tmp_path / "nope.json"), spp=4, cache=str(cache))


def test_unfinished_output_says_why(tmp_path):
    # The test --skip-existing makes (C++ imageFileComplete), from Python.
    p = tmp_path / "a.exr"
    assert murk.unfinished_output(str(p)) == "it does not exist"
    murk.write_exr(str(p), np.ones((4, 5, 3), np.float32))
    assert murk.unfinished_output(str(p)) is None
    murk.write_exr(str(p), np.ones((4, 5, 3), np.float32), metadata={"murk:checkpoint": "1"})
    assert "checkpoint" in murk.unfinished_output(str(p))
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    why = murk.unfinished_output(p)
    assert why is not None and why != "it does not exist"
