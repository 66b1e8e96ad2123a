#!/usr/bin/env python3
"""Render-speed benchmark: medians of several runs of `murk render`.

Runs each configuration N times (interleaved, so drift in machine load hits
all of them alike), reports median wall time and samples per second, and
ratios against the first configuration (the baseline) of the same
invocation. With --write, replaces the "Render benchmark" section of
docs/performance.md.

    python3 bench/bench_render.py [--runs 5] [--spp 16] [--write]
"""
import argparse
import os
import pathlib
import platform
import re
import statistics
import subprocess
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MURK = os.environ.get("MURK_BIN", str(ROOT / "build" / "tools" / "murk"))


def machine():
    cpu = "unknown cpu"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}"


def run_once(scene, spp, threads, out):
    t0 = time.perf_counter()
    # The path tracer, whatever the scene picks: the baseline is its speed.
    r = subprocess.run([MURK, "render", str(scene), "-o", str(out), "--spp", str(spp), "--threads", str(threads),
                        "--set", "render.integrator=path"],
                       capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    m = re.search(r"render ([0-9.]+) s\)", r.stderr)
    render_s = float(m.group(1)) if m else wall
    m = re.search(r"samples\s+(\d+)", r.stderr)
    samples = int(m.group(1)) if m else 0
    return wall, render_s, samples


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
