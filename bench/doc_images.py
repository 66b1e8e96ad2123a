#!/usr/bin/env python3
"""Re-renders the path/photon images of docs/methods.md ("Images") with the
current build, at the sizes and settings the page names, and prints each
render's time. PNGs go to docs/images/.

    python3 bench/doc_images.py [--threads 2]
"""
import argparse
import os
import pathlib
import subprocess
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MURK = os.environ.get("MURK_BIN", str(ROOT / "build" / "tools" / "murk"))

# (png name, scene, settings)
IMAGES = [
    ("fog-glass-path-256spp", "fog-glass", ["camera.resolution=[240,180]", "render.integrator=\"path\"", "render.spp=256"]),
    ("fog-glass-photon-4spp", "fog-glass", ["camera.resolution=[240,180]", "render.integrator=\"photon\"", "render.spp=4"]),
    ("cloud-path-64spp", "cloud", ["camera.resolution=[240,180]", "render.integrator=\"path\"", "render.spp=64"]),
    ("cloud-photon-4spp", "cloud", ["camera.resolution=[240,180]", "render.integrator=\"photon\"", "render.spp=4"]),
    ("cornell-path-256spp", "cornell-smoke", ["camera.resolution=[200,200]", "render.integrator=\"path\"", "render.spp=256"]),
    ("cornell-photon", "cornell-smoke", ["camera.resolution=[200,200]", "render.integrator=\"photon\"", "render.spp=16"]),
    ("cornell-photon-resample", "cornell-smoke",
     ["camera.resolution=[200,200]", "render.integrator=\"photon\"", "render.spp=16", "render.resample=true"]),
    ("cornell-photon-fg8", "cornell-smoke",
     ["camera.resolution=[200,200]", "render.integrator=\"photon\"", "render.spp=16", "render.final_gather.rays=8"]),
]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    out = ROOT / "docs" / "images"
    tmp = ROOT / "out" / "doc-images"
    tmp.mkdir(parents=True, exist_ok=True)
    for name, scene, sets in IMAGES:
        cmd = [MURK, "render", str(ROOT / "scenes" / f"{scene}.json"), "-o", str(tmp / f"{name}.exr"),
               "--preview", str(out / f"{name}.png"), "--threads", str(args.threads), "-q"]
        for s in sets:
            cmd += ["--set", s]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True)
        print(f"{name}: {time.perf_counter() - t0:.1f} s ({', '.join(sets)})", flush=True)


if __name__ == "__main__":
    main()
