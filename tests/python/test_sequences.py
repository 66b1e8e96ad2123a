"""Frame sequences: #### / %04d in VDB paths and outputs, resume, bad frames."""
import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMOKE = ROOT.parent / "shared" / "data" / "smoke-seq"


def run(murk_bin, *args):
    return subprocess.run([murk_bin, *args], capture_output=True, text=True, timeout=300)


def cloud_scene(pattern):
    return {
        "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "resolution": [24, 18]},
        "lights": [{"type": "environment", "radiance": 1}, {"type": "directional", "direction": [0, -1, 0], "irradiance": 2}],
        "media": [{"type": "vdb", "file": pattern, "sigma_s": 4}],
        "render": {"integrator": "path", "spp": 2},
    }


@pytest.mark.slow
def test_sequence_with_changing_voxel_size_resume_and_missing_frame(murk_bin, tmp_path):
    # Three frames whose voxel size (and so index bounds) differ.
    for frame, res in ((1, 24), (2, 32), (3, 40)):
        r = run(murk_bin, "gen-cloud", str(tmp_path / f"cloud.{frame:04d}.vdb"), "--resolution", str(res), "--seed", str(frame))
        assert r.returncode == 0, r.stderr
    scene = tmp_path / "seq.json"
    scene.write_text(json.dumps(cloud_scene("cloud.####.vdb")))
    out = tmp_path / "out"
    out.mkdir()
    r = run(murk_bin, "render", str(scene), "--frames", "1-3", "-o", str(out / "img.####.exr"), "-q")
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["img.0001.exr", "img.0002.exr", "img.0003.exr"]
    sizes = {n: (out / n).read_bytes() for n in names}
    assert len(set(sizes.values())) == 3  # different clouds, different images

    # Resume: existing frames are left alone, a removed one is rendered again.
    (out / "img.0002.exr").unlink()
    mtime1 = os.stat(out / "img.0001.exr").st_mtime_ns
    r = run(murk_bin, "render", str(scene), "--frames", "1-3", "-o", str(out / "img.%04d.exr"), "--skip-existing")
    assert r.returncode == 0, r.stderr
    assert "1 frame rendered, 2 skipped" in r.stderr
    assert os.stat(out / "img.0001.exr").st_mtime_ns == mtime1
    assert (out / "img.0002.exr").exists()

    # A missing frame is an error naming it; the other frames still render.
    (tmp_path / "cloud.0002.vdb").unlink()
    for n in names:
        (out / n).unlink()
    r = run(murk_bin, "render", str(scene), "--frames", "1-3", "-o", str(out / "img.####.exr"), "-q")
    assert r.returncode == 1
    assert "frame 2" in r.stderr and "cloud.0002.vdb" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["img.0001.exr", "img.0003.exr"]


def test_sequence_needs_a_pattern_in_the_output(murk_bin, tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(cloud_scene("cloud.####.vdb")))
    r = run(murk_bin, "render", str(scene), "--frames", "1-2", "-o", str(tmp_path / "flat.exr"))
    assert r.returncode == 2 and "frame pattern" in r.stderr
    r = run(murk_bin, "render", str(scene), "--frames", "5-1", "-o", str(tmp_path / "x.####.exr"))
    assert r.returncode == 2 and "--frames" in r.stderr


@pytest.mark.skipif(not SMOKE.is_dir(), reason=f"{SMOKE} is absent (third-party smoke cache)")
def test_real_smoke_cache_sequence(murk_bin, tmp_path):
    scene = tmp_path / "smoke.json"
    s = json.loads((ROOT / "scenes" / "smoke-seq.json").read_text())
    s["media"][0]["file"] = str(SMOKE / "fluid_data_####.vdb")
    s["camera"]["resolution"] = [32, 32]
    s["render"]["spp"] = 2
    scene.write_text(json.dumps(s))
    r = run(murk_bin, "render", str(scene), "--frames", "150-159:3", "-o", str(tmp_path / "s.####.exr"), "-q")
    assert r.returncode == 0, r.stderr
    outs = sorted(p.name for p in tmp_path.glob("s.*.exr"))
    assert outs == ["s.0150.exr", "s.0153.exr", "s.0156.exr", "s.0159.exr"]
    # The cache's active region and voxel size change between frames.
    infos = [run(murk_bin, "info", str(SMOKE / f"fluid_data_{f:04d}.vdb")).stdout for f in (150, 159)]
    assert infos[0] and infos[1] and infos[0] != infos[1]
