"""The stability suite: scenes built to break methods, ``murk stability``.

    murk stability [--fast] [-o OUTDIR] [--seeds N] [--threads N] [--suite suite.json] [--only NAME ...]
    python -m murk.stability ...        (the same)

Runs every scene of scenes/stability/suite.json with each of its methods at a
budget ladder that doubles, over several seeds, against a converged path
reference of that scene, and checks:

- finite: no NaN/Inf pixel in the EXR and no NaN/Inf sample dropped by the
  renderer (murk drops such samples and counts them; both must be 0) - FAIL;
- bounded: marcher steps per ray (max), tracking steps per free flight
  (mean) and wall time under the suite's limits - FAIL;
- trend: the mean RMSE over seeds falls at every doubling of the budget,
  unless it is already within twice the reference's noise - FLAG;
- spread: RMSE over seeds (sd / mean above 0.5 means unstable) - FLAG.

--fast is the reduced set the test suite runs (one seed, tiny images, the
path tracer at 3 budgets, photons at 1). Exit status 1 when a check FAILs.
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from . import report as rp
from .runs import (RunError, source_file, atomic_write_csv, atomic_write_json, compare, finite_or_none, machine_info, murk_bin,
                   reference, reference_seeds, render, run_seeds, set_args)
from .config import ConfigError, check_keys as _keys, check_ladder as _check_ladder
from .config import check_overrides as _check_overrides, expect as _expect, is_int as _is_int, read_json

RUN_COLUMNS = ["scene", "method", "step", "budget", "seed", "wall_s", "cpu_s", "load_1min", "peak_rss_mb", "rmse",
               "relmse", "mae", "ssim",
               "flip", "nonfinite_pixels", "nan_samples", "stat:march_steps_max", "stat:march_steps_mean",
               "tracking_steps_per_flight", "stat:photons.emitted", "stat:photons.memory_bytes", "overrides", "exr",
               "error"]
CHECK_COLUMNS = ["scene", "method", "status", "reasons", "runs", "nonfinite_pixels", "nan_samples", "march_steps_max",
                 "tracking_steps_per_flight_max", "wall_s_max", "rmse_by_step", "rmse_cv_max", "trend",
                 "reference_noise_rmse"]
SPREAD_CV_LIMIT = 0.5


def load_suite(path: str) -> Dict[str, Any]:
    suite = read_json(path, "stability suite")
    _expect(isinstance(suite, dict), path, "", "a JSON object", suite)
    _keys(suite, ["description", "limits", "methods", "scenes", "modes"], path, "")
    lim = suite.setdefault("limits", {})
    _keys(lim, ["march_steps_max", "tracking_steps_per_flight", "wall_s"], path, "limits")
    methods = suite.get("methods")
    _expect(isinstance(methods, dict) and methods, path, "methods", "an object of name -> method", methods)
    for name, m in methods.items():
        _expect(isinstance(m, dict), path, f"methods.{name}", "an object", m)
        _keys(m, ["set", "ladder"], path, f"methods.{name}")
        m.setdefault("set", {})
        _check_overrides(m["set"], path, f"methods.{name}.set")
        _check_ladder(m.get("ladder"), path, f"methods.{name}.ladder")
    scenes = suite.get("scenes")
    _expect(isinstance(scenes, list) and scenes, path, "scenes", "a non-empty array", scenes)
    for i, sc in enumerate(scenes):
        sp = f"scenes[{i}]"
        _expect(isinstance(sc, dict) and isinstance(sc.get("file"), str), path, sp, "an object with a \"file\"", sc)
        _keys(sc, ["file", "breaks", "methods", "ladders", "reference_spp"], path, sp)
        sc.setdefault("methods", list(methods))
        _expect(isinstance(sc["methods"], list) and all(m in methods for m in sc["methods"]), path, f"{sp}.methods",
                "a list of method names", sc["methods"])
        for mname, lad in sc.get("ladders", {}).items():
            _expect(mname in methods, path, f"{sp}.ladders", "method names as keys", mname)
            _check_ladder(lad, path, f"{sp}.ladders.{mname}")
        if "reference_spp" in sc:
            _expect(_is_int(sc["reference_spp"]) and sc["reference_spp"] >= 2, path, f"{sp}.reference_spp",
                    "an integer >= 2", sc["reference_spp"])
    modes = suite.get("modes")
    _expect(isinstance(modes, dict) and "full" in modes and "fast" in modes, path, "modes",
            "an object with \"full\" and \"fast\"", modes)
    for mode, mc in modes.items():
        mp = f"modes.{mode}"
        _keys(mc, ["scenes", "seeds", "reference_spp", "set", "steps"], path, mp)
        stems = [pathlib.Path(sc["file"]).stem for sc in scenes]
        if "scenes" in mc:
            _expect(isinstance(mc["scenes"], list) and all(x in stems for x in mc["scenes"]), path, f"{mp}.scenes",
                    "a list of scene file stems from \"scenes\"", mc["scenes"])
        _expect(_is_int(mc.get("seeds")) and mc["seeds"] >= 1, path, f"{mp}.seeds", "an integer >= 1", mc.get("seeds"))
        mc.setdefault("set", {})
        _check_overrides(mc["set"], path, f"{mp}.set")
        _expect(isinstance(mc.get("steps"), dict), path, f"{mp}.steps", "an object of method -> ladder step indices",
                mc.get("steps"))
        for mname, idx in mc["steps"].items():
            _expect(mname in methods, path, f"{mp}.steps", "method names as keys", mname)
            n = len(next(iter(methods[mname]["ladder"].values())))
            _expect(isinstance(idx, list) and idx and all(_is_int(j) and 0 <= j < n for j in idx), path,
                    f"{mp}.steps.{mname}", f"a list of ladder indices in [0, {n - 1}]", idx)
    suite["_file"] = path
    suite["_dir"] = str(pathlib.Path(path).resolve().parent)
    return suite


def default_suite_path() -> str:
    return source_file("scenes/stability/suite.json", "stability suite", "--suite")


def ensure_data(suite_dir: pathlib.Path) -> None:
    """The generated grids the suite's scenes read: the procedural cloud and an empty grid."""
    gen = suite_dir.parent / "generated"
    gen.mkdir(parents=True, exist_ok=True)
    if not (gen / "cloud.vdb").exists():
        r = subprocess.run([murk_bin(), "gen-cloud", str(gen / "cloud.vdb")], capture_output=True, text=True)
        if r.returncode != 0:
            raise RunError(f"murk gen-cloud {gen / 'cloud.vdb'} failed: {r.stderr.strip()}")
    if not (gen / "empty.vdb").exists():
        from ._murk import write_vdb

        # All zeros: write_vdb keeps zeros inactive, so the grid has no active voxel at all.
        write_vdb(str(gen / "empty.vdb"), np.zeros((8, 8, 8), np.float32), 0.25, origin=(-1.0, -1.0, -1.0))


def _ladder_step(lad: Dict[str, List[Any]], i: int) -> Dict[str, Any]:
    return {k: v[i] for k, v in lad.items()}


def check(runs: List[Dict[str, Any]], limits: Dict[str, Any], noise: Optional[float], steps: List[int]) -> Dict[str, Any]:
    """The verdict for one scene and method from its runs."""
    ok = [r for r in runs if not r.get("error")]
    reasons, status = [], "PASS"

    def worst(s: str) -> None:
        nonlocal status
        if s == "FAIL" or status == "PASS":
            status = s

    if len(ok) < len(runs):
        worst("FAIL")
        first = next(r["error"] for r in runs if r.get("error"))
        reasons.append(f"{len(runs) - len(ok)} runs failed, first: {first}")
    nonfin = sum(r.get("nonfinite_pixels", 0) for r in ok)
    nans = sum(r.get("nan_samples", 0) for r in ok)
    if nonfin or nans:
        worst("FAIL")
        reasons.append(f"{nonfin} non-finite pixels, {nans} NaN/Inf samples dropped")
    march = max((r.get("stat:march_steps_max") or 0 for r in ok), default=0)
    track = max((r.get("tracking_steps_per_flight") or 0 for r in ok), default=0)
    wall = max((r["wall_s"] for r in ok), default=0.0)
    for val, key, what in ((march, "march_steps_max", "marcher steps per ray"),
                           (track, "tracking_steps_per_flight", "tracking steps per free flight"),
                           (wall, "wall_s", "wall time (s)")):
        if key in limits and val > limits[key]:
            worst("FAIL")
            reasons.append(f"{what} {rp.fmt(float(val))} over the limit {limits[key]}")
    by_step: List[Optional[float]] = []
    cvs: List[float] = []
    for s in steps:
        v = np.array([r["rmse"] for r in ok if r["step"] == s], float)
        by_step.append(float(v.mean()) if len(v) else None)
        if len(v) > 1 and v.mean() > 0:
            cvs.append(float(v.std(ddof=1) / v.mean()))
    trend = "n/a (one budget)"
    if len(steps) > 1 and all(e is not None for e in by_step):
        floor = 2 * noise if noise else 0.0
        rises = [i for i in range(1, len(by_step)) if not by_step[i] < by_step[i - 1] and by_step[i - 1] > floor]
        trend = "falls" if not rises else "does not fall at step " + ", ".join(str(steps[i]) for i in rises)
        if rises:
            worst("FLAG")
            reasons.append(f"error {trend} (RMSE {' -> '.join(rp.fmt(e) for e in by_step)})")
        elif by_step[-1] <= floor:
            trend = "falls to the reference noise"
    if cvs and max(cvs) > SPREAD_CV_LIMIT:
        worst("FLAG")
        reasons.append(f"RMSE spread over seeds sd/mean {max(cvs):.2f} > {SPREAD_CV_LIMIT}")
    return {"status": status, "reasons": "; ".join(reasons), "runs": len(runs), "nonfinite_pixels": nonfin,
            "nan_samples": nans, "march_steps_max": march, "tracking_steps_per_flight_max": track, "wall_s_max": wall,
            "rmse_by_step": " -> ".join(rp.fmt(e) for e in by_step), "rmse_steps": by_step,
            "rmse_cv_max": max(cvs) if cvs else None, "trend": trend, "reference_noise_rmse": noise}


def chart_trends(results: List[Dict[str, Any]], runs: List[Dict[str, Any]], methods: List[str], path: pathlib.Path,
                 nseeds: int, note: str = "") -> None:
    plt = rp.pyplot()
    scenes = list(dict.fromkeys(c["scene"] for c in results))
    ncol = min(4, len(scenes))
    nrow = math.ceil(len(scenes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.0 * nrow), squeeze=False)
    for si, sc in enumerate(scenes):
        ax = axes[si // ncol][si % ncol]
        for c in (c for c in results if c["scene"] == sc):
            mi = methods.index(c["method"])
            steps = sorted({r["step"] for r in runs if r["scene"] == sc and r["method"] == c["method"]})
            x, y, lo, hi = [], [], [], []
            for s in steps:
                v = np.array([r["rmse"] for r in runs if r["scene"] == sc and r["method"] == c["method"]
                              and r["step"] == s and r.get("rmse") is not None], float)
                if len(v):
                    x.append(2.0 ** s)
                    y.append(v.mean())
                    lo.append(v.min())
                    hi.append(v.max())
            label = c["method"] + ("" if c["status"] == "PASS" else f" ({c['status']})")
            # Methods often coincide (final gathering changes nothing without diffuse surfaces in view):
            # their own line styles keep each visible.
            st = dict(rp.style(mi), linestyle=["-", "--", ":", "-."][mi % 4])
            rp.draw_series(ax, x, y, lo, hi, label, st)
            if len(x) == 1:
                ax.plot(x, y, **dict(st, linestyle="none"))
        noise = next((c["reference_noise_rmse"] for c in results if c["scene"] == sc), None)
        if noise:
            ax.axhline(noise, color="k", linewidth=0.8, linestyle=(0, (1, 2)))
        rp.log_axes(ax, "budget (x the first step)", "RMSE", sc)
        from matplotlib.ticker import NullFormatter

        top = max([r["step"] for r in runs] + [1])
        ax.set_xlim(0.75, 2 ** top * 1.33)
        ax.set_xticks([2 ** i for i in range(top + 1)], [f"{2 ** i}x" for i in range(top + 1)])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.legend(loc="best", fontsize=7, framealpha=0.85)
    for i in range(len(scenes), nrow * ncol):
        axes[i // ncol][i % ncol].axis("off")
    band = f"band: min-max over {nseeds} seeds; " if nseeds > 1 else ""
    fig.suptitle(f"Stability: RMSE against budget (mean; {band}dotted: reference noise)", fontsize=11)
    if note:
        fig.text(0.5, 0.003, note, ha="center", va="bottom", fontsize=8)
    fig.tight_layout(rect=(0, 0.02 if note else 0, 1, 0.97))
    rp.save_figure(fig, path)


def chart_images(results, runs, refs: Dict[str, str], methods: List[str], path: pathlib.Path) -> None:
    """Each scene's reference and each method's image at its largest budget (first seed)."""
    from ._murk import read_exr

    plt = rp.pyplot()
    scenes = list(dict.fromkeys(c["scene"] for c in results))
    ncol = 1 + len(methods)
    cw, left = 1.9, 1.5  # column width and the row labels' margin, inches
    ref0 = read_exr(refs[scenes[0]])[0]
    rh = cw * ref0.shape[0] / ref0.shape[1] + 0.06
    width, height = left + cw * ncol, rh * len(scenes) + 0.35
    fig, axes = plt.subplots(len(scenes), ncol, figsize=(width, height), squeeze=False)
    fig.subplots_adjust(left=left / width, right=0.995, bottom=0.005, top=1 - 0.3 / height, wspace=0.04, hspace=0.06)
    for si, sc in enumerate(scenes):
        axes[si][0].imshow(rp.tonemap(read_exr(refs[sc])[0]), interpolation="nearest")
        axes[si][0].set_ylabel(sc, rotation=0, ha="right", va="center", fontsize=8)
        for mi, m in enumerate(methods, start=1):
            rs = [r for r in runs if r["scene"] == sc and r["method"] == m and r.get("exr")]
            if rs:
                top = max(rs, key=lambda r: (r["step"], -r["seed"]))
                axes[si][mi].imshow(rp.tonemap(read_exr(top["exr"])[0]), interpolation="nearest")
            else:
                axes[si][mi].axis("off")
        for mi in range(ncol):
            axes[si][mi].set_xticks([])
            axes[si][mi].set_yticks([])
            axes[si][mi].grid(False)
            if si == 0:
                axes[si][mi].set_title("reference" if mi == 0 else f"{methods[mi - 1]}, top budget", fontsize=8)
    rp.save_figure(fig, path)


def run_suite(suite: Dict[str, Any], mode: str, outdir: pathlib.Path, *, threads: int = 2, nseeds: Optional[int] = None,
              only: Sequence[str] = (), cache: Optional[str] = None, quiet: bool = False) -> Dict[str, Any]:
    log = (lambda *a: None) if quiet else (lambda *a: print("murk stability:", *a, file=sys.stderr, flush=True))
    mc = suite["modes"][mode]
    sdir = pathlib.Path(suite["_dir"])
    ensure_data(sdir)
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "runs").mkdir(exist_ok=True)
    limits = suite["limits"]
    methods = [m for m in suite["methods"] if m in mc["steps"]]
    nseeds = nseeds or mc["seeds"]
    mode_sets = set_args(mc["set"])
    machine = machine_info()
    runs: List[Dict[str, Any]] = []
    results: List[Dict[str, Any]] = []
    refs: Dict[str, str] = {}
    scenes = [sc for sc in suite["scenes"] if pathlib.Path(sc["file"]).stem in (only or mc.get("scenes") or
                                                                             [pathlib.Path(sc["file"]).stem])]
    if only and not scenes:
        raise ConfigError(f"{suite['_file']}: no scene named {', '.join(only)}")
    meta = {"suite": suite["_file"], "mode": mode, "threads": threads, "limits": limits, "machine": machine}
    for sc in scenes:
        scene = str(sdir / sc["file"])
        name = pathlib.Path(sc["file"]).stem
        ref_spp = sc.get("reference_spp", mc.get("reference_spp", 1024)) if mode == "full" else mc.get("reference_spp", 256)
        refinfo = reference(scene, mode_sets, spp=ref_spp, threads=threads, output=outdir / "runs" / f"{name}-ref.exr",
                            cache=cache)
        refs[name] = str(outdir / "runs" / f"{name}-ref.exr")
        noise = refinfo.get("noise_rmse")
        seeds = run_seeds(nseeds, reference_seeds(scene, mode_sets))
        log(f"{name}: reference {ref_spp} spp, noise RMSE {rp.fmt(noise)}")
        for m in methods:
            if m not in sc["methods"]:
                continue
            lad = sc.get("ladders", {}).get(m, suite["methods"][m]["ladder"])
            steps = mc["steps"][m]
            mine = []
            for s in steps:
                sets = set_args({**suite["methods"][m]["set"], **_ladder_step(lad, s)}) + mode_sets
                for seed in seeds:
                    rid = f"{name}-{m.replace('+', '-')}-{s}-s{seed}"
                    r = {"scene": name, "method": m, "step": s, "budget": 2 ** s, "seed": seed,
                         "overrides": " ".join(sets + [f"render.seed={seed}"])}
                    try:
                        r.update(render(scene, outdir / "runs" / f"{rid}.exr", sets + [f"render.seed={seed}"],
                                        threads=threads, timeout=10 * float(limits.get("wall_s", 600))))
                        r["exr"] = str(outdir / "runs" / f"{rid}.exr")
                        r.update(compare(r["exr"], refs[name], flip=False))
                    except RunError as e:
                        r["error"] = str(e)
                    r.pop("settings", None)
                    mine.append(r)
            c = {"scene": name, "method": m, "breaks": sc.get("breaks", ""), **check(mine, limits, noise, steps)}
            results.append(c)
            runs += mine
            log(f"  {m}: {c['status']}" + (f" ({c['reasons']})" if c["reasons"] else "") + f"; RMSE {c['rmse_by_step']}")
        atomic_write_csv(outdir / "runs.csv", [{k: finite_or_none(v) for k, v in r.items()} for r in runs], RUN_COLUMNS)
    out = {**meta, "seeds": nseeds, "methods": methods, "refs": refs, "checks": results,
           "runs": [{k: finite_or_none(v) for k, v in r.items()} for r in runs]}
    return write_outputs(outdir, suite, out, log)


def budget_note(suite: Dict[str, Any], methods: List[str]) -> str:
    """What "1x" means for each method: its ladder's first step (the first two keys), doubling after."""
    parts = []
    for m in methods:
        lad = suite["methods"][m]["ladder"]
        parts.append(f"{m} " + ", ".join(f"{k.split('.')[-1]} {v[0]}" for k, v in list(lad.items())[:2]))
    special = [pathlib.Path(sc["file"]).stem for sc in suite["scenes"] if sc.get("ladders")]
    return ("1x = " + "; ".join(parts) + ", each step doubling"
            + (f" (own ladders: {', '.join(special)})" if special else ""))


def write_outputs(outdir: pathlib.Path, suite: Dict[str, Any], out: Dict[str, Any], log) -> Dict[str, Any]:
    """checks.csv, the charts, stability.json and report.html (also for --replot)."""
    results, runs = out["checks"], out["runs"]
    atomic_write_csv(outdir / "checks.csv", results, CHECK_COLUMNS)
    charts = [("stability_trends.png", "RMSE against budget per scene"),
              ("stability_images.png", "reference and top-budget images per scene")]
    chart_trends(results, runs, out["methods"], outdir / charts[0][0], out["seeds"], budget_note(suite, out["methods"]))
    chart_images(results, runs, out["refs"], out["methods"], outdir / charts[1][0])
    atomic_write_json(outdir / "stability.json", out)
    write_report(outdir, suite, out["mode"], results, charts, out["machine"], out["seeds"], out["limits"],
                 per_budget(runs))
    nfail = sum(c["status"] == "FAIL" for c in results)
    nflag = sum(c["status"] == "FLAG" for c in results)
    log(f"{len(results)} scene/method pairs: {len(results) - nfail - nflag} pass, {nflag} flagged, {nfail} failed; "
        f"wrote {outdir}/report.html")
    return out


def per_budget(runs: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """RMSE over seeds (mean, sd, min, max), wall time and marcher steps per scene, method and budget."""
    groups: Dict[tuple, List[Dict[str, Any]]] = {}
    for r in runs:
        if r.get("rmse") is not None:
            groups.setdefault((r["scene"], r["method"], r["step"]), []).append(r)
    rows = []
    for (sc, m, st), rs in groups.items():
        v = np.array([r["rmse"] for r in rs], float)
        rows.append({"scene": sc, "method": m, "budget": f"{2 ** st}x", "seeds": len(rs), "rmse": float(v.mean()),
                     "rmse_sd": float(v.std(ddof=1)) if len(v) > 1 else None, "rmse_min": float(v.min()),
                     "rmse_max": float(v.max()), "wall_s": float(np.mean([r["wall_s"] for r in rs])),
                     "march_steps_max": max(r.get("stat:march_steps_max") or 0 for r in rs)})
    return rows


def write_report(outdir, suite, mode, results, charts, machine, nseeds, limits, budgets) -> None:
    body = [f"<p>Suite <code>{rp.esc(suite['_file'])}</code>, mode <b>{rp.esc(mode)}</b>, {nseeds} seed(s) per "
            f"budget. {rp.esc(suite.get('description', ''))}.</p>",
            "<p>Checks: <b>finite</b> (no NaN/Inf pixel, no NaN/Inf sample dropped by the renderer; FAIL), "
            "<b>bounded</b> (limits: " + rp.esc(", ".join(f"{k} {v}" for k, v in limits.items())) + "; FAIL), "
            "<b>trend</b> (mean RMSE over seeds falls at every doubling of the budget unless already within twice "
            f"the reference noise; FLAG), <b>spread</b> (RMSE sd/mean over seeds above {SPREAD_CV_LIMIT}; FLAG). "
            "The photon integrator is biased, so a flattening trend there is a finding, not a bug.</p>",
            "<h2>Verdicts</h2>"]
    cols = [("scene", "scene", True), ("method", "method", True), ("status", "status"), ("reasons", "why", True),
            ("runs", "runs"), ("nonfinite_pixels", "non-finite px"), ("nan_samples", "NaN samples"),
            ("march_steps_max", "march steps max"), ("tracking_steps_per_flight_max", "tracking steps/flight"),
            ("wall_s_max", "wall s max"), ("rmse_by_step", "RMSE by budget", True), ("rmse_cv_max", "RMSE sd/mean"),
            ("reference_noise_rmse", "ref noise")]
    body.append(rp.table(results, cols, row_class=lambda r: {"FAIL": "fail", "FLAG": "flag"}.get(r["status"], ""),
                         cell_class=lambda r, k: r["status"].lower() if k == "status" else ""))
    body.append("<h2>What each scene breaks</h2><ul>" + "".join(
        f"<li><b>{rp.esc(s)}</b>: {rp.esc(b)}</li>"
        for s, b in dict.fromkeys((c["scene"], c["breaks"]) for c in results)) + "</ul>")
    body.append("<h2>Charts</h2>")
    for png, alt in charts:
        body.append(rp.img_tag(outdir / png, alt))
    body.append("<h2>Per budget</h2><details><summary>RMSE over seeds at each budget</summary>")
    body.append(rp.table(budgets, [("scene", "scene", True), ("method", "method", True), ("budget", "budget"),
                                   ("seeds", "seeds"), ("rmse", "RMSE mean"), ("rmse_sd", "sd"), ("rmse_min", "min"),
                                   ("rmse_max", "max"), ("wall_s", "wall s"), ("march_steps_max", "march steps max")]))
    body.append("</details>")
    body.append("<h2>Machine</h2>" + rp.machine_table(machine))
    body.append("<p class=\"note\">Files: checks.csv, runs.csv, stability.json and the PNGs next to this report.</p>")
    rp.write_html(outdir / "report.html", f"murk stability ({mode})", body)


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="murk stability", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fast", action="store_true", help="the reduced set the tests run")
    ap.add_argument("-o", "--output", help="output folder (default: out/stability or out/stability-fast)")
    ap.add_argument("--seeds", type=int, help="seeds per budget (default: the mode's, 8 in full)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--suite", help="suite file (default: scenes/stability/suite.json)")
    ap.add_argument("--only", action="append", default=[], metavar="SCENE", help="run only this scene (file stem)")
    ap.add_argument("--cache", help="murk reference cache folder")
    ap.add_argument("--replot", action="store_true", help="only redraw charts and report of OUTDIR from its stability.json")
    ap.add_argument("-q", "--quiet", action="store_true")
    a = ap.parse_args(argv)
    if a.seeds is not None and a.seeds < 1:
        ap.error("--seeds must be >= 1")
    mode = "fast" if a.fast else "full"
    try:
        suite = load_suite(a.suite or default_suite_path())
        out = pathlib.Path(a.output or pathlib.Path("out") / ("stability-fast" if a.fast else "stability"))
        if a.replot:
            try:
                res = json.loads((out / "stability.json").read_text())
            except (OSError, ValueError) as e:
                raise RunError(f"{out / 'stability.json'}: cannot read the suite's results: {e}") from None
            write_outputs(out, suite, res, (lambda *x: None) if a.quiet else
                          (lambda *x: print("murk stability:", *x, file=sys.stderr)))
            return 0
        res = run_suite(suite, mode, out, threads=a.threads, nseeds=a.seeds, only=a.only, cache=a.cache, quiet=a.quiet)
    except RunError as e:
        print(f"murk stability: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("murk stability: interrupted", file=sys.stderr)
        return 130
    return 1 if any(c["status"] == "FAIL" for c in res["checks"]) else 0


if __name__ == "__main__":
    sys.exit(main())
