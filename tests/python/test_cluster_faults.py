"""Faults on a cluster (issue 14, item 5): a worker process killed in the
middle of a frame loses nothing (Dask runs the task again elsewhere; the
output is written once, by rename), and a frame that fails on bad input
fails once with its message instead of being retried on every worker."""
import json
import os
import signal
import subprocess
import time

import pytest

pytest.importorskip("murk")
import murk.cluster  # noqa: E402
distributed = pytest.importorskip("dask.distributed")


def scene_file(tmp_path, spp):
    scene = {
        "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [48, 36]},
        "lights": [{"type": "environment", "radiance": 0.5}],
        "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.5}],
        "media": [{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_s": 1}],
        "render": {"integrator": "path", "spp": spp},
    }
    p = tmp_path / "s.json"
    p.write_text(json.dumps(scene))
    return p


@pytest.mark.slow
def test_killed_worker_loses_no_frame(murk_bin, tmp_path):
    from dask.distributed import Client, LocalCluster
    scene = scene_file(tmp_path, spp=256)
    out = str(tmp_path / "f.####.exr")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with Client(lc) as client:
            client.wait_for_workers(2)
            futures = [client.submit(murk.cluster._frame_task, str(scene), [], f, out, 1, False, False, pure=False,
                                     key=f"fault-frame-{f}") for f in (1, 2, 3, 4)]
            # Wait until a frame is running, then kill the worker process running it.
            victim = None
            for _ in range(600):
                processing = client.processing()
                busy = [w for w, keys in processing.items() if keys]
                if busy:
                    victim = busy[0]
                    break
                time.sleep(0.05)
            assert victim is not None
            time.sleep(0.5)
            pid = client.run(os.getpid, workers=[victim])[victim]
            os.kill(pid, signal.SIGKILL)
            results = client.gather(futures)
    assert results == [None] * 4, results
    for f in (1, 2, 3, 4):
        p = tmp_path / f"f.{f:04d}.exr"
        r = subprocess.run([murk_bin, "compare", str(p), str(p), "--no-flip", "--json"], capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 0, r.stderr
    # No temporary files left by the killed writer under the output names.
    assert sorted(q.name for q in tmp_path.iterdir() if q.name.startswith("f.")) == [
        f"f.{f:04d}.exr" for f in (1, 2, 3, 4)]


def test_bad_frame_fails_once_with_its_message(tmp_path):
    from dask.distributed import Client, LocalCluster
    scene = scene_file(tmp_path, spp=1)
    s = json.loads(scene.read_text())
    s["media"] = [{"type": "vdb", "file": str(tmp_path / "missing.####.vdb")}]
    scene.write_text(json.dumps(s))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with Client(lc) as client:
            status = murk.cluster.render_frames(client, str(scene), [1, 2], str(tmp_path / "g.####.exr"))
    for f in (1, 2):
        assert status[f] and "missing.000%d.vdb" % f in status[f], status
    assert not list(tmp_path.glob("g.*"))
