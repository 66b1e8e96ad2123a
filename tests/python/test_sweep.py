"""murk sweep (quick config on a tiny scene), murk compare's FLIP, and config errors."""
import csv
import importlib.util
import json
import math
import os
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

QUICK = ROOT / "scenes" / "sweeps" / "quick.json"

TINY = {
    "camera": {"position": [0, 1.0, 4.0], "look_at": [0, 0.7, 0], "fov": 40, "resolution": [32, 24]},
    "lights": [
        {"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 12},
        {"type": "environment", "radiance": 0.05},
    ],
    "shapes": [
        {"type": "quad", "corner": [-3, 0, 3], "u": [6, 0, 0], "v": [0, 0, -6]},
        {"type": "box", "min": [-0.4, 0, -0.4], "max": [0.4, 0.8, 0.4]},
    ],
    "media": [{"type": "homogeneous", "min": [-3, 0, -3], "max": [3, 2.6, 3], "sigma_s": 0.25, "sigma_a": 0.02,
               "phase": {"type": "hg", "g": 0.3}}],
    "render": {"integrator": "path", "max_depth": 8},
}


def env():
    # The Python that runs `murk sweep` must be this one (it has numpy, matplotlib, flip-evaluator if installed).
    return dict(os.environ, MURK_PYTHON=sys.executable)


def has_flip():
    return importlib.util.find_spec("flip_evaluator") is not None


@pytest.fixture(scope="module")
def sweep(murk_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    scene = d / "tiny.json"
    scene.write_text(json.dumps(TINY))
    out = d / "out"
    r = subprocess.run([murk_bin, "sweep", str(scene), "--config", str(QUICK), "-o", str(out), "--cache",
                        str(d / "cache"), "-q"], capture_output=True, text=True, env=env(), timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_sweep_writes_runs_with_every_metric(sweep):
    rows = read_csv(sweep / "runs.csv")
    cfg = json.loads(QUICK.read_text())
    expected_runs = sum(len(next(iter((f["ladder"] if isinstance(f["ladder"], dict) else cfg["ladders"][f["ladder"]]).values())))
                        for f in cfg["families"])
    assert len(rows) == expected_runs
    for col in ("family", "budget", "seed", "wall_s", "peak_rss_mb", "rmse", "relmse", "mae", "ssim", "flip",
                "nonfinite_pixels", "nan_samples", "stat:samples_per_second", "render_s"):
        assert col in rows[0], col
    for r in rows:
        assert not r["error"], r["error"]
        for col in ("wall_s", "peak_rss_mb", "rmse", "relmse", "mae", "ssim", "render_s"):
            assert math.isfinite(float(r[col])), (col, r)
        assert float(r["wall_s"]) > 0 and float(r["peak_rss_mb"]) > 10  # a real process: tens of MB at least
        assert int(r["nonfinite_pixels"]) == 0 and int(r["nan_samples"]) == 0
        assert (r["flip"] != "") == has_flip()
        # The reference is a murk reference: its own noise comes off every squared error.
        assert 0 <= float(r["rmse_noise_corrected"]) < float(r["rmse"])
        assert float(r["relmse_noise_corrected"]) < float(r["relmse"])
    # Photon runs carry the photon statistics from their EXR header.
    photon = [r for r in rows if r["family"] == "photon"]
    assert photon and all(float(r["stat:photons.emitted"]) > 0 for r in photon)
    data = json.loads((sweep / "runs.json").read_text())
    assert data["reference"]["noise_rmse"] > 0
    assert data["machine"]["cores"] >= 1 and data["machine"]["cpu"]
    assert len(data["runs"]) == expected_runs and "settings" in data["runs"][0]
    summary = read_csv(sweep / "summary.csv")
    assert {s["family"] for s in summary} == {f["name"] for f in cfg["families"]}


@pytest.mark.slow
def test_replot_measures_metrics_the_runs_lack(murk_bin, sweep, tmp_path):
    """A sweep recorded before the noise-corrected metrics existed gets them from its EXRs on --replot."""
    out = tmp_path / "old"
    shutil.copytree(sweep, out)
    data = json.loads((out / "runs.json").read_text())
    want = {r["run_id"]: r["relmse_noise_corrected"] for r in data["runs"]}
    for r in data["runs"]:
        del r["rmse_noise_corrected"], r["relmse_noise_corrected"]
    (out / "runs.json").write_text(json.dumps(data))
    r = subprocess.run([murk_bin, "sweep", "unused.json", "--replot", "-o", str(out), "-q"], capture_output=True,
                       text=True, env=env(), timeout=300)
    assert r.returncode == 0, r.stderr
    got = {r["run_id"]: r["relmse_noise_corrected"] for r in json.loads((out / "runs.json").read_text())["runs"]}
    assert got == pytest.approx(want)


@pytest.mark.slow
def test_path_error_falls_with_spp(sweep):
    rows = sorted((r for r in read_csv(sweep / "runs.csv") if r["family"] == "path"), key=lambda r: int(r["budget"]))
    assert [int(r["budget"]) for r in rows] == [2, 8, 32]
    for metric in ("rmse", "relmse"):
        errs = [float(r[metric]) for r in rows]
        # 4x the samples: the error (MSE-like) should fall clearly at each step.
        assert errs[1] < 0.8 * errs[0] and errs[2] < 0.8 * errs[1], (metric, errs)


@pytest.mark.slow
def test_sweep_charts_and_self_contained_report(sweep):
    for png in ("error_vs_time.png", "error_vs_time_rmse.png", "error_vs_memory.png", "equal_time.png"):
        data = (sweep / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000, png
    html = (sweep / "report.html").read_text()
    assert html.count('src="data:image/png;base64,') == 4
    assert not re.search(r"https?://", html), "the report must not need the network"
    assert "<table" in html and "noise" in html and "cores" in html
    # No temporary files left behind by the atomic writes.
    assert not [p for p in os.listdir(sweep) if p.endswith(".tmp")]


def test_python_m_sweep_help(tmp_path):
    r = subprocess.run([sys.executable, "-m", "murk.sweep", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--config" in r.stdout


@pytest.mark.parametrize("mutate, where", [
    (lambda c: c["families"][1].__setitem__("ladder", {"render.spp": 3}), "families[1].ladder.render.spp"),
    (lambda c: c["families"][0].__setitem__("set", {"render.spp": {"x_default": -1}}), "families[0].set.render.spp.x_default"),
    (lambda c: c.__setitem__("metric", "psnr"), "metric"),
    (lambda c: c["families"][0].__setitem__("colour", 1), "families[0]: unknown key \"colour\""),
    (lambda c: c["families"][2]["set"].__setitem__("render.final_gather.rayz", 2), "families[2]"),
])
def test_bad_config_names_file_and_json_path(murk_bin, tmp_path, mutate, where):
    cfg = json.loads(QUICK.read_text())
    mutate(cfg)
    bad = tmp_path / "bad-sweep.json"
    bad.write_text(json.dumps(cfg))
    scene = tmp_path / "tiny.json"
    scene.write_text(json.dumps(TINY))
    r = subprocess.run([murk_bin, "sweep", str(scene), "--config", str(bad), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, env=env(), timeout=120)
    assert r.returncode == 1
    assert str(bad) in r.stderr and where in r.stderr, r.stderr
    assert not (tmp_path / "o" / "runs.csv").exists()  # nothing ran


def test_invalid_json_config(murk_bin, tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text('{"families": [\n  {"name": "path",}\n]}')
    scene = tmp_path / "tiny.json"
    scene.write_text(json.dumps(TINY))
    r = subprocess.run([murk_bin, "sweep", str(scene), "--config", str(bad)], capture_output=True, text=True, env=env())
    assert r.returncode == 1 and f"{bad}: invalid JSON at line 2" in r.stderr, r.stderr


# ---------------------------------------------------------------------------
# FLIP in murk compare


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    import murk

    d = tmp_path_factory.mktemp("flip")
    rng = np.random.default_rng(3)
    ref = np.tile(np.linspace(0.05, 2.0, 48, dtype=np.float32)[None, :, None], (32, 1, 3))
    paths = {}
    for name, noise in (("ref", 0.0), ("low", 0.05), ("high", 0.5)):
        img = np.maximum(ref * (1 + noise * rng.standard_normal(ref.shape)), 0).astype(np.float32)
        paths[name] = d / f"{name}.exr"
        murk.write_exr(str(paths[name]), img)
    paths["small"] = d / "small.exr"
    murk.write_exr(str(paths["small"]), ref[:16, :24])
    return paths


def compare_json(murk_bin, a, b, extra_env=None):
    r = subprocess.run([murk_bin, "compare", str(a), str(b), "--json"], capture_output=True, text=True,
                       env=dict(env(), **(extra_env or {})))
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.skipif(not has_flip(), reason="flip-evaluator is not installed")
@pytest.mark.slow
def test_compare_reports_flip(murk_bin, images):
    same = compare_json(murk_bin, images["ref"], images["ref"])
    low = compare_json(murk_bin, images["low"], images["ref"])
    high = compare_json(murk_bin, images["high"], images["ref"])
    assert same["flip"] == 0
    assert 0 < low["flip"] < high["flip"] <= 1
    text = subprocess.run([murk_bin, "compare", str(images["high"]), str(images["ref"])], capture_output=True,
                          text=True, env=env()).stdout
    assert re.search(r"flip\s+0\.\d+", text) and "rmse" in text


def test_compare_without_flip_says_so(murk_bin, images):
    m = compare_json(murk_bin, images["low"], images["ref"], {"MURK_PYTHON": "/nonexistent/python"})
    assert m["flip"] is None and "flip-evaluator" in m["flip_unavailable"]
    assert m["rmse"] > 0  # the other metrics are unaffected
    r = subprocess.run([murk_bin, "compare", str(images["low"]), str(images["ref"])], capture_output=True, text=True,
                       env=dict(env(), MURK_PYTHON="/nonexistent/python"))
    assert r.returncode == 0 and "FLIP: unavailable" in r.stdout and "pip install flip-evaluator" in r.stdout
    r = subprocess.run([murk_bin, "compare", str(images["low"]), str(images["ref"]), "--json", "--no-flip"],
                       capture_output=True, text=True, env=env())
    assert json.loads(r.stdout)["flip"] is None


def test_compare_size_mismatch_is_an_error(murk_bin, images):
    r = subprocess.run([murk_bin, "compare", str(images["small"]), str(images["ref"])], capture_output=True,
                       text=True, env=env())
    assert r.returncode == 1 and "sizes differ" in r.stderr and "small.exr" in r.stderr


# --------------------------------------------------------------------------
# Time-budgeted ladders (--time points) and crossovers


def _load_sweep_module():
    from murk import sweep as sw
    return sw


def test_every_metric_has_a_chart_label():
    sw = _load_sweep_module()
    from murk import report
    assert set(sw.METRICS) <= set(report.METRIC_LABELS)


def test_crossovers_of_known_curves():
    sw = _load_sweep_module()
    # a: error 1/t^0.5 (slow start, keeps falling); b: flat at 0.2 after 1 s. log-log lines cross at t = 25.
    ts = [1, 4, 16, 64]
    summary = [{"family": "a", "step": i, "wall_s": t, "relmse": 1 / math.sqrt(t)} for i, t in enumerate(ts)]
    summary += [{"family": "b", "step": i, "wall_s": t, "relmse": 0.2} for i, t in enumerate(ts)]
    xs = sw.crossovers(summary, "a", "b", "wall_s", "relmse")
    assert len(xs) == 1 and xs[0]["leads_after"] == "a"
    assert xs[0]["time_s"] == pytest.approx(25.0, rel=1e-9)
    # No crossing where one curve stays below the other; none where the time ranges do not overlap.
    below = [{"family": "c", "step": i, "wall_s": t, "relmse": 0.01} for i, t in enumerate(ts)]
    assert sw.crossovers(summary + below, "c", "b", "wall_s", "relmse") == []
    late = [{"family": "d", "step": i, "wall_s": 100 + t, "relmse": 0.5} for i, t in enumerate(ts)]
    assert sw.crossovers(summary + late, "d", "b", "wall_s", "relmse") == []
    cfg = {"time": "wall", "metric": "relmse", "baselines": ["b"]}
    rows = sw.crossover_table(summary, cfg)
    assert rows[0]["family"] == "a" and "25 s (then a leads)" in rows[0]["crossings"]
    assert rows[0]["first_ratio"] == pytest.approx(5.0) and rows[0]["last_ratio"] == pytest.approx(0.625)


def test_time_points_are_checked():
    sw = _load_sweep_module()
    assert sw.parse_time_points("1,2,4.5") == [1.0, 2.0, 4.5]
    for bad in ("0,1", "2,1", "1,1", "x", "", "-1", "inf"):
        with pytest.raises(sw.ConfigError):
            sw.parse_time_points(bad)


@pytest.mark.slow
def test_time_ladder_sweep(murk_bin, tmp_path):
    """--time points replace each family's ladder by render.time_limit; photon runs more passes with more time."""
    scene = tmp_path / "tiny.json"
    scene.write_text(json.dumps(TINY))
    out = tmp_path / "out"
    r = subprocess.run([murk_bin, "sweep", str(scene), "--config", str(QUICK), "-o", str(out), "--cache",
                        str(tmp_path / "cache"), "--ref-spp", "64", "--time", "0.5,4", "--families", "path,photon",
                        # small passes, so the larger budget holds several even on a loaded machine
                        "--set", "render.photons.volume=4000", "--set", "render.photons.indirect=2000",
                        "--set", "render.photons.direct=1000",
                        "--time-axis", "cpu", "-q"], capture_output=True, text=True, env=env(), timeout=300)
    assert r.returncode == 0, r.stderr
    rows = read_csv(out / "runs.csv")
    assert sorted({x["family"] for x in rows}) == ["path", "photon"] and len(rows) == 4
    for x in rows:
        assert x["budget_key"] == "render.time_limit" and not x["error"]
        assert "render.time_limit=" in x["overrides"]
    # The photon integrator runs whole passes until the budget: more passes at 3 s than at 0.5 s.
    ph = sorted((x for x in rows if x["family"] == "photon"), key=lambda x: float(x["budget"]))
    assert int(ph[1]["stat:passes"]) > int(ph[0]["stat:passes"]) >= 1
    res = json.loads((out / "runs.json").read_text())
    assert "crossovers" in res and res["crossovers"] and res["crossovers"][0]["baseline"] in ("path", "photon")
    assert "Crossovers" in (out / "report.html").read_text()


def test_time_ladder_cli_errors(murk_bin, tmp_path):
    scene = tmp_path / "tiny.json"
    scene.write_text(json.dumps(TINY))
    r = subprocess.run([murk_bin, "sweep", str(scene), "--config", str(QUICK), "-o", str(tmp_path / "o"),
                        "--time", "2,1"], capture_output=True, text=True, env=env(), timeout=60)
    assert r.returncode == 1 and "--time" in r.stderr and "increasing" in r.stderr
    r = subprocess.run([murk_bin, "sweep", str(scene), "--config", str(QUICK), "-o", str(tmp_path / "o"),
                        "--time", "1", "--families", "path,nope"], capture_output=True, text=True, env=env(), timeout=60)
    assert r.returncode == 1 and "'nope'" in r.stderr and str(QUICK) in r.stderr
    assert not (tmp_path / "o" / "runs.csv").exists()
