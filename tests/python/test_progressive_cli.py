"""render.time_limit / --time and render.progressive from the command line:
the --time/--spp conflict, the work recorded in the EXR header, and that a
budgeted image is the image of its pass count."""
import json
import subprocess

import numpy as np
import pytest

import murk

SCENE = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [12, 9]},
    "lights": [{"type": "environment", "radiance": 1}],
    "media": [{"type": "homogeneous", "min": [-0.8, -0.8, -0.8], "max": [0.8, 0.8, 0.8], "sigma_s": 3,
               "phase": {"type": "hg", "g": 0.6}}],
    "render": {"integrator": "photon", "spp": 1, "photons": {"volume": 2000},
               "march": {"mode": "fixed", "step": 0.1}},
}


def run(murk_bin, *args):
    return subprocess.run([murk_bin, *args], capture_output=True, text=True, timeout=120)


def write(tmp_path, scene):
    p = tmp_path / "s.json"
    p.write_text(json.dumps(scene))
    return str(p)


def test_time_and_spp_are_exclusive(murk_bin, tmp_path):
    s = write(tmp_path, SCENE)
    r = run(murk_bin, "render", s, "-o", str(tmp_path / "a.exr"), "--time", "2", "--spp", "4")
    assert r.returncode == 2
    assert "--time and --spp" in r.stderr and "drop --spp" in r.stderr and "drop --time" in r.stderr
    for bad in ("0", "-1", "abc", "nan"):
        r = run(murk_bin, "render", s, "-o", str(tmp_path / "a.exr"), "--time", bad)
        assert r.returncode == 2 and "--time" in r.stderr, bad


def test_bad_progressive_keys_name_their_path(murk_bin, tmp_path):
    s = write(tmp_path, dict(SCENE, render=dict(SCENE["render"], progressive={"passes": 2, "alpha": 1.5})))
    r = run(murk_bin, "render", s, "-o", str(tmp_path / "a.exr"), "-q")
    assert r.returncode == 1 and "render.progressive.alpha" in r.stderr


@pytest.mark.slow
def test_time_budget_is_recorded_and_deterministic_in_its_passes(murk_bin, tmp_path):
    for integrator in ("photon", "path"):
        s = write(tmp_path, dict(SCENE, render=dict(SCENE["render"], integrator=integrator)))
        t = tmp_path / f"t-{integrator}.exr"
        r = run(murk_bin, "render", s, "-o", str(t), "--time", "1.5", "-q")
        assert r.returncode == 0, r.stderr
        rgb, _, meta = murk.read_exr(str(t))
        passes = int(meta["murk:stats:passes"])
        assert passes >= 1
        assert float(meta["murk:time_limit"]) == 1.5
        assert float(meta["murk:stats:wall_seconds"]) > 0
        # A later pass cut off by the budget is discarded (the image below
        # must still be the image of `passes` whole passes).
        assert meta["murk:stats:passes_discarded"] in ("0", "1")
        assert json.loads(meta["murk:settings"])["progressive.passes"] == str(passes)
        p = tmp_path / f"p-{integrator}.exr"
        r = run(murk_bin, "render", s, "-o", str(p), "-q", "--threads", "1",
                "--set", f"render.progressive.passes={passes}")
        assert r.returncode == 0, r.stderr
        np.testing.assert_array_equal(rgb, murk.read_exr(str(p))[0])


@pytest.mark.slow
def test_checkpoint_and_resume_give_the_uninterrupted_image(murk_bin, tmp_path):
    s = write(tmp_path, SCENE)
    full = tmp_path / "full.exr"
    r = run(murk_bin, "render", s, "-o", str(full), "-q", "--set", "render.progressive.passes=4")
    assert r.returncode == 0, r.stderr
    # Checkpoints after every pass; the finished file is the full render's.
    ck = tmp_path / "ck.exr"
    r = run(murk_bin, "render", s, "-o", str(ck), "-q", "--threads", "1", "--checkpoint", "0.0001",
            "--set", "render.progressive.passes=4")
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(murk.read_exr(str(ck))[0], murk.read_exr(str(full))[0])
    assert "murk:checkpoint" not in murk.read_exr(str(ck))[2]
    # Two passes, then resumed to four: the same image as four at once.
    part = tmp_path / "part.exr"
    r = run(murk_bin, "render", s, "-o", str(part), "-q", "--set", "render.progressive.passes=2")
    assert r.returncode == 0, r.stderr
    r = run(murk_bin, "render", s, "-o", str(part), "-q", "--resume", "--set", "render.progressive.passes=4")
    assert r.returncode == 0, r.stderr
    rgb, _, meta = murk.read_exr(str(part))
    assert meta["murk:stats:passes"] == "4"
    np.testing.assert_array_equal(rgb, murk.read_exr(str(full))[0])
    # A different seed cannot be resumed.
    r = run(murk_bin, "render", s, "-o", str(part), "-q", "--resume", "--seed", "3")
    assert r.returncode == 1 and "cannot resume" in r.stderr and "murk:seed" in r.stderr
    r = run(murk_bin, "render", s, "-o", str(part), "--checkpoint", "0")
    assert r.returncode == 2 and "--checkpoint" in r.stderr
