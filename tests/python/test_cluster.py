"""Dask cluster rendering: a local cluster of two worker processes started
here; results must equal the single-machine render exactly."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

murk = pytest.importorskip("murk")
import murk.cluster  # noqa: E402, F811

pytestmark = pytest.mark.slow  # starts a dask cluster
distributed = pytest.importorskip("dask.distributed")

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMOKE = ROOT.parent / "shared" / "data" / "smoke-seq"


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with Client(lc) as client:
            yield lc, client


def make_frames(murk_bin, tmp_path):
    for frame, res in ((1, 20), (2, 28), (3, 36)):
        r = subprocess.run([murk_bin, "gen-cloud", str(tmp_path / f"cloud.{frame:04d}.vdb"), "--resolution", str(res)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    scene = {
        "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "resolution": [20, 14]},
        "lights": [{"type": "environment", "radiance": 1}, {"type": "directional", "direction": [0, -1, 0], "irradiance": 2}],
        "media": [{"type": "vdb", "file": "cloud.####.vdb", "sigma_s": 4}],
        "render": {"integrator": "path", "spp": 2, "seed": 3},
    }
    path = tmp_path / "seq.json"
    path.write_text(json.dumps(scene))
    return path


def test_frames_on_cluster_equal_cli(cluster, murk_bin, tmp_path):
    lc, client = cluster
    scene = make_frames(murk_bin, tmp_path)
    (tmp_path / "cli").mkdir()
    (tmp_path / "dask").mkdir()
    r = subprocess.run([murk_bin, "render", str(scene), "--frames", "1-3", "-o", str(tmp_path / "cli" / "f.####.exr"), "-q"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    status = murk.cluster.render_frames(client, str(scene), [1, 2, 3], str(tmp_path / "dask" / "f.####.exr"))
    assert status == {1: None, 2: None, 3: None}
    for f in (1, 2, 3):
        a, _, _ = murk.read_exr(str(tmp_path / "cli" / f"f.{f:04d}.exr"))
        b, _, _ = murk.read_exr(str(tmp_path / "dask" / f"f.{f:04d}.exr"))
        np.testing.assert_array_equal(a, b)
    # A missing frame is reported, the others render.
    (tmp_path / "cloud.0002.vdb").unlink()
    status = murk.cluster.render_frames(client, str(scene), [1, 2, 3], str(tmp_path / "dask" / "g.####.exr"))
    assert status[1] is None and status[3] is None and "cloud.0002.vdb" in status[2]


def test_tiles_on_cluster_equal_single_render(cluster, tmp_path):
    lc, client = cluster
    scene = murk.Scene.from_dict({
        "camera": {"position": [0, 0.3, 3], "look_at": [0, 0, 0], "resolution": [37, 23]},
        "lights": [{"type": "point", "position": [0.5, 2, 1], "intensity": 5}],
        "shapes": [{"type": "quad", "corner": [-3, -0.5, 3], "u": [6, 0, 0], "v": [0, 0, -6]}],
        "media": [{"type": "homogeneous", "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5], "sigma_s": 2}],
        "render": {"integrator": "path", "spp": 3},
    })
    beauty, alpha, _ = murk.cluster.render_tiles(client, scene, tile=16)
    single = murk.render(scene, threads=2)
    np.testing.assert_array_equal(beauty, single.beauty)
    np.testing.assert_array_equal(alpha, single.alpha)


def test_cli_scheduler_flag(cluster, murk_bin, tmp_path):
    lc, client = cluster
    scene = make_frames(murk_bin, tmp_path)
    env = dict(os.environ, MURK_PYTHON=sys.executable)
    out = tmp_path / "c.####.exr"
    r = subprocess.run([murk_bin, "render", str(scene), "--frames", "1-2", "-o", str(out), "--scheduler", lc.scheduler_address, "-q"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "c.0001.exr").exists() and (tmp_path / "c.0002.exr").exists()
    # One frame split in tiles from the CLI equals the plain CLI render.
    one = tmp_path / "one.json"
    s = json.loads(scene.read_text())
    s["media"][0]["file"] = "cloud.0003.vdb"
    one.write_text(json.dumps(s))
    r = subprocess.run([murk_bin, "render", str(one), "-o", str(tmp_path / "t.exr"), "--scheduler", lc.scheduler_address,
                        "--tile", "8", "-q"], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([murk_bin, "render", str(one), "-o", str(tmp_path / "p.exr"), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(murk.read_exr(str(tmp_path / "t.exr"))[0], murk.read_exr(str(tmp_path / "p.exr"))[0])


@pytest.mark.skipif(not SMOKE.is_dir(), reason=f"{SMOKE} is absent (third-party smoke cache)")
def test_python_sequence_equals_cli_on_smoke_cache(murk_bin, tmp_path):
    s = json.loads((ROOT / "scenes" / "smoke-seq.json").read_text())
    s["media"][0]["file"] = str(SMOKE / "fluid_data_####.vdb")
    s["camera"]["resolution"] = [24, 24]
    s["render"]["spp"] = 2
    path = tmp_path / "smoke.json"
    path.write_text(json.dumps(s))
    r = subprocess.run([murk_bin, "render", str(path), "--frames", "150-152", "-o", str(tmp_path / "c.####.exr"), "-q"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    status = murk.render_sequence(str(path), [150, 151, 152], str(tmp_path / "p.####.exr"))
    assert all(v is None for v in status.values()), status
    for f in (150, 151, 152):
        np.testing.assert_array_equal(murk.read_exr(str(tmp_path / f"c.{f:04d}.exr"))[0],
                                      murk.read_exr(str(tmp_path / f"p.{f:04d}.exr"))[0])


def test_skip_existing_on_cluster_rerenders_truncated_frames(cluster, murk_bin, tmp_path, capfd):
    # --skip-existing through the cluster keeps whole frames and renders a
    # truncated or garbage one again, as the CLI does (issue 14, item 6).
    lc, client = cluster
    scene = make_frames(murk_bin, tmp_path)
    out = str(tmp_path / "s.####.exr")
    assert murk.cluster.render_frames(client, str(scene), [1, 2, 3], out) == {1: None, 2: None, 3: None}
    f1, f2, f3 = (tmp_path / f"s.{f:04d}.exr" for f in (1, 2, 3))
    whole = f2.read_bytes()
    pixels = murk.read_exr(str(f2))[0]
    f2.write_bytes(whole[: len(whole) // 2])
    f3.write_bytes(b"garbage")
    stamp = f1.stat().st_mtime_ns
    assert murk.cluster.render_frames(client, str(scene), [1, 2, 3], out, skip_existing=True) == {1: None, 2: None, 3: None}
    assert f1.stat().st_mtime_ns == stamp  # kept
    np.testing.assert_array_equal(murk.read_exr(str(f2))[0], pixels)  # rendered again
    assert murk.unfinished_output(str(f3)) is None
    # The Python sequence API makes the same test.
    f2.write_bytes(b"")
    status = murk.render_sequence(str(scene), [1, 2], out, skip_existing=True)
    assert status == {1: None, 2: None}
    assert f1.stat().st_mtime_ns == stamp and murk.unfinished_output(str(f2)) is None
    assert "s.0002.exr exists but is not a complete image" in capfd.readouterr().err


def test_stats_json_on_cluster(cluster, murk_bin, tmp_path):
    lc, client = cluster
    scene = make_frames(murk_bin, tmp_path)
    env = dict(os.environ, MURK_PYTHON=sys.executable)
    r = subprocess.run([murk_bin, "render", str(scene), "--frames", "1-2", "-o", str(tmp_path / "c.####.exr"),
                        "--stats-json", str(tmp_path / "c.####.json"), "--scheduler", lc.scheduler_address, "-q"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    # Per frame: the statistics the plain CLI writes for that frame.
    r = subprocess.run([murk_bin, "render", str(scene), "--frames", "2", "-o", str(tmp_path / "p.exr"),
                        "--stats-json", str(tmp_path / "p.json"), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    a = json.loads((tmp_path / "c.0002.json").read_text())["stats"]
    b = json.loads((tmp_path / "p.json").read_text())["stats"]
    assert a.keys() == b.keys()
    for name in b:
        if b[name]["deterministic"]:
            assert a[name] == b[name], name
    # One frame in tiles: per-pixel work adds up to the single render's, and
    # the header carries the merged statistics too.
    one = tmp_path / "one.json"
    s = json.loads(scene.read_text())
    s["media"][0]["file"] = "cloud.0003.vdb"
    one.write_text(json.dumps(s))
    r = subprocess.run([murk_bin, "render", str(one), "-o", str(tmp_path / "t.exr"), "--scheduler", lc.scheduler_address,
                        "--tile", "8", "--stats-json", str(tmp_path / "t.json"), "-q"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([murk_bin, "render", str(one), "-o", str(tmp_path / "p1.exr"), "--stats-json",
                        str(tmp_path / "p1.json"), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    t = json.loads((tmp_path / "t.json").read_text())
    p = json.loads((tmp_path / "p1.json").read_text())["stats"]
    assert t["tiles"] == 3 * 2  # 20 x 14 pixels in 8-pixel tiles
    for name in ("samples", "camera_paths", "rays", "flights", "scatter_events", "media_memory_bytes"):
        assert t["stats"][name]["value"] == p[name]["value"], name
    for k in ("count", "sum", "min", "max"):
        assert t["stats"]["march_steps"][k] == p["march_steps"][k]
    _, _, md = murk.read_exr(str(tmp_path / "t.exr"))
    assert md["murk:stats:samples"] == str(p["samples"]["value"])
    assert md["murk:stats:rays"] == str(p["rays"]["value"])
