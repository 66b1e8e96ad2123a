"""murk stability --fast (the CI part of the stability suite) and its verdict logic."""
import json
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def fast(murk_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("stability")
    out = d / "out"
    r = subprocess.run([murk_bin, "stability", "--fast", "-o", str(out), "--cache", str(d / "cache"), "-q"],
                       capture_output=True, text=True, env=dict(os.environ, MURK_PYTHON=sys.executable), timeout=600)
    assert r.returncode == 0, r.stderr
    return out, json.loads((out / "stability.json").read_text())


@pytest.mark.slow  # the fast suite renders every stability scene (~1 min)
def test_fast_suite_finite_and_bounded(fast):
    out, data = fast
    suite = json.loads((ROOT / "scenes" / "stability" / "suite.json").read_text())
    assert {c["scene"] for c in data["checks"]} == set(suite["modes"]["fast"]["scenes"])
    for c in data["checks"]:
        where = f"{c['scene']} / {c['method']}"
        assert c["status"] != "FAIL", (where, c["reasons"])
        assert c["nonfinite_pixels"] == 0 and c["nan_samples"] == 0, where
        assert c["march_steps_max"] < suite["limits"]["march_steps_max"], where
        assert c["tracking_steps_per_flight_max"] < suite["limits"]["tracking_steps_per_flight"], where
    for r in data["runs"]:
        assert not r.get("error"), r
        assert r["nonfinite_pixels"] == 0 and r["nan_samples"] == 0


@pytest.mark.slow  # the fast suite renders every stability scene (~1 min)
def test_fast_suite_path_error_falls_with_budget(fast):
    _, data = fast
    path = [c for c in data["checks"] if c["method"] == "path"]
    assert len(path) >= 5
    for c in path:
        errs = c["rmse_steps"]
        assert len(errs) == 3 and c["trend"].startswith("falls"), (c["scene"], c["rmse_by_step"])
        # Below twice the reference's own noise the curve is flat (the
        # volume-caustic reference, 256 spp of caustics the path tracer finds
        # only by chance, is noisier than the stratified renders it judges).
        assert errs[2] < errs[0] or errs[2] <= 2 * c["reference_noise_rmse"], (c["scene"], errs)


@pytest.mark.slow  # the fast suite renders every stability scene (~1 min)
def test_fast_suite_report(fast):
    out, _ = fast
    html = (out / "report.html").read_text()
    assert html.count('src="data:image/png;base64,') == 2
    assert not re.search(r"https?://", html)
    assert "PASS" in html and "optical-depth-5000" in html
    assert (out / "checks.csv").read_text().startswith("scene,method,status")


# The verdicts themselves, on made-up runs (so a broken check cannot pass silently).
def _runs(errs, **extra):
    return [dict({"step": s, "rmse": e, "wall_s": 1.0, "nonfinite_pixels": 0, "nan_samples": 0}, **extra)
            for s, e in enumerate(errs)]


def test_verdicts():
    from murk.stability import check

    lim = {"march_steps_max": 100, "wall_s": 10}
    assert check(_runs([0.4, 0.2, 0.1]), lim, 0.01, [0, 1, 2])["status"] == "PASS"
    rising = check(_runs([0.4, 0.5, 0.1]), lim, 0.01, [0, 1, 2])
    assert rising["status"] == "FLAG" and "does not fall at step 1" in rising["trend"]
    # At the reference's noise floor a flat error is not a failure to converge.
    assert check(_runs([0.4, 0.015, 0.016]), lim, 0.01, [0, 1, 2])["status"] == "PASS"
    nan = check(_runs([0.4, 0.2], nan_samples=3), lim, 0.01, [0, 1])
    assert nan["status"] == "FAIL" and "NaN" in nan["reasons"]
    steps = check(_runs([0.4, 0.2], **{"stat:march_steps_max": 1000}), lim, 0.01, [0, 1])
    assert steps["status"] == "FAIL" and "marcher steps" in steps["reasons"]
    spread = [dict(r, seed=k) for k, e in enumerate([0.1, 0.1, 0.9]) for r in _runs([e])]
    assert check(spread, lim, 0.01, [0])["status"] == "FLAG"
