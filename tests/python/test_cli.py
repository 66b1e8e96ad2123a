"""The murk command as scripts use it: exit codes, messages, atomic output."""
import json
import subprocess

import pytest

SMALL_SCENE = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [16, 12]},
    "lights": [{"type": "environment", "radiance": 0.5}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.5}],
    "render": {"integrator": "path", "spp": 2},
}


def run(murk_bin, *args):
    return subprocess.run([murk_bin, *args], capture_output=True, text=True, timeout=120)


def write_scene(tmp_path, scene, name="scene.json"):
    p = tmp_path / name
    p.write_text(json.dumps(scene))
    return p


def test_version_and_help(murk_bin):
    r = run(murk_bin, "--version")
    assert r.returncode == 0 and r.stdout.startswith("murk ")
    for cmd in (["--help"], ["render", "--help"], ["info", "--help"], ["gen-cloud", "--help"]):
        r = run(murk_bin, *cmd)
        assert r.returncode == 0, cmd
        assert "usage" in r.stdout


def test_render_writes_exr_and_png_atomically(murk_bin, tmp_path):
    scene = write_scene(tmp_path, SMALL_SCENE)
    out, png = tmp_path / "a.exr", tmp_path / "a.png"
    r = run(murk_bin, "render", str(scene), "-o", str(out), "--preview", str(png), "-q")
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0 and png.stat().st_size > 0
    assert r.stderr == ""  # -q is quiet
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.exr", "a.png", "scene.json"]  # no temp files


def test_summary_reports_statistics(murk_bin, tmp_path):
    scene = write_scene(tmp_path, SMALL_SCENE)
    r = run(murk_bin, "render", str(scene), "-o", str(tmp_path / "a.exr"), "--threads", "1")
    assert r.returncode == 0, r.stderr
    for word in ("samples_per_second", "  rays ", "peak_rss_bytes", "render_seconds"):
        assert word in r.stderr
    assert "tracking_steps" not in r.stderr  # zero (no medium): only with -v
    r = run(murk_bin, "render", str(scene), "-o", str(tmp_path / "a.exr"), "--threads", "1", "-v")
    assert r.returncode == 0 and "tracking_steps" in r.stderr


def test_bad_scene_fails_cleanly_and_keeps_old_output(murk_bin, tmp_path):
    good = write_scene(tmp_path, SMALL_SCENE)
    out = tmp_path / "keep.exr"
    assert run(murk_bin, "render", str(good), "-o", str(out), "-q").returncode == 0
    before = out.read_bytes()
    bad = dict(SMALL_SCENE, media=[{"type": "homogeneous", "sigma_s": 1, "phase": {"type": "hg", "g": 1.5}}])
    bad_path = write_scene(tmp_path, bad, "bad.json")
    r = run(murk_bin, "render", str(bad_path), "-o", str(out), "-q")
    assert r.returncode == 1
    assert "bad.json" in r.stderr and "media[0].phase.g" in r.stderr
    assert out.read_bytes() == before


def test_set_overrides_are_validated(murk_bin, tmp_path):
    scene = write_scene(tmp_path, SMALL_SCENE)
    r = run(murk_bin, "render", str(scene), "-o", str(tmp_path / "x.exr"), "-q", "--set", "render.spp=0")
    assert r.returncode == 1 and "render.spp" in r.stderr
    assert not (tmp_path / "x.exr").exists()
    r = run(murk_bin, "render", str(scene), "-o", str(tmp_path / "y.exr"), "-q", "--set", "render.integrator=path",
            "--spp", "1")
    assert r.returncode == 0, r.stderr


def test_usage_errors_exit_2(murk_bin, tmp_path):
    assert run(murk_bin).returncode == 2
    assert run(murk_bin, "render").returncode == 2
    assert run(murk_bin, "render", "x.json", "-o", "y.exr", "--bogus").returncode == 2
    assert run(murk_bin, "render", "x.json", "-o", "y.exr", "--spp", "many").returncode == 2
    assert run(murk_bin, "frobnicate").returncode == 2


def test_missing_vdb_names_file_and_path(murk_bin, tmp_path):
    scene = dict(SMALL_SCENE, media=[{"type": "vdb", "file": "nowhere.vdb"}])
    p = write_scene(tmp_path, scene)
    r = run(murk_bin, "render", str(p), "-o", str(tmp_path / "o.exr"), "-q")
    assert r.returncode == 1
    assert "nowhere.vdb" in r.stderr and "media[0]" in r.stderr


def test_info_and_gen_cloud(murk_bin, tmp_path):
    vdb = tmp_path / "c.vdb"
    r = run(murk_bin, "gen-cloud", str(vdb), "--resolution", "32")
    assert r.returncode == 0, r.stderr
    r = run(murk_bin, "info", str(vdb))
    assert r.returncode == 0
    assert "density" in r.stdout and "active voxels" in r.stdout and "float" in r.stdout
    r = run(murk_bin, "info", str(tmp_path / "none.vdb"))
    assert r.returncode == 1 and "none.vdb" in r.stderr


def test_output_folder_missing_is_an_error(murk_bin, tmp_path):
    scene = write_scene(tmp_path, SMALL_SCENE)
    r = run(murk_bin, "render", str(scene), "-o", str(tmp_path / "no" / "such" / "dir.exr"), "-q")
    assert r.returncode == 1 and "does not exist" in r.stderr


@pytest.mark.slow
def test_compare_reports_metrics_and_rejects_mismatched_sizes(murk_bin, tmp_path):
    scene = write_scene(tmp_path, SMALL_SCENE)
    a, b = tmp_path / "a.exr", tmp_path / "b.exr"
    assert run(murk_bin, "render", str(scene), "-o", str(a), "-q", "--seed", "1").returncode == 0
    assert run(murk_bin, "render", str(scene), "-o", str(b), "-q", "--seed", "2").returncode == 0
    r = run(murk_bin, "compare", str(a), str(a), "--json")
    assert r.returncode == 0, r.stderr
    same = json.loads(r.stdout)
    assert same["rmse"] == 0 and same["ssim"] == 1
    heat = tmp_path / "heat.png"
    diff = json.loads(run(murk_bin, "compare", str(a), str(b), "--json", "--heatmap", str(heat)).stdout)
    assert diff["rmse"] > 0 and diff["relmse"] > 0 and diff["mae"] > 0 and diff["ssim"] < 1
    assert diff["heatmap_max"] > 0 and heat.stat().st_size > 0
    big = dict(SMALL_SCENE, camera=dict(SMALL_SCENE["camera"], resolution=[20, 12]))
    c = tmp_path / "c.exr"
    assert run(murk_bin, "render", str(write_scene(tmp_path, big, "big.json")), "-o", str(c), "-q").returncode == 0
    r = run(murk_bin, "compare", str(a), str(c))
    assert r.returncode == 1 and "sizes differ" in r.stderr


def test_photon_integrator_runs_from_cli(murk_bin, tmp_path):
    scene = dict(SMALL_SCENE, media=[{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_s": 0.5}],
                 render={"integrator": "photon", "spp": 1, "photons": {"volume": 2000, "indirect": 2000}})
    p = write_scene(tmp_path, scene)
    r = run(murk_bin, "render", str(p), "-o", str(tmp_path / "p.exr"))
    assert r.returncode == 0, r.stderr
    assert "photons.volume.stored" in r.stderr and "march_steps" in r.stderr


def test_reference_is_cached_and_reports_its_noise(murk_bin, tmp_path):
    scene = write_scene(tmp_path, dict(SMALL_SCENE, media=[{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_s": 1}]))
    cache = tmp_path / "cache"
    r = run(murk_bin, "reference", str(scene), "--spp", "16", "--cache", str(cache), "-o", str(tmp_path / "ref.exr"), "-q")
    assert r.returncode == 0, r.stderr
    first = json.loads(r.stdout)
    assert first["cached"] is False and first["noise_rmse"] > 0 and first["spp"] == 16
    r = run(murk_bin, "reference", str(scene), "--spp", "16", "--cache", str(cache), "-q")
    again = json.loads(r.stdout)
    assert again["cached"] is True and again["noise_rmse"] == first["noise_rmse"]
    # More samples, less noise (about 1/2 for 4x the samples).
    r = run(murk_bin, "reference", str(scene), "--spp", "64", "--cache", str(cache), "-q")
    more = json.loads(r.stdout)
    assert more["cached"] is False and more["noise_rmse"] < 0.7 * first["noise_rmse"]
    # A changed scene is a different reference.
    r = run(murk_bin, "reference", str(scene), "--spp", "16", "--cache", str(cache), "--set", "render.seed=5", "-q")
    assert json.loads(r.stdout)["cached"] is False


@pytest.mark.slow
def test_compare_subtracts_the_references_own_noise(murk_bin, tmp_path):
    """murk reference stores its halves' (A - B) / 2 per pixel; murk compare subtracts its square. Against a
    16-spp reference, an 8-spp image's raw MSE is about 1.5x its error against the converged image (variance
    v/8 + v/16); the corrected MSE must match the error measured against a 512-spp reference."""
    scene = write_scene(tmp_path, dict(SMALL_SCENE, camera=dict(SMALL_SCENE["camera"], resolution=[48, 36]),
                                       media=[{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1],
                                               "sigma_s": 1}]))
    cache = tmp_path / "cache"
    refs = {}
    for spp in (16, 512):
        r = run(murk_bin, "reference", str(scene), "--spp", str(spp), "--cache", str(cache), "--set", "render.seed=7", "-q")
        assert r.returncode == 0, r.stderr
        refs[spp] = json.loads(r.stdout)["reference"]
    img = tmp_path / "a.exr"
    assert run(murk_bin, "render", str(scene), "-o", str(img), "--spp", "8", "--seed", "3", "-q").returncode == 0
    low, high = (json.loads(run(murk_bin, "compare", str(img), refs[s], "--json", "--no-flip").stdout) for s in (16, 512))
    truth = high["rmse_noise_corrected"] ** 2
    assert low["rmse"] ** 2 > 1.3 * truth  # the raw MSE carries the 16-spp reference's noise
    assert abs(low["rmse_noise_corrected"] ** 2 / truth - 1) < 0.15
    assert abs(low["relmse_noise_corrected"] / high["relmse_noise_corrected"] - 1) < 0.2
    # A cache hit keeps the layer; an image without one (the render) corrects nothing.
    r = run(murk_bin, "reference", str(scene), "--spp", "16", "--cache", str(cache), "--set", "render.seed=7", "-q")
    hit = json.loads(r.stdout)
    assert hit["cached"] is True
    again = json.loads(run(murk_bin, "compare", str(img), hit["reference"], "--json", "--no-flip").stdout)
    assert again["rmse_noise_corrected"] == low["rmse_noise_corrected"]
    plain = json.loads(run(murk_bin, "compare", refs[16], str(img), "--json", "--no-flip").stdout)
    assert plain["rmse_noise_corrected"] is None and plain["relmse_noise_corrected"] is None
