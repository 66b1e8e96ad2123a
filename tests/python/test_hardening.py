"""Inputs made to break murk (issue 14's findings): each fails cleanly, with
exit 1 (2 for a bad command line), a short message naming the file and the
JSON path, the previous output untouched and no stray files; or, where the
input is legal, renders without hanging."""
import copy
import json
import pathlib
import subprocess
import sys
import time

import pytest

BASE = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [4, 3]},
    "lights": [{"type": "environment", "radiance": 0.5}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.5}],
    "render": {"integrator": "path", "spp": 1},
}

OBJ_TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def run(murk_bin, *args, timeout=60):
    return subprocess.run([murk_bin, *args], capture_output=True, text=True, timeout=timeout,
                          errors="replace")


@pytest.fixture(scope="module")
def cloud_vdb(murk_bin, tmp_path_factory):
    p = tmp_path_factory.mktemp("vdb") / "cloud.vdb"
    r = run(murk_bin, "gen-cloud", str(p), "--resolution", "16")
    assert r.returncode == 0, r.stderr
    return p


def with_(path, value, scene=None):
    """BASE (or scene) with the dotted path set to value ("a.0.b" indexes lists)."""
    s = copy.deepcopy(scene or BASE)
    node = s
    parts = path.split(".")
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return s


def bounded_fog(**kw):
    m = {"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_s": 1}
    m.update(kw)
    return m


def quad_light(**kw):
    l = {"type": "quad", "corner": [-0.5, 2, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 1}
    l.update(kw)
    return l


# (id, scene, JSON path or words the message must contain)
CASES = [
    ("sphere-radius-1e18", with_("shapes", [{"type": "sphere", "center": [0, 0, 0], "radius": 1e18},
                                             {"type": "quad", "corner": [0, 0, 0], "u": [1, 0, 0], "v": [0, 1, 0]}]),
     "shapes[0].radius"),
    ("quad-corner-1e39", with_("shapes.0", {"type": "quad", "corner": [1e39, 0, 0], "u": [1, 0, 0], "v": [0, 1, 0]}),
     "shapes[0].corner[0]"),
    ("box-max-1e300", with_("shapes.0", {"type": "box", "min": [0, 0, 0], "max": [1, 1e300, 1]}), "shapes[0].max[1]"),
    ("camera-position-1e20", with_("camera.position", [0, 0, 1e20]), "camera.position[2]"),
    ("light-edge-2^63", with_("lights", [quad_light(u=[2.0 ** 63, 0, 0])]), "lights[0].u[0]"),
    ("point-light-far", with_("lights", [{"type": "point", "position": [1e15, 0, 0], "intensity": 1}]),
     "lights[0].position[0]"),
    ("environment-3.5e38", with_("lights.0.radiance", 3.5e38), "lights[0].radiance"),
    ("quad-light-1e308", with_("lights", [quad_light(radiance=1e308)]), "lights[0].radiance"),
    ("quad-light-power", with_("lights", [quad_light(u=[1e11, 0, 0], v=[0, 0, 1e11], radiance=1e19)]),
     "lights[0].radiance"),
    ("directional-power", with_("lights", [{"type": "directional", "direction": [0, -1, 0], "irradiance": 1e20}],
                                with_("shapes.0.center", [1e9, 0, 0])), "lights[0].irradiance"),
    ("sigma-s-1e17", with_("media", [bounded_fog(sigma_s=1e17)]), "media[0].sigma_s"),
    ("sigma-a-1e17", with_("media", [bounded_fog(sigma_a=[1e17, 0, 0])]), "media[0].sigma_a"),
    ("sigma-optical-depth", with_("media", [bounded_fog(sigma_s=1e10)]), "media[0].sigma_s"),
    ("unbounded-fog-optical-depth", with_("media", [{"type": "homogeneous", "sigma_s": [1e11, 0, 0]}]),
     "media[0].sigma_s"),
    ("march-step-1e-7", with_("render", {"integrator": "photon", "spp": 1, "march": {"mode": "fixed", "step": 1e-7}},
                              with_("media", [bounded_fog()])), "render.march.step"),
    ("march-min-step-1e-9", with_("render", {"integrator": "photon", "spp": 1, "march": {"min_step": 1e-9}},
                                  with_("media", [bounded_fog()])), "render.march.min_step"),
    ("spp-2^31-1", with_("render.spp", 2 ** 31 - 1), "render.spp"),
    ("adaptive-max-spp", with_("render.adaptive", {"max_spp": 2 ** 31 - 1}), "render.adaptive.max_spp"),
    ("final-gather-1e9", with_("render", {"integrator": "photon", "final_gather": {"rays": 10 ** 9}}),
     "render.final_gather.rays"),
    ("shadow-rays-1e9", with_("render.march", {"shadow_rays": 10 ** 9}), "render.march.shadow_rays"),
    ("max-depth-2^31", with_("render.max_depth", 2 ** 31 - 1), "render.max_depth"),
    ("gather-k-2^31", with_("render.gather", {"k": 2 ** 31 - 1}), "render.gather.k"),
    ("photons-1e12", with_("render.photons", {"volume": 10 ** 12}), "render.photons.volume"),
    ("photons-2^62", with_("render.photons", {"indirect": 2 ** 62}), "render.photons.indirect"),
    ("photons-2^63-1", with_("render.photons", {"caustic": 2 ** 63 - 1}), "render.photons.caustic"),
    ("resolution-200000^2", with_("camera.resolution", [200000, 200000]), "camera.resolution[0]"),
    ("resolution-pixels", with_("camera.resolution", [65536, 65536]), "camera.resolution"),
    ("100000-lights", with_("lights", [{"type": "point", "position": [0, 2, 0], "intensity": 1}] * 100000),
     "lights"),
]


@pytest.fixture
def keep(murk_bin, tmp_path):
    """An existing good output, for checking that a failed render leaves it."""
    good = tmp_path / "good.json"
    good.write_text(json.dumps(BASE))
    out = tmp_path / "out.exr"
    r = run(murk_bin, "render", str(good), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    return out


def assert_clean_failure(r, out, before, *words, code=1):
    assert r.returncode == code, (r.returncode, r.stderr[-2000:])
    for w in words:
        assert w in r.stderr, (w, r.stderr[-2000:])
    # A few lines, whatever the input.
    assert len(r.stderr) < 1500 and r.stderr.count("\n") <= 4, r.stderr[:3000]
    assert out.read_bytes() == before
    assert sorted(p.name for p in out.parent.iterdir() if p.name.startswith("out")) == ["out.exr"]


@pytest.mark.parametrize("name,scene,where", CASES, ids=[c[0] for c in CASES])
def test_bad_scene_fails_cleanly(murk_bin, tmp_path, keep, name, scene, where):
    before = keep.read_bytes()
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(scene))
    r = run(murk_bin, "render", str(p), "-o", str(keep), "-q")
    assert_clean_failure(r, keep, before, "bad.json", where)


def test_huge_values_through_set_fail_cleanly(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    good = tmp_path / "good.json"
    for setting, where in [("shapes.0.radius=1e300", "shapes[0].radius"), ("render.spp=4294967296", "render.spp"),
                           ("lights.0.radiance=1e39", "lights[0].radiance")]:
        r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--set", setting)
        assert_clean_failure(r, keep, before, "good.json", where)


def test_mesh_scale_1e308_and_vertices_past_the_limit(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    (tmp_path / "tri.obj").write_text(OBJ_TRIANGLE)
    mesh = {"type": "mesh", "file": "tri.obj", "transform": {"scale": 1e308}}
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(with_("shapes", [mesh])))
    assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before,
                         "bad.json", "shapes[0].transform")
    # Each entry in range, but the vertices land past the coordinate limit.
    (tmp_path / "far.obj").write_text("v 0 0 0\nv 1e9 0 0\nv 0 1 0\nf 1 2 3\n")
    mesh = {"type": "mesh", "file": "far.obj", "transform": {"scale": 1e4}}
    p.write_text(json.dumps(with_("shapes", [mesh])))
    assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before,
                         "bad.json", "shapes[0]", "far.obj", "vertex 2")


def test_vdb_scale_and_density_scale(murk_bin, tmp_path, keep, cloud_vdb):
    before = keep.read_bytes()
    p = tmp_path / "bad.json"
    for medium, where in [
        ({"type": "vdb", "file": str(cloud_vdb), "transform": {"scale": 1e300}}, "media[0].transform"),
        ({"type": "vdb", "file": str(cloud_vdb), "transform": {"scale": 1e11}}, "media[0]"),
        ({"type": "vdb", "file": str(cloud_vdb), "density_scale": 1e17}, "media[0].density_scale"),
        ({"type": "vdb", "file": str(cloud_vdb), "density_scale": 1e9}, "optical depth"),
    ]:
        p.write_text(json.dumps(with_("media", [medium])))
        r = run(murk_bin, "render", str(p), "-o", str(keep), "-q")
        assert_clean_failure(r, keep, before, "bad.json", where)


@pytest.mark.parametrize("face,words", [
    ("f 1.5 2 3", ['tri.obj:4', 'malformed face element "1.5"']),
    ("f 1a 2 3", ['tri.obj:4', 'malformed face element "1a"']),
    ("f 1/1/1x 2 3", ['tri.obj:4', 'malformed face element']),
    ("f 99999999999 2 3", ['tri.obj:4', 'malformed face element']),
])
def test_obj_index_tokens_are_whole_integers(murk_bin, tmp_path, keep, face, words):
    before = keep.read_bytes()
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + face + "\n")
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(with_("shapes", [{"type": "mesh", "file": "tri.obj", "transform": {}}])))
    assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before, *words)


def test_obj_coordinate_overflowing_float(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 3.4028236e38 0 0\nv 0 1 0\nf 1 2 3\n")
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(with_("shapes", [{"type": "mesh", "file": "tri.obj", "transform": {}}])))
    assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before,
                         "tri.obj:2", "float range")


def test_obj_valid_forms_still_read(murk_bin, tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
                                      "f 1/1/1 2/1/1 3/1/1\nf 1//1 2//1 3//1\nf 1/1 2/1 3/1\nf -3 -2 -1\n")
    p = tmp_path / "ok.json"
    p.write_text(json.dumps(with_("shapes", [{"type": "mesh", "file": "tri.obj", "transform": {}}])))
    r = run(murk_bin, "render", str(p), "-o", str(tmp_path / "ok.exr"), "-q")
    assert r.returncode == 0, r.stderr


def test_deep_nesting_in_file_and_in_set(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    p = tmp_path / "bad.json"
    p.write_text('{"camera": ' + "[" * 100000 + "]" * 100000 + "}")
    assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before,
                         "bad.json", "camera", "nesting deeper than")
    good = tmp_path / "good.json"
    deep = "[" * 60000 + "]" * 60000
    r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--set", "render.spp=" + deep)
    assert_clean_failure(r, keep, before, "--set", "nested at most")
    # Moderately deep but legal JSON: an ordinary type error, shortened.
    r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--set", "render.spp=" + "[" * 200 + "]" * 200)
    assert_clean_failure(r, keep, before, "render.spp", "expected an integer")


def test_nul_and_garbage_after_json(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    p = tmp_path / "bad.json"
    p.write_bytes(json.dumps(BASE).encode() + b"\0garbage")
    assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before,
                         "bad.json", "NUL byte", "line 1")


def test_threads_bound(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    good = tmp_path / "good.json"
    for n in ("70000", "2147483648", "-1"):
        r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--threads", n)
        assert_clean_failure(r, keep, before, "--threads", code=2)


def test_long_values_are_quoted_short(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    p = tmp_path / "bad.json"
    for scene, where in [(with_("render.integrator", "x" * 100000), "render.integrator"),
                         (with_("render." + "k" * 100000, 1), "unknown key"),
                         (with_("shapes.0.material", "m" * 100000), "shapes[0].material")]:
        p.write_text(json.dumps(scene))
        assert_clean_failure(run(murk_bin, "render", str(p), "-o", str(keep), "-q"), keep, before, "bad.json", where)


def test_100000_materials_parse_in_linear_time(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    scene = with_("materials", {f"m{i}": {"type": "diffuse", "albedo": 0.5} for i in range(100000)})
    scene = with_("shapes.0.material", "missing", scene)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(scene))
    t0 = time.monotonic()
    r = run(murk_bin, "render", str(p), "-o", str(keep), "-q")
    elapsed = time.monotonic() - t0
    # The message lists a dozen names, not 100,000.
    assert_clean_failure(r, keep, before, "bad.json", "shapes[0].material", "more)")
    # Was 25 s (quadratic); linear takes well under a second on a quiet machine.
    assert elapsed < 20, elapsed


def test_huge_gather_radius_renders(murk_bin, tmp_path):
    scene = with_("render", {"integrator": "photon", "spp": 1, "gather": {"max_radius": 1e300},
                             "photons": {"volume": 2000}}, with_("media", [bounded_fog()]))
    p = tmp_path / "ok.json"
    p.write_text(json.dumps(scene))
    r = run(murk_bin, "render", str(p), "-o", str(tmp_path / "ok.exr"), "-q", timeout=120)
    assert r.returncode == 0, r.stderr


def test_info_refuses_non_vdb_files(murk_bin, tmp_path):
    for name, data in [("four.vdb", b"abcd"), ("empty.vdb", b""), ("text.vdb", b"not a vdb file at all\n" * 10)]:
        p = tmp_path / name
        p.write_bytes(data)
        r = run(murk_bin, "info", str(p))
        assert r.returncode == 1, (name, r.stdout, r.stderr)
        assert name in r.stderr and "not a VDB file" in r.stderr


def test_vdb_errors_name_file_and_grid(murk_bin, tmp_path, keep, cloud_vdb):
    before = keep.read_bytes()
    data = cloud_vdb.read_bytes()
    cut = tmp_path / "cut.vdb"
    cut.write_bytes(data[: len(data) * 2 // 3])
    r = run(murk_bin, "info", str(cut))
    assert r.returncode == 1 and "cut.vdb" in r.stderr, r.stderr
    assert len(r.stderr) < 1500 and r.stderr.isprintable() or "\n" in r.stderr
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(with_("media", [{"type": "vdb", "file": str(cut)}])))
    r = run(murk_bin, "render", str(p), "-o", str(keep), "-q")
    assert_clean_failure(r, keep, before, "bad.json", "media[0]", "cut.vdb", '"density"')


def test_memory_estimate_before_work(murk_bin, tmp_path, keep):
    before = keep.read_bytes()
    good = tmp_path / "good.json"
    # 20000^2 pixels: about 12 GiB of image, refused at once under a 1 GiB limit.
    t0 = time.monotonic()
    r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--set", "camera.resolution=[20000,20000]",
            "--memory-limit", "1G")
    assert_clean_failure(r, keep, before, "good.json", "render.memory_limit", "11.9 GiB", "20000x20000", "1.0 GiB")
    assert time.monotonic() - t0 < 30
    # The scene key works the same; a limit that fits renders.
    r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--set", 'render.memory_limit="100 B"')
    assert_clean_failure(r, keep, before, "render.memory_limit", "more than render.memory_limit (or --memory-limit) 100 B")
    r = run(murk_bin, "render", str(good), "-o", str(tmp_path / "fits.exr"), "-q", "--memory-limit", "64M")
    assert r.returncode == 0, r.stderr
    # 10^10 photons against the default limit (75% of physical memory).
    scene = with_("render", {"integrator": "photon", "spp": 1, "photons": {"volume": 10 ** 10}},
                  with_("media", [bounded_fog()]))
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(scene))
    r = run(murk_bin, "render", str(p), "-o", str(keep), "-q")
    assert_clean_failure(r, keep, before, "bad.json", "render.memory_limit", "photon maps 100001", "894.1 GiB",
                         "physical memory")
    for bad in ("12X", "-5", "0"):
        r = run(murk_bin, "render", str(good), "-o", str(keep), "-q", "--memory-limit", bad)
        assert_clean_failure(r, keep, before, "render.memory_limit")


REGRESSIONS = pathlib.Path(__file__).resolve().parents[1] / "fuzz" / "regressions" / "vdb"


@pytest.mark.parametrize("vdb", sorted(REGRESSIONS.glob("openvdb10-*.vdb")), ids=lambda p: p.name)
def test_corrupt_vdb_that_crashes_openvdb_fails_cleanly(murk_bin, tmp_path, keep, vdb):
    # One flipped bit in a murk cloud: OpenVDB 10 overruns a heap buffer
    # (bloscFromStream / readCompressedValues) and aborts the process; murk
    # reads in a child first and reports the file.
    r = run(murk_bin, "info", str(vdb))
    assert r.returncode == 1, r.stderr
    assert vdb.name in r.stderr and "corrupt" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    before = keep.read_bytes()
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(with_("media", [{"type": "vdb", "file": str(vdb)}])))
    r = run(murk_bin, "render", str(p), "-o", str(keep), "-q")
    assert_clean_failure(r, keep, before, "bad.json", "media[0]", vdb.name, '"density"', "corrupt")


_BUSY_PROCESS_READS = r"""
import sys, threading, murk
scene, vdb, bad = sys.argv[1:4]
s = murk.Scene.load(scene, ["camera.resolution=[24,18]", "render.spp=1", "render.integrator=path"])
murk.render(s, threads=2)  # TBB's workers are up from here on
stop = threading.Event()
def busy():
    while not stop.is_set():
        murk.render(s, threads=2)
t = threading.Thread(target=busy)
t.start()
try:
    for _ in range(20):
        assert [g["name"] for g in murk.vdb_info(vdb)] == ["density"]
    for _ in range(3):
        try:
            murk.vdb_info(bad)
            raise SystemExit("the corrupt file was read")
        except murk.Error as e:
            assert "corrupt" in str(e), str(e)
finally:
    stop.set()
    t.join()
print("ok")
"""


@pytest.mark.slow
def test_vdb_reads_in_a_process_with_busy_tbb_workers(tmp_path, cloud_vdb):
    # A bare fork of a process whose TBB workers run (Python rendering in a
    # thread) could deadlock in OpenVDB's parallel code in the child (seen
    # once in pytest, issue 14); murk now starts a fresh murk-vdb-read. In a
    # subprocess with a timeout, so that a hang fails instead of stalling.
    bad = sorted(REGRESSIONS.glob("openvdb10-*.vdb"))[0]
    scene = pathlib.Path(__file__).resolve().parents[2] / "scenes" / "cloud.json"
    r = subprocess.run([sys.executable, "-c", _BUSY_PROCESS_READS, str(scene), str(cloud_vdb), str(bad)],
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-3000:]
