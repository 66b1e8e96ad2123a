#!/usr/bin/env python3
"""Render-speed benchmark: medians of several runs of `murk render`.

Runs each configuration N times (interleaved, so drift in machine load hits
all of them alike), reports median wall time and samples per second, and
ratios against the first configuration (the baseline) of the same
invocation. With --write, replaces the "Render benchmark" section of
docs/performance.md.

    .venv/bin/python bench/bench_render.py [--runs 5] [--spp 16] [--write]      (MURK_BIN picks the binary)
"""
import argparse
import pathlib
import re
import statistics
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

try:
    from murk import runs  # the project's .venv (bootstrap links the build's package), or PYTHONPATH=build/python
except ImportError as e:
    sys.exit(f"bench_render.py: cannot import the murk package ({e}); run it with the project's .venv/bin/python")


def machine():
    m = runs.machine_info()
    return f"{m['cpu']}, {m['cores']} logical cores, {m['os']}"


def run_once(scene, spp, threads, out):
    # The path tracer, whatever the scene picks: the baseline is its speed.
    rec = runs.render(scene, out, runs.set_args({"render.spp": spp, "render.integrator": "path"}), threads=threads)
    render_s = rec.get("render_s") or rec["wall_s"]
    return rec["wall_s"], render_s, int(rec.get("stat:samples") or 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--write", action="store_true", help="update docs/performance.md")
    args = ap.parse_args()

    out_dir = ROOT / "out" / "bench"
    out_dir.mkdir(parents=True, exist_ok=True)
    configs = [("cloud.json, 1 thread (baseline)", ROOT / "scenes" / "cloud.json", 1),
               ("cloud.json, 2 threads", ROOT / "scenes" / "cloud.json", 2),
               ("cornell-smoke.json, 2 threads", ROOT / "scenes" / "cornell-smoke.json", 2)]
    results = {name: [] for name, _, _ in configs}
    for _ in range(args.runs):
        for name, scene, threads in configs:
            results[name].append(run_once(scene, args.spp, threads, out_dir / "bench.exr"))

    rows = []
    base = None
    for name, _, _threads in configs:
        walls = [w for w, _, _ in results[name]]
        renders = [r for _, r, _ in results[name]]
        samples = results[name][0][2]
        med_render = statistics.median(renders)
        sps = samples / med_render if med_render > 0 else 0
        if base is None:
            base = med_render
        rows.append((name, statistics.median(walls), med_render, min(renders), max(renders), sps, base / med_render))

    header = (f"Machine: {machine()}. murk at {args.spp} spp, {args.runs} runs per configuration, "
              f"interleaved; median render time (excluding load), range in brackets.\n\n"
              "| configuration | median wall s | median render s [min, max] | samples/s | speed vs baseline |\n"
              "|---|---|---|---|---|\n")
    table = header + "".join(
        f"| {n} | {w:.2f} | {r:.2f} [{lo:.2f}, {hi:.2f}] | {s:.3g} | {ratio:.2f}x |\n"
        for n, w, r, lo, hi, s, ratio in rows)
    print(table)
    if args.write:
        doc = ROOT / "docs" / "performance.md"
        text = doc.read_text() if doc.exists() else "# Performance\n"
        section = "## Render benchmark\n\n" + table + "\nProduced by `python3 bench/bench_render.py --write`.\n"
        if "## Render benchmark" in text:
            text = re.sub(r"## Render benchmark\n.*?(?=\n## |\Z)", section, text, flags=re.S)
        else:
            text = text.rstrip() + "\n\n" + section
        doc.write_text(text)


if __name__ == "__main__":
    main()
