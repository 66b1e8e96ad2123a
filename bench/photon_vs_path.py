#!/usr/bin/env python3
"""Error against time: the photon integrator against the path tracer.

For each scene: a converged `path` reference from `murk reference` (cached
in out/pvp/refs), the path tracer at a ladder of spp, and the photon
integrator at its defaults over a ladder of spp (plus any extra settings).
Wall time is the whole `murk render` process (load, photon tracing, render).

Path tracing is unbiased, so its MSE falls as 1/time: from its ladder,
c = median(MSE * time), and the path tracer needs c / MSE seconds to reach a
given MSE. The table states, for each photon render, that equal-error path
time and the ratio photon time / path time (below 1: photon mapping wins).

    python3 bench/photon_vs_path.py [--scene S ...] [--resolution W H] [--ref-spp N] [--threads 2]
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MURK = os.environ.get("MURK_BIN", str(ROOT / "build" / "tools" / "murk"))
SCENES = [("cloud", [160, 120]), ("cornell-smoke", [128, 128]), ("fog-glass", [160, 120])]


def run(cmd):
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return time.perf_counter() - t0, r.stdout


def render(scene, out, sets, threads):
    cmd = [MURK, "render", str(scene), "-o", str(out), "--threads", str(threads), "-q"]
    for s in sets:
        cmd += ["--set", s]
    return run(cmd)[0]


def compare(a, b):
    return json.loads(run([MURK, "compare", str(a), str(b), "--json"])[1])


def bench_scene(name, res, args, out):
    scene = ROOT / "scenes" / f"{name}.json"
    sres = f"camera.resolution=[{res[0]},{res[1]}]"
    ref = out / f"{name}-ref.exr"
    _, txt = run([MURK, "reference", str(scene), "--spp", str(args.ref_spp), "--cache", str(out / "refs"),
                  "--threads", str(args.threads), "-o", str(ref), "--set", sres, "-q"])
    noise = json.loads(txt.strip().splitlines()[-1])["noise_rmse"] if txt.strip() else float("nan")
    rows, c = [], []
    for spp in args.path_spp:
        img = out / f"{name}-path-{spp}.exr"
        t = render(scene, img, [sres, "render.integrator=\"path\"", f"render.spp={spp}", "render.seed=1"], args.threads)
        m = compare(img, ref)
        c.append(m["rmse"] ** 2 * t)
        rows.append((f"path {spp} spp", t, m, None))
    cpath = statistics.median(c)
    for spp in args.photon_spp:
        img = out / f"{name}-photon-{spp}.exr"
        t = render(scene, img, [sres, "render.integrator=\"photon\"", f"render.spp={spp}", "render.seed=1"] + args.set,
                   args.threads)
        m = compare(img, ref)
        rows.append((f"photon {spp} spp", t, m, cpath / m["rmse"] ** 2))
    print(f"\n### {name} ({res[0]}x{res[1]}; reference path {args.ref_spp} spp, its noise RMSE {noise:.3g})\n")
    print("| render | wall s | RMSE | relMSE | SSIM | mean / ref | path s for this RMSE | photon / path time |")
    print("|---|---|---|---|---|---|---|---|")
    for label, t, m, tp in rows:
        eq = f"{tp:.3g}" if tp else ""
        ratio = f"**{t / tp:.3f}**" if tp else ""
        print(f"| {label} | {t:.2f} | {m['rmse']:.4g} | {m['relmse']:.4g} | {m['ssim']:.3f} | "
              f"{m['mean_a'] / m['mean_b']:.4f} | {eq} | {ratio} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", action="append", help="scene name in scenes/ (default: cloud, cornell-smoke, fog-glass)")
    ap.add_argument("--resolution", type=int, nargs=2)
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--path-spp", type=int, nargs="+", default=[4, 16, 64])
    ap.add_argument("--photon-spp", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--set", action="append", default=[], help="extra K=V for the photon renders")
    args = ap.parse_args()
    out = ROOT / "out" / "pvp"
    out.mkdir(parents=True, exist_ok=True)
    scenes = [(s, dict(SCENES).get(s, [160, 120])) for s in args.scene] if args.scene else SCENES
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"murk {MURK}; {cpu}, {os.cpu_count()} hardware threads, {args.threads} render threads; "
          f"load average at start {os.getloadavg()[0]:.1f}")
    for name, res in scenes:
        bench_scene(name, args.resolution or res, args, out)


if __name__ == "__main__":
    main()
