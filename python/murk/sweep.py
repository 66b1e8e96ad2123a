"""Error against time and memory over method configurations: ``murk sweep``.

    murk sweep SCENE.json [--config sweep.json] [-o OUTDIR] [--seeds N] [--threads N]
               [--reference REF.exr] [--ref-spp N] [--set KEY=VALUE ...]
               [--time 1,2,4,...,120] [--families NAME,...] [--time-axis wall|cpu]
    python -m murk.sweep ...        (the same)

Each family of the config (a method and its settings) is rendered at each
step of its budget ladder, once per seed, each run a separate ``murk render``
process (so wall time and peak memory are real), and compared with a
converged ``murk reference`` (cached). ``--time`` points replace every
family's ladder by a time budget ladder (``render.time_limit``): the photon
integrator runs more progressive passes, the path tracer more rounds of
samples, and the report gives the times where the families' error curves
cross. Writes OUTDIR/runs.csv, runs.json,
summary.csv, the charts (PNG) and report.html. The config format is in
docs/sweep.md; scenes/sweeps/default.json is used without --config.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import re
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import report as rp
from .config import check_keys as _keys, check_ladder as _check_ladder, check_overrides as _check_overrides
from .config import expect as _expect, is_int as _is_int, is_num as _is_num, read_json
from .runs import (ConfigError, RunError, source_file, atomic_write_csv, atomic_write_json, compare, finite_or_none, machine_info, reference,
                   reference_seeds, render, run_seeds, set_args)

# *_noise_corrected: the reference's per-pixel variance subtracted (murk compare; None with a --reference
# file that has no "noise" layer); the corrected relMSE can dip below 0 near the reference's noise floor.
METRICS = ("rmse", "relmse", "relmse_trim", "mae", "dssim", "flip", "rmse_noise_corrected", "relmse_noise_corrected")
# The charts' time axis: wall time of the render process, or its CPU time (user + system), which a shared
# machine disturbs less.
TIME_AXES = {"wall": ("wall_s", "wall time per run (s)", "wall time"),
             "cpu": ("cpu_s", "CPU time per run (user + system, s)", "CPU time")}

RUN_COLUMNS = [
    "run_id", "family", "group", "step", "budget_key", "budget", "seed", "wall_s", "cpu_s", "load_1min", "peak_rss_mb",
    "rmse", "relmse", "relmse_trim", "mae", "ssim", "dssim", "flip", "rmse_noise_corrected", "relmse_noise_corrected",
    "mean_a", "mean_b", "at_noise_floor",
    "nonfinite_pixels", "nan_samples", "render_s", "load_s", "preprocess_s",
    "stat:photons.trace_seconds", "stat:photons.build_seconds", "stat:photons.memory_bytes", "stat:photons.emitted",
    "stat:march_steps_mean", "stat:march_steps_max", "stat:photons_per_lookup_count", "stat:photons_per_lookup_mean",
    "stat:samples_per_second", "stat:passes", "stat:passes_discarded", "tracking_steps_per_flight", "rays_per_sample", "overrides", "exr",
]
SUMMARY_COLUMNS = ["family", "group", "step", "budget_key", "budget", "runs", "wall_s", "wall_s_min", "wall_s_max",
                   "cpu_s", "peak_rss_mb"] + [f"{m}{s}" for m in METRICS for s in ("", "_sd", "_min", "_max")]


# --------------------------------------------------------------------------
# Config


def load_config(path: str) -> Dict[str, Any]:
    """Reads and checks a sweep config; errors name the file and the JSON path."""
    cfg = read_json(path, "sweep config")
    _expect(isinstance(cfg, dict), path, "", "a JSON object", cfg)
    _keys(cfg, ["description", "set", "threads", "seeds", "timeout", "reference", "metric", "time", "baselines",
                "equal_time", "ladders", "families"], path, "")
    cfg.setdefault("set", {})
    _check_overrides(cfg["set"], path, "set")
    for k, lo in (("threads", 1), ("seeds", 1)):
        if k in cfg:
            _expect(_is_int(cfg[k]) and cfg[k] >= lo, path, k, f"an integer >= {lo}", cfg[k])
    if "timeout" in cfg:
        _expect(_is_num(cfg["timeout"]) and cfg["timeout"] > 0, path, "timeout", "a number of seconds > 0",
                cfg["timeout"])
    ref = cfg.setdefault("reference", {})
    _expect(isinstance(ref, dict), path, "reference", "an object", ref)
    _keys(ref, ["spp", "file"], path, "reference")
    if "spp" in ref:
        _expect(_is_int(ref["spp"]) and ref["spp"] >= 2, path, "reference.spp", "an integer >= 2", ref["spp"])
    if "file" in ref:
        _expect(isinstance(ref["file"], str) and ref["file"], path, "reference.file", "a path to an EXR", ref["file"])
    cfg.setdefault("time", "wall")
    _expect(cfg["time"] in ("wall", "cpu"), path, "time", "\"wall\" or \"cpu\"", cfg["time"])
    cfg.setdefault("metric", "relmse")
    _expect(cfg["metric"] in METRICS, path, "metric", "one of " + ", ".join(METRICS), cfg["metric"])
    named = cfg.setdefault("ladders", {})
    _expect(isinstance(named, dict), path, "ladders", "an object of name -> ladder", named)
    for name, lad in named.items():
        _check_ladder(lad, path, f"ladders.{name}")
    fams = cfg.get("families")
    _expect(isinstance(fams, list) and len(fams) > 0, path, "families", "a non-empty array of families", fams)
    names = set()
    for i, fam in enumerate(fams):
        fp = f"families[{i}]"
        _expect(isinstance(fam, dict), path, fp, "an object", fam)
        _keys(fam, ["name", "group", "description", "set", "ladder"], path, fp)
        _expect(isinstance(fam.get("name"), str) and fam["name"] != "", path, f"{fp}.name", "a non-empty string",
                fam.get("name"))
        _expect(fam["name"] not in names, path, f"{fp}.name", "a name no other family has", fam["name"])
        names.add(fam["name"])
        fam.setdefault("group", "methods")
        _expect(isinstance(fam["group"], str), path, f"{fp}.group", "a string", fam["group"])
        fam.setdefault("set", {})
        _check_overrides(fam["set"], path, f"{fp}.set")
        lad = fam.get("ladder")
        if isinstance(lad, str):
            _expect(lad in named, path, f"{fp}.ladder", "the name of an entry of \"ladders\"", lad)
            fam["ladder"] = named[lad]
        else:
            _check_ladder(lad, path, f"{fp}.ladder")
    base = cfg.setdefault("baselines", [])
    _expect(isinstance(base, list) and all(b in names for b in base), path, "baselines",
            "a list of family names", base)
    et = cfg.setdefault("equal_time", {})
    _expect(isinstance(et, dict), path, "equal_time", "an object", et)
    _keys(et, ["seconds", "families"], path, "equal_time")
    if "seconds" in et:
        _expect(_is_num(et["seconds"]) and et["seconds"] > 0, path, "equal_time.seconds", "a number > 0",
                et["seconds"])
    if "families" in et:
        _expect(isinstance(et["families"], list) and et["families"] and all(f in names for f in et["families"]),
                path, "equal_time.families", "a non-empty list of family names", et["families"])
    cfg["_file"] = path
    return cfg


TIME_KEY = "render.time_limit"


def parse_time_points(text: str) -> List[float]:
    """``--time 1,2,4`` -> [1.0, 2.0, 4.0]: seconds > 0, increasing."""
    try:
        pts = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ConfigError(f"--time {text!r}: expected comma-separated seconds such as 1,2,4,8 (or wall / cpu for the "
                          "charts' time axis, now --time-axis)") from None
    if not pts or any(not math.isfinite(t) or t <= 0 for t in pts) or pts != sorted(set(pts)):
        raise ConfigError(f"--time {text!r}: the points must be increasing numbers of seconds > 0")
    return pts


def apply_time_ladder(cfg: Dict[str, Any], points: Sequence[float], families: Optional[Sequence[str]] = None) -> None:
    """Every family (or the named ones) gets the ladder {render.time_limit: points} in place of its own; a
    family's budget keys (photon counts, spp) go back to murk's defaults or the family's "set", which
    then apply per progressive pass (photon) or per round of samples (path)."""
    select_families(cfg, families)
    for fam in cfg["families"]:
        fam["ladder"] = {TIME_KEY: list(points)}
        fam["set"].pop(TIME_KEY, None)
    cfg["set"].pop(TIME_KEY, None)


def select_families(cfg: Dict[str, Any], families: Optional[Sequence[str]]) -> None:
    if not families:
        return
    names = [f["name"] for f in cfg["families"]]
    unknown = [f for f in families if f not in names]
    if unknown:
        raise ConfigError(f"{cfg['_file']}: --families: no family named {', '.join(map(repr, unknown))} "
                          f"(the config has {', '.join(map(repr, names))})")
    cfg["families"] = [f for f in cfg["families"] if f["name"] in families]
    cfg["baselines"] = [b for b in cfg["baselines"] if b in families]
    et = cfg.get("equal_time", {})
    if et.get("families"):
        et["families"] = [f for f in et["families"] if f in families] or None
        if et["families"] is None:
            et.pop("families")


def crossovers(summary: List[Dict[str, Any]], a: str, b: str, tkey: str, metric: str) -> List[Dict[str, Any]]:
    """Times where family a's error curve crosses family b's: log-log interpolation of both mean curves over
    the time range they share. Each crossing says which family leads after it."""
    def curve(f):
        rows = sorted((s for s in summary if s["family"] == f and s.get(metric) and s.get(tkey)), key=lambda s: s[tkey])
        return np.log([r[tkey] for r in rows]), np.log([r[metric] for r in rows])
    (ta, ea), (tb, eb) = curve(a), curve(b)
    if len(ta) < 2 or len(tb) < 2:
        return []
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if lo >= hi:
        return []
    t = np.unique(np.concatenate([ta[(ta >= lo) & (ta <= hi)], tb[(tb >= lo) & (tb <= hi)], [lo, hi]]))
    d = np.interp(t, ta, ea) - np.interp(t, tb, eb)
    out = []
    for i in range(len(t) - 1):
        if d[i] == 0 or d[i] * d[i + 1] < 0:
            x = t[i] if d[i] == 0 else t[i] + (t[i + 1] - t[i]) * d[i] / (d[i] - d[i + 1])
            after = a if d[i + 1] < 0 else b
            out.append({"a": a, "b": b, "time_s": float(np.exp(x)), "leads_after": after})
    return out


def crossover_table(summary: List[Dict[str, Any]], cfg: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Every other family against each baseline (or the first family): where the error curves cross, and who
    leads over the shared time range."""
    tkey = TIME_AXES[cfg["time"]][0]
    metric = cfg["metric"]
    fams = list(dict.fromkeys(s["family"] for s in summary))
    bases = [b for b in cfg.get("baselines", []) if b in fams] or fams[:1]
    rows = []
    for base in bases:
        for f in fams:
            if f == base:
                continue
            xs = crossovers(summary, f, base, tkey, metric)
            ra = [s for s in summary if s["family"] == f and s.get(metric)]
            rb = [s for s in summary if s["family"] == base and s.get(metric)]
            if not ra or not rb:
                continue
            last_a, last_b = max(ra, key=lambda s: s[tkey]), max(rb, key=lambda s: s[tkey])
            rows.append({"family": f, "baseline": base,
                         "crossings": "; ".join(f"{x['time_s']:.3g} s (then {x['leads_after']} leads)" for x in xs)
                         or "none in the shared time range",
                         "first_ratio": (min(ra, key=lambda s: s[tkey])[metric] / min(rb, key=lambda s: s[tkey])[metric]),
                         "last_ratio": last_a[metric] / last_b[metric]})
    return rows


def default_config_path() -> str:
    return source_file("scenes/sweeps/default.json", "default sweep config", "--config")


# --------------------------------------------------------------------------
# Plan: the runs a config asks for


def _probe_defaults(scene: str, common: List[str], fam_set: List[str], outdir: pathlib.Path, threads: int,
                    cache: Dict[Tuple[str, ...], Dict[str, Any]]) -> Dict[str, Any]:
    """Effective settings murk picks for this family (for {"x_default": f} values): a 2x2-pixel photon render."""
    key = tuple(common + fam_set)
    if key not in cache:
        out = outdir / "runs" / f"probe-{len(cache)}.exr"
        rec = render(scene, out, common + fam_set + ["render.integrator=\"photon\"", "camera.resolution=[2,2]",
                                                     "render.spp=1"], threads=threads)
        cache[key] = rec.get("settings", {})
    return cache[key]


def _resolve(key: str, value: Any, defaults_fn, where: str) -> Any:
    if isinstance(value, dict) and "x_default" in value:
        d = defaults_fn()
        name = key[len("render."):] if key.startswith("render.") else key
        if name not in d:
            raise ConfigError(f"{where}: {{\"x_default\": ...}} needs a default murk reports in the EXR settings, "
                              f"and {name!r} is not one (known: {', '.join(sorted(d))})")
        base = float(d[name])
        v = base * float(value["x_default"])
        return int(round(v)) if key.startswith("render.photons.") or key == "render.gather.k" else v
    return value


def plan_runs(cfg: Dict[str, Any], scene: str, cli_sets: List[str], outdir: pathlib.Path, threads: int,
              seeds: List[int]) -> List[Dict[str, Any]]:
    """Every run, with its --set list, checked against the scene before anything renders."""
    from ._murk import Scene

    file = cfg["_file"]
    probes: Dict[Tuple[str, ...], Dict[str, Any]] = {}
    runs = []
    for fi, fam in enumerate(cfg["families"]):
        fp = f"families[{fi}] ({fam['name']!r})"
        plain = {k: v for k, v in cfg["set"].items() if not (isinstance(v, dict) and "x_default" in v)}
        fam_plain = {k: v for k, v in fam["set"].items() if not (isinstance(v, dict) and "x_default" in v)}
        common = set_args(plain) + list(cli_sets)
        defaults_fn = lambda: _probe_defaults(scene, common, set_args(fam_plain), outdir, threads, probes)  # noqa: E731
        fam_set = {k: _resolve(k, v, defaults_fn, f"{file}: {fp}.set.{k}") for k, v in {**cfg["set"], **fam["set"]}.items()}
        keys = list(fam["ladder"])
        steps = len(fam["ladder"][keys[0]])
        slug = re.sub(r"[^A-Za-z0-9]+", "-", fam["name"]).strip("-").lower()
        for si in range(steps):
            step = {k: _resolve(k, fam["ladder"][k][si], defaults_fn, f"{file}: {fp}.ladder.{k}[{si}]") for k in keys}
            overrides = set_args({**fam_set, **step}) + list(cli_sets)
            try:
                Scene.load(scene, overrides)
            except Exception as e:  # noqa: BLE001 - reported with the config place
                raise ConfigError(f"{file}: {fp}, ladder step {si}: the scene does not accept these settings: {e}") from None
            for seed in seeds:
                runs.append({
                    "run_id": f"{fi:02d}-{slug}-{si}-s{seed}", "family": fam["name"], "group": fam["group"],
                    "step": si, "budget_key": keys[0], "budget": step[keys[0]], "seed": seed,
                    "overrides": " ".join(overrides + [f"render.seed={seed}"]),
                    "_sets": overrides + [f"render.seed={seed}"],
                })
    return runs


# --------------------------------------------------------------------------
# Aggregation


def summarise(runs: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    groups: Dict[Tuple[str, int], List[Dict[str, Any]]] = {}
    for r in runs:
        if r.get("wall_s") is not None:
            groups.setdefault((r["family"], r["step"]), []).append(r)
    out = []
    for (fam, step), rs in groups.items():
        s: Dict[str, Any] = {"family": fam, "group": rs[0]["group"], "step": step, "budget_key": rs[0]["budget_key"],
                             "budget": rs[0]["budget"], "runs": len(rs)}
        w = np.array([r["wall_s"] for r in rs])
        cpu = [r["cpu_s"] for r in rs if r.get("cpu_s") is not None]
        s.update(wall_s=float(w.mean()), wall_s_min=float(w.min()), wall_s_max=float(w.max()),
                 cpu_s=float(np.mean(cpu)) if cpu else None, peak_rss_mb=float(np.mean([r["peak_rss_mb"] for r in rs])))
        for m in METRICS:
            v = np.array([r[m] for r in rs if r.get(m) is not None], float)
            if len(v):
                s.update({m: float(v.mean()), f"{m}_sd": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                          f"{m}_min": float(v.min()), f"{m}_max": float(v.max())})
        out.append(s)
    order = {}
    for r in runs:
        order.setdefault(r["family"], len(order))
    out.sort(key=lambda s: (order[s["family"]], s["step"]))
    return out


# --------------------------------------------------------------------------
# Charts


def _family_series(summary: List[Dict[str, Any]], fam: str, xkey: str, metric: str):
    # The charts' axes are logarithmic: a noise-corrected error at or below 0 has no point.
    rows = sorted((s for s in summary if s["family"] == fam and s.get(metric) is not None and s[metric] > 0),
                  key=lambda s: s["step"])
    return ([r[xkey] for r in rows], [r[metric] for r in rows], [r[f"{metric}_min"] for r in rows],
            [r[f"{metric}_max"] for r in rows], [rp.short_number(r["budget"]) for r in rows])


def chart_error_vs(summary: List[Dict[str, Any]], cfg: Dict[str, Any], xkey: str, xlabel: str, metric: str,
                   path: pathlib.Path, title: str, nseeds: int, noise_floor: Optional[float] = None) -> None:
    plt = rp.pyplot()
    fams = list(dict.fromkeys(s["family"] for s in summary))
    groups = list(dict.fromkeys(s["group"] for s in summary))
    ncol = 1 if len(groups) == 1 else 2
    nrow = math.ceil(len(groups) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.2 * ncol, 4.2 * nrow), squeeze=False)
    band = f"band: min-max over {nseeds} seeds" if nseeds > 1 else "one seed per point"
    baselines = [f for f in cfg.get("baselines", []) if f in fams]
    for gi, g in enumerate(groups):
        ax = axes[gi // ncol][gi % ncol]
        members = [f for f in fams if any(s["family"] == f and s["group"] == g for s in summary)]
        # Baselines keep their colours everywhere; a panel's own lines take the next ones.
        own = iter(i for i in range(100) if i not in [fams.index(b) % 10 for b in baselines] or i >= 10)
        for f in baselines:
            if f not in members:
                x, y, lo, hi, _ = _family_series(summary, f, xkey, metric)
                rp.draw_series(ax, x, y, None, None, f"{f} (baseline)", rp.style(fams.index(f)), faint=True)
        labelled = set()
        for f in members:
            x, y, lo, hi, labels = _family_series(summary, f, xkey, metric)
            st = rp.style(fams.index(f) if f in baselines else next(own))
            # Families sharing a ladder share its budgets: write them once per panel.
            rp.draw_series(ax, x, y, lo, hi, f, st, point_labels=None if tuple(labels) in labelled else labels)
            labelled.add(tuple(labels))
        if noise_floor:
            ax.axhline(noise_floor, color="k", linewidth=0.8, linestyle=(0, (1, 2)))
            ax.annotate("reference noise", (0.99, noise_floor), xycoords=("axes fraction", "data"), ha="right",
                        va="bottom", fontsize=7)
        rp.log_axes(ax, xlabel, rp.METRIC_LABELS[metric], g)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", framealpha=0.85)
    for gi in range(len(groups), nrow * ncol):
        axes[gi // ncol][gi % ncol].axis("off")
    fig.suptitle(f"{title} (mean; {band}; lower is better)", fontsize=11)
    keys = {}
    for s in summary:
        keys.setdefault(s["budget_key"], []).append(s["family"])
    note = "; ".join(f"{k} for " + (", ".join(dict.fromkeys(v)) if len(set(v)) <= 2 else "the others")
                     for k, v in sorted(keys.items(), key=lambda kv: len(set(kv[1]))))
    fig.text(0.5, 0.003, f"numbers at points: the budget ({note})", ha="center", va="bottom", fontsize=8)
    fig.tight_layout(rect=(0, 0.015, 1, 0.975))
    rp.save_figure(fig, path)


def equal_time_choice(summary: List[Dict[str, Any]], runs: List[Dict[str, Any]], cfg: Dict[str, Any]):
    fams = cfg["equal_time"].get("families") or [f["name"] for f in cfg["families"]
                                                  if f["group"] == cfg["families"][0]["group"]]
    fams = [f for f in fams if any(s["family"] == f for s in summary)]
    if not fams:
        return None, []
    secs = cfg["equal_time"].get("seconds")
    tkey = TIME_AXES[cfg["time"]][0]
    if secs is None:
        # The largest of the shown families' cheapest times, so every family has a run near it.
        secs = max(min(s[tkey] for s in summary if s["family"] == f) for f in fams)
    picks = []
    for f in fams:
        rows = [s for s in summary if s["family"] == f]
        best = min(rows, key=lambda s: abs(math.log(s[tkey] / secs)))
        run = next(r for r in runs if r["family"] == f and r["step"] == best["step"] and r.get("exr"))
        picks.append((f, best, run))
    return secs, picks


def chart_equal_time(picks, secs: float, ref_path: str, metric: str, path: pathlib.Path, tkey: str = "wall_s") -> None:
    """Each chosen family's image over its error heatmap, in a grid of up to four such pairs per row."""
    from ._murk import read_exr

    plt = rp.pyplot()
    ref = read_exr(ref_path)[0]
    imgs = [read_exr(run["exr"])[0] for _, _, run in picks]
    errs = [rp.relative_error_map(a, ref) for a in imgs]
    vmax = max(float(np.quantile(e, 0.99)) for e in errs) or 1e-6
    n = len(picks) + 1
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    h, w = ref.shape[:2]
    cw = 3.3
    fig, axes = plt.subplots(2 * nrow, ncol, figsize=(cw * ncol + 0.6, nrow * (2 * cw * h / w + 0.75)), squeeze=False)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    cells = [(2 * (i // ncol), i % ncol) for i in range(n)]
    r0, c0 = cells[0]
    axes[r0][c0].imshow(rp.tonemap(ref), interpolation="nearest")
    axes[r0][c0].set_title("reference", fontsize=9)
    axes[r0 + 1][c0].axis("off")
    axes[r0 + 1][c0].text(0.5, 0.5, "below each image: its per-pixel\nrelative error |a - b| / (|b| + 0.01),\n"
                          f"mean over RGB, one scale for all:\n0 to {vmax:.3g} (the 99th percentile)",
                          ha="center", va="center", fontsize=8, transform=axes[r0 + 1][c0].transAxes)
    im = None
    for (f, s, run), a, e, (r, c) in zip(picks, imgs, errs, cells[1:]):
        axes[r][c].imshow(rp.tonemap(a), interpolation="nearest")
        axes[r][c].set_title(f"{f} ({rp.short_number(s['budget'])})\n{run[tkey]:.2f} s, "
                             f"{metric} {rp.fmt(run.get(metric))}", fontsize=8.5)
        im = axes[r + 1][c].imshow(e, cmap="viridis", vmin=0, vmax=vmax, interpolation="nearest")
    for r, c in [(2 * (i // ncol), i % ncol) for i in range(n, nrow * ncol)]:
        axes[r][c].axis("off")
        axes[r + 1][c].axis("off")
    kind = "CPU time" if tkey == "cpu_s" else "time"
    fig.suptitle(f"Equal {kind}: each method's run nearest {secs:.2f} s (seed {picks[0][2]['seed']}; "
                 "sRGB, clamped at 1)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.94, 0.97))
    if im is not None:
        cax = fig.add_axes((0.95, 0.1, 0.012, 0.75))
        fig.colorbar(im, cax=cax).set_label("relative error")
    rp.save_figure(fig, path)


# --------------------------------------------------------------------------
# Report


def write_report(outdir: pathlib.Path, scene: str, cfg: Dict[str, Any], runs, summary, refinfo, machine, charts,
                 seeds, cli_sets, equal_time_s, xo: List[Dict[str, Any]]) -> None:
    metric = cfg["metric"]
    body = [f"<p>Scene <code>{rp.esc(scene)}</code>, config <code>{rp.esc(cfg['_file'])}</code>"
            + (f" &mdash; {rp.esc(cfg.get('description'))}" if cfg.get("description") else "") + ".</p>"]
    common = set_args({k: v for k, v in cfg["set"].items()}) + cli_sets
    body.append(f"<p>Every run: <code>{rp.esc(' '.join(common))}</code>, {cfg.get('threads', 2)} threads, seeds "
                f"{', '.join(map(str, seeds))}. Wall time is the whole <code>murk render</code> process (scene and "
                "VDB loading, photon tracing, rendering, writing); peak memory is that process's maximum resident "
                "set. Charts show the mean over seeds" + (", the band spans min to max over seeds" if len(seeds) > 1
                                                          else "") + ".</p>")
    body.append("<h2>Reference</h2>")
    body.append(rp.table([refinfo], [("reference", "file", True), ("spp", "spp"), ("noise_rmse", "noise RMSE"),
                                     ("cached", "cached"), ("wall_s", "wall s")]))
    body.append("<p class=\"note\">noise RMSE is the reference's own standard error (from two independent halves). "
                "Runs with RMSE below twice that are marked <em>at noise floor</em>: the reference cannot rank "
                "them.</p>")
    body.append("<h2>Charts</h2>")
    for png, alt in charts:
        body.append(rp.img_tag(outdir / png, alt))
    body.append("<h2>Summary (mean over seeds)</h2>")
    cols = [("family", "family", True), ("group", "group", True), ("budget_key", "budget key", True),
            ("budget", "budget"), ("runs", "runs"), ("wall_s", "wall s"), ("cpu_s", "CPU s"), ("peak_rss_mb", "peak MB")]
    for m in METRICS:
        if any(s.get(m) is not None for s in summary):
            cols.append((m, m))
            if len(seeds) > 1:
                cols.append((f"{m}_sd", f"{m} sd"))
    body.append(rp.table(summary, cols))
    if equal_time_s:
        body.append(f"<p>Equal-time budget: {equal_time_s:.2f} s.</p>")
    if xo:
        body.append("<h2>Crossovers</h2>")
        body.append(f"<p class=\"note\">Where each family's mean {rp.esc(metric)} curve crosses the baseline's against "
                    f"{TIME_AXES[cfg['time']][2]} (log-log interpolation over the times both cover); the ratios are "
                    "family / baseline error at each curve's cheapest and dearest point (below 1: the family is "
                    "ahead).</p>")
        body.append(rp.table(xo, [("family", "family", True), ("baseline", "baseline", True),
                                  ("crossings", "crossings", True), ("first_ratio", "error ratio, cheapest"),
                                  ("last_ratio", "error ratio, dearest")]))
    body.append("<h2>All runs</h2><details><summary>each run with its header statistics</summary>")
    rcols = [("run_id", "run", True), ("wall_s", "wall s"), ("cpu_s", "CPU s"), ("load_1min", "load"),
             ("peak_rss_mb", "peak MB"), ("rmse", "rmse"),
             ("relmse", "relmse"), ("relmse_trim", "relmse trim"), ("mae", "mae"), ("ssim", "ssim"),
             ("flip", "flip"),
             ("at_noise_floor", "at noise floor"), ("nonfinite_pixels", "non-finite px"),
             ("nan_samples", "NaN samples"), ("stat:photons.trace_seconds", "photon trace s"),
             ("stat:photons.memory_bytes", "photon map bytes"), ("stat:march_steps_mean", "march steps mean"),
             ("stat:march_steps_max", "march steps max"), ("stat:samples_per_second", "samples/s"),
             ("overrides", "--set", True)]
    body.append(rp.table(runs, rcols, row_class=lambda r: "fail" if r.get("error") else ""))
    body.append("</details>")
    failed = [r for r in runs if r.get("error")]
    if failed:
        body.append("<h2>Failed runs</h2><ul>" + "".join(f"<li>{rp.esc(r['run_id'])}: {rp.esc(r['error'])}</li>"
                                                         for r in failed) + "</ul>")
    body.append("<h2>Machine</h2>" + rp.machine_table(machine))
    body.append(f"<p class=\"note\">Files: runs.csv, runs.json, summary.csv and the PNGs next to this report. "
                f"Primary metric: {rp.esc(rp.METRIC_LABELS[metric])}.</p>")
    rp.write_html(outdir / "report.html", f"murk sweep: {pathlib.Path(scene).name}", body)


# --------------------------------------------------------------------------
# Driver


def _row(r: Dict[str, Any]) -> Dict[str, Any]:
    return {k: finite_or_none(v) for k, v in r.items() if not k.startswith("_")}


def run_sweep(scene: str, cfg: Dict[str, Any], outdir: pathlib.Path, *, threads: Optional[int] = None,
              nseeds: Optional[int] = None, ref_file: Optional[str] = None, ref_spp: Optional[int] = None,
              cli_sets: Sequence[str] = (), cache: Optional[str] = None, quiet: bool = False) -> Dict[str, Any]:
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "runs").mkdir(exist_ok=True)
    threads = threads or cfg.get("threads", 2)
    timeout = float(cfg.get("timeout", 3600))
    cli_sets = list(cli_sets)
    common = set_args({k: v for k, v in cfg["set"].items() if not isinstance(v, dict)}) + cli_sets
    seeds = run_seeds(nseeds or cfg.get("seeds", 1), reference_seeds(scene, common))
    log = (lambda *a: None) if quiet else (lambda *a: print("murk sweep:", *a, file=sys.stderr, flush=True))

    runs = plan_runs(cfg, scene, cli_sets, outdir, threads, seeds)
    ref_file = ref_file or cfg["reference"].get("file")
    if ref_file:
        if not os.path.isfile(ref_file):
            raise RunError(f"{ref_file}: reference image not found")
        refinfo = {"reference": ref_file, "spp": None, "noise_rmse": None, "cached": None, "wall_s": None}
    else:
        spp = ref_spp or cfg["reference"].get("spp", 1024)
        log(f"reference: path {spp} spp (cached when rendered before)")
        refinfo = reference(scene, common, spp=spp, threads=threads, output=outdir / "reference.exr", cache=cache)
        ref_file = str(outdir / "reference.exr")
    noise = refinfo.get("noise_rmse")

    machine = machine_info()
    meta = {"scene": scene, "config": cfg["_file"], "config_content": {k: v for k, v in cfg.items() if k != "_file"},
            "set": cli_sets, "threads": threads, "seeds": seeds, "reference": refinfo, "ref_file": ref_file,
            "machine": machine}
    for i, r in enumerate(runs, 1):
        try:
            rec = render(scene, outdir / "runs" / f"{r['run_id']}.exr", r["_sets"], threads=threads, timeout=timeout)
            r.update(rec)
            r["exr"] = str(outdir / "runs" / f"{r['run_id']}.exr")
            r.update(compare(r["exr"], ref_file))
            r["dssim"] = 1.0 - r["ssim"]
            r["at_noise_floor"] = bool(noise and r["rmse"] < 2 * noise)
        except RunError as e:
            r["error"] = str(e)
        log(f"[{i}/{len(runs)}] {r['run_id']}: " + (f"{r['wall_s']:.2f} s, {r['peak_rss_mb']:.0f} MB, "
                                                      f"{cfg['metric']} {rp.fmt(r.get(cfg['metric']))}"
                                                      if not r.get("error") else r["error"]))
        # Results so far survive an interrupted sweep (each file replaced atomically).
        atomic_write_csv(outdir / "runs.csv", [_row(x) for x in runs[:i]], RUN_COLUMNS + ["error"])
        atomic_write_json(outdir / "runs.json", {**meta, "runs": [_row(x) for x in runs[:i]]})

    return write_outputs(outdir, cfg, meta, [_row(x) for x in runs], ref_file, log)


def write_outputs(outdir: pathlib.Path, cfg: Dict[str, Any], meta: Dict[str, Any], runs: List[Dict[str, Any]],
                  ref_file: str, log) -> Dict[str, Any]:
    """summary.csv, the charts, runs.json and report.html from the measured runs (also for --replot)."""
    _add_missing_metrics(runs, ref_file)
    summary = summarise(runs)
    atomic_write_csv(outdir / "summary.csv", [_row(s) for s in summary], SUMMARY_COLUMNS)
    atomic_write_csv(outdir / "runs.csv", runs, RUN_COLUMNS + ["error"])
    metric = cfg["metric"]
    noise = meta["reference"].get("noise_rmse")
    n = len(meta["seeds"])
    charts = []
    if summary:
        tkey, tlabel, tname = TIME_AXES[cfg["time"]]
        chart_error_vs(summary, cfg, tkey, tlabel, metric, outdir / "error_vs_time.png",
                       f"{metric} against {tname}", n, noise if metric == "rmse" else None)
        charts.append(("error_vs_time.png", "error against wall time"))
        if metric != "rmse":
            chart_error_vs(summary, cfg, tkey, tlabel, "rmse", outdir / "error_vs_time_rmse.png",
                           f"RMSE against {tname}", n, noise)
            charts.append(("error_vs_time_rmse.png", "RMSE against wall time"))
        chart_error_vs(summary, cfg, "peak_rss_mb", "peak memory per run (MB, resident)", metric,
                       outdir / "error_vs_memory.png", f"{metric} against peak memory", n)
        charts.append(("error_vs_memory.png", "error against peak memory"))
    secs, picks = equal_time_choice(summary, runs, cfg)
    if picks:
        chart_equal_time(picks, secs, ref_file, metric, outdir / "equal_time.png", TIME_AXES[cfg["time"]][0])
        charts.append(("equal_time.png", "images at equal time with their error heatmaps"))
    xo = crossover_table(summary, cfg) if summary else []
    for x in xo:
        log(f"{x['family']} vs {x['baseline']}: crossings {x['crossings']}; error ratio {x['first_ratio']:.3g} "
            f"(cheapest) -> {x['last_ratio']:.3g} (dearest)")
    result = {**meta, "equal_time_s": secs, "runs": runs, "summary": [_row(s) for s in summary], "crossovers": xo}
    atomic_write_json(outdir / "runs.json", result)
    write_report(outdir, meta["scene"], cfg, runs, summary, meta["reference"], meta["machine"], charts,
                 meta["seeds"], meta["set"], secs, xo)
    log(f"wrote {outdir}/report.html, runs.csv, runs.json, summary.csv and {len(charts)} charts")
    return result


def _add_missing_metrics(runs: List[Dict[str, Any]], ref_file: str) -> None:
    """Metrics added to murk after a sweep ran (replot) are computed from the runs' EXRs."""
    from ._murk import compare_exr, read_exr

    from .runs import trimmed_relmse

    missing = [r for r in runs if r.get("exr") and r.get("relmse_trim") is None and os.path.isfile(r["exr"])]
    if missing:
        ref = read_exr(ref_file)[0]
        for r in missing:
            r["relmse_trim"] = trimmed_relmse(read_exr(r["exr"])[0], ref)
    # None is a measured answer (a reference without a noise layer); an absent key was never measured.
    for r in runs:
        if r.get("exr") and "relmse_noise_corrected" not in r and os.path.isfile(r["exr"]):
            m = compare_exr(r["exr"], ref_file)
            r["rmse_noise_corrected"], r["relmse_noise_corrected"] = m["rmse_noise_corrected"], m["relmse_noise_corrected"]


def replot(outdir: pathlib.Path, log, config: Optional[str] = None, time_axis: Optional[str] = None) -> Dict[str, Any]:
    """Redraws the charts and the report of a finished sweep from its runs.json (nothing is rendered);
    with a config, its presentation (metric, baselines, equal_time) replaces the stored one."""
    try:
        with open(outdir / "runs.json", encoding="utf-8") as f:
            meta = json.load(f)
    except (OSError, ValueError) as e:
        raise RunError(f"{outdir / 'runs.json'}: cannot read the sweep's results: {e}") from None
    cfg = dict(meta["config_content"], _file=meta["config"])
    if config:
        new = load_config(config)
        cfg.update({k: new[k] for k in ("metric", "time", "baselines", "equal_time")})
    cfg.setdefault("time", "wall")
    if time_axis:
        cfg["time"] = time_axis
    if cfg["time"] == "cpu" and any(r.get("wall_s") is not None and r.get("cpu_s") is None for r in meta["runs"]):
        raise RunError(f"{outdir / 'runs.json'}: these runs have no CPU times; replot with \"time\": \"wall\"")
    runs = meta.pop("runs")
    for k in ("summary", "equal_time_s", "crossovers"):
        meta.pop(k, None)
    return write_outputs(outdir, cfg, meta, runs, meta["ref_file"], log)


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="murk sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="scene JSON file")
    ap.add_argument("--config", help="sweep config JSON (default: scenes/sweeps/default.json)")
    ap.add_argument("-o", "--output", help="output folder (default: out/sweep-SCENE)")
    ap.add_argument("--seeds", type=int, help="seeds per configuration (overrides the config's seeds)")
    ap.add_argument("--threads", type=int, help="threads per render (default: the config's, else 2)")
    ap.add_argument("--reference", help="use this reference EXR instead of rendering one")
    ap.add_argument("--ref-spp", type=int, help="reference spp (overrides the config's reference.spp)")
    ap.add_argument("--cache", help="murk reference cache folder (default ~/.cache/murk/references)")
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="KEY=VALUE",
                    help="scene override for every run and the reference, after the config's")
    ap.add_argument("--replot", action="store_true",
                    help="only redraw the charts and report.html of OUTDIR from its runs.json (with --config: "
                         "that config's metric, baselines and equal_time)")
    ap.add_argument("--time", metavar="S1,S2,...",
                    help="time-budgeted ladders: every family (or those of --families) renders with "
                         "render.time_limit at each of these seconds, e.g. 1,2,4,8,15,30,60,120 (\"wall\" or "
                         "\"cpu\" here still set the charts' time axis, as --time-axis does)")
    ap.add_argument("--time-axis", choices=["wall", "cpu"],
                    help="the charts' time axis (overrides the config's \"time\")")
    ap.add_argument("--families", metavar="NAME,...", help="only these families of the config (comma-separated)")
    ap.add_argument("-q", "--quiet", action="store_true")
    a = ap.parse_args(argv)
    if a.seeds is not None and a.seeds < 1:
        ap.error("--seeds must be >= 1")
    if a.threads is not None and a.threads < 1:
        ap.error("--threads must be >= 1")
    axis, points = a.time_axis, None
    families = [f.strip() for f in a.families.split(",") if f.strip()] if a.families else None
    try:
        if a.time in ("wall", "cpu"):
            axis = axis or a.time
        elif a.time is not None:
            points = parse_time_points(a.time)
        if a.replot:
            if points or families:
                ap.error("--replot redraws measured runs: --time points and --families do not apply")
            out = pathlib.Path(a.output or pathlib.Path("out") / f"sweep-{pathlib.Path(a.scene).stem}")
            replot(out, (lambda *x: None) if a.quiet else (lambda *x: print("murk sweep:", *x, file=sys.stderr)),
                   a.config, axis)
            return 0
        cfg = load_config(a.config or default_config_path())
        if points:
            apply_time_ladder(cfg, points, families)
        else:
            select_families(cfg, families)
        if axis:
            cfg["time"] = axis
        out = pathlib.Path(a.output or pathlib.Path("out") / f"sweep-{pathlib.Path(a.scene).stem}")
        if not os.path.isfile(a.scene):
            raise RunError(f"{a.scene}: cannot open scene file")
        res = run_sweep(a.scene, cfg, out, threads=a.threads, nseeds=a.seeds, ref_file=a.reference,
                        ref_spp=a.ref_spp, cli_sets=a.sets, cache=a.cache, quiet=a.quiet)
    except RunError as e:
        print(f"murk sweep: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("murk sweep: interrupted", file=sys.stderr)
        return 130
    failed = [r for r in res["runs"] if r.get("error")]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
