"""Signals and interrupted writers (issue 14, items 4 and 6): SIGINT/SIGTERM
stop a render with 130/143 and leave the previous output untouched; kill -9
at any moment never leaves a partial output; two renders writing one path
end with one complete image; --skip-existing re-renders a truncated file.
Times printed here are from a shared machine: bounds are loose on purpose."""
import json
import random
import signal
import subprocess
import time

import pytest

SCENE = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [64, 48]},
    "lights": [{"type": "environment", "radiance": 0.5}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.5}],
    "render": {"integrator": "path", "spp": 1},
}


def scene_file(tmp_path, name="s.json", **render):
    s = json.loads(json.dumps(SCENE))
    s["render"].update(render)
    p = tmp_path / name
    p.write_text(json.dumps(s))
    return p


def photon_scene(tmp_path):
    """Long photon tracing (the preprocess does not poll the cancel flag)."""
    s = json.loads(json.dumps(SCENE))
    s["media"] = [{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_s": 2}]
    s["render"] = {"integrator": "photon", "spp": 1, "photons": {"volume": 50_000_000}, "memory_limit": "16G"}
    p = tmp_path / "photon.json"
    p.write_text(json.dumps(s))
    return p


def readable(murk_bin, path):
    r = subprocess.run([murk_bin, "compare", str(path), str(path), "--no-flip", "--json"],
                       capture_output=True, text=True, timeout=60)
    return r.returncode == 0


@pytest.fixture
def old_output(murk_bin, tmp_path):
    out = tmp_path / "out.exr"
    r = subprocess.run([murk_bin, "render", str(scene_file(tmp_path, "old.json")), "-o", str(out), "-q"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return out


def start(murk_bin, scene, out, *extra):
    return subprocess.Popen([murk_bin, "render", str(scene), "-o", str(out), "-q", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_started(p, seconds):
    time.sleep(seconds)
    assert p.poll() is None, "render ended before the signal: " + p.stderr.read()


def no_temp_files(out):
    return [q.name for q in out.parent.iterdir() if q.name.startswith("." + out.name)] == []


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_render_and_keeps_old_output(murk_bin, tmp_path, old_output, sig, code):
    before = old_output.read_bytes()
    p = start(murk_bin, scene_file(tmp_path, spp=100000), old_output, "--threads", "2")
    wait_started(p, 1.5)
    t0 = time.monotonic()
    p.send_signal(sig)
    p.wait(timeout=30)
    elapsed = time.monotonic() - t0
    print(f"{signal.Signals(sig).name}: exited {p.returncode} after {elapsed:.2f} s")
    assert p.returncode == code, p.stderr.read()
    assert "interrupted" in p.stderr.read()
    assert old_output.read_bytes() == before and no_temp_files(old_output)
    assert elapsed < 10  # within a second on a quiet machine; loose for a loaded one


@pytest.mark.slow
def test_signal_during_photon_tracing_and_second_sigint(murk_bin, tmp_path, old_output):
    before = old_output.read_bytes()
    scene = photon_scene(tmp_path)
    # One SIGINT: photon tracing polls the flag per photon path and the render
    # stops by itself, or the watchdog ends the process a second later.
    p = start(murk_bin, scene, old_output)
    wait_started(p, 1.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    p.wait(timeout=30)
    print(f"photon tracing, one SIGINT: exited {p.returncode} after {time.monotonic() - t0:.2f} s")
    assert p.returncode == 130
    err = p.stderr.read()
    # Which of the two ends it depends on the machine's load (how long the
    # photon maps and the first pixels take after tracing stops): either way
    # exit 130 and the old output untouched.
    assert "interrupted by SIGINT" in err or "stopping the work in progress" in err, err
    assert old_output.read_bytes() == before and no_temp_files(old_output)
    # Two: at once (or, if the first already stopped the render, cleanly).
    p = start(murk_bin, scene, old_output)
    wait_started(p, 1.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    time.sleep(0.2)  # two pending SIGINTs would merge into one
    p.send_signal(signal.SIGINT)
    p.wait(timeout=30)
    print(f"photon tracing, two SIGINTs: exited {p.returncode} after {time.monotonic() - t0:.2f} s")
    assert p.returncode == 130
    err = p.stderr.read()
    assert "second SIGINT: exiting now" in err or "interrupted by SIGINT" in err, err
    assert old_output.read_bytes() == before and no_temp_files(old_output)


@pytest.mark.slow
def test_kill_9_at_random_moments_never_leaves_a_partial_output(murk_bin, tmp_path, old_output):
    before = old_output.read_bytes()
    scene = scene_file(tmp_path, spp=64)
    rng = random.Random(14)
    outcomes = {"old": 0, "new": 0}
    for _ in range(10):
        p = start(murk_bin, scene, old_output, "--threads", "1")
        time.sleep(rng.uniform(0.0, 1.5))
        p.kill()
        p.wait(timeout=30)
        data = old_output.read_bytes()
        if data == before:
            outcomes["old"] += 1
        else:  # the render finished before the kill: a whole new image
            assert readable(murk_bin, old_output)
            outcomes["new"] += 1
            before = data
    print("kill -9 outcomes:", outcomes)
    # A killed writer may leave its temporary file (never the output name).
    for q in old_output.parent.iterdir():
        assert q.name in ("out.exr", "s.json", "old.json") or q.name.startswith(".out.exr.tmp"), q.name


@pytest.mark.slow
def test_concurrent_writers_end_with_one_complete_image(murk_bin, tmp_path):
    a, b = scene_file(tmp_path, "a.json", spp=8), scene_file(tmp_path, "b.json", spp=8, seed=7)
    refs = []
    for s in (a, b):
        ref = tmp_path / (s.stem + "-ref.exr")
        assert subprocess.run([murk_bin, "render", str(s), "-o", str(ref), "-q"], timeout=60).returncode == 0
        refs.append(ref.read_bytes())
    out = tmp_path / "same.exr"
    for _ in range(3):
        ps = [start(murk_bin, s, out, "--threads", "1") for s in (a, b)]
        for p in ps:
            assert p.wait(timeout=120) == 0, p.stderr.read()
        assert readable(murk_bin, out)
        # EXR metadata carries the time: compare pixels, not bytes.
        r = [subprocess.run([murk_bin, "compare", str(out), str(tmp_path / (s.stem + "-ref.exr")), "--no-flip",
                             "--json"], capture_output=True, text=True, timeout=60) for s in (a, b)]
        rmse = [json.loads(x.stdout)["rmse"] for x in r]
        assert min(rmse) == 0.0, rmse
        assert no_temp_files(out)


def test_skip_existing_rerenders_truncated_outputs(murk_bin, tmp_path, old_output):
    scene = scene_file(tmp_path)
    r = subprocess.run([murk_bin, "render", str(scene), "-o", str(old_output), "--skip-existing"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "skipping" in r.stderr
    data = old_output.read_bytes()
    for bad in (data[: len(data) // 2], b"", b"garbage"):
        old_output.write_bytes(bad)
        r = subprocess.run([murk_bin, "render", str(scene), "-o", str(old_output), "--skip-existing", "-q"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        assert "not a complete image" in r.stderr and "rendering it again" in r.stderr
        assert readable(murk_bin, old_output)
    # Frame sequences too.
    seq = tmp_path / "f####.exr"
    r = subprocess.run([murk_bin, "render", str(scene), "-o", str(seq), "--frames", "1-2", "-q"], timeout=60)
    assert r.returncode == 0
    (tmp_path / "f0002.exr").write_bytes(b"EXR?")
    r = subprocess.run([murk_bin, "render", str(scene), "-o", str(seq), "--frames", "1-2", "--skip-existing"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "f0002.exr exists but is not a complete image" in r.stderr
    assert "1 frame rendered, 1 skipped" in r.stderr
