#!/usr/bin/env python3
"""Error against time: the photon integrator against the path tracer.

Renders a converged `path` reference, then each configuration, and prints
wall time (total, including photon tracing) and RMSE / relMSE / SSIM against
the reference, as a markdown table. Scenes default to scenes/cloud.json at
160x120.

    python3 bench/photon_vs_path.py [--scene scenes/cloud.json] [--ref-spp 1024]
"""
import argparse
import json
import os
import pathlib
import re
import subprocess
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MURK = os.environ.get("MURK_BIN", str(ROOT / "build" / "tools" / "murk"))


def render(scene, out, sets, threads=2):
    cmd = [MURK, "render", str(scene), "-o", str(out), "--threads", str(threads)]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, r.stderr


def compare(a, b):
    r = subprocess.run([MURK, "compare", str(a), str(b), "--json"], capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "cloud.json"))
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--resolution", default="[160,120]")
    args = ap.parse_args()
    out = ROOT / "out" / "pvp"
    out.mkdir(parents=True, exist_ok=True)
    res = f"camera.resolution={args.resolution}"
    ref = out / "ref.exr"
    t_ref, _ = render(args.scene, ref, [res, "render.integrator=path", f"render.spp={args.ref_spp}", "render.seed=99"])
    configs = [("path 4 spp", ["render.integrator=path", "render.spp=4"]),
               ("path 16 spp", ["render.integrator=path", "render.spp=16"]),
               ("path 64 spp", ["render.integrator=path", "render.spp=64"]),
               ("photon 1 spp, 100k volume", ["render.integrator=photon", "render.spp=1", "render.photons.volume=100000"]),
               ("photon 4 spp, 100k volume", ["render.integrator=photon", "render.spp=4", "render.photons.volume=100000"]),
               ("photon 1 spp, 400k volume", ["render.integrator=photon", "render.spp=1", "render.photons.volume=400000"]),
               ("photon 4 spp, 400k volume", ["render.integrator=photon", "render.spp=4", "render.photons.volume=400000"]),
               ("photon 1 spp, 400k, fixed step", ["render.integrator=photon", "render.spp=1", "render.photons.volume=400000",
                                                   "render.march.mode=\"fixed\""]),
               ("photon 1 spp, 400k, resample", ["render.integrator=photon", "render.spp=1", "render.photons.volume=400000",
                                                 "render.resample=true"]),
               ("photon 1 spp, 400k, FG 8", ["render.integrator=photon", "render.spp=1", "render.photons.volume=400000",
                                             "render.final_gather.rays=8"])]
    print(f"Scene {pathlib.Path(args.scene).name} at {args.resolution}, reference: path {args.ref_spp} spp "
          f"({t_ref:.1f} s). 2 threads.\n")
    print("| configuration | wall s | RMSE | relMSE | SSIM | mean / ref mean |")
    print("|---|---|---|---|---|---|")
    for name, sets in configs:
        img = out / (re.sub(r"[^a-z0-9]+", "_", name) + ".exr")
        t, _ = render(args.scene, img, [res, "render.seed=1"] + sets)
        m = compare(img, ref)
        print(f"| {name} | {t:.2f} | {m['rmse']:.4g} | {m['relmse']:.4g} | {m['ssim']:.4f} | {m['mean_a'] / m['mean_b']:.4f} |")


if __name__ == "__main__":
    main()
