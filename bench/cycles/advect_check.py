#!/usr/bin/env python3
"""The blurred fireball as the format defines it, built without murk's motion-blur code.

    bench/peers/.venv-cycles/bin/python bench/cycles/advect_check.py [--murk build/tools/murk] [--spp 16] [--times 8]

scenes/fireball-blur.json looks every grid up at x - t V(x) (format 1.1,
first-order Eulerian). Here that lookup is done in Python (trilinear, at
the voxel points) for `--times` times at the centres of equal parts of the
shutter [-0.2, 0.2], each advected grid set is written to a VDB file and
rendered static by murk's path tracer (160 x 120), and the renders are
averaged: the expected blurred image up to the resampling. Prints the
means, to set beside murk's and Cycles' blurred renders in
bench/cycles/check.py (fireball-blur).
"""
import argparse
import json
import pathlib
import subprocess
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
import murk2cycles as mc  # noqa: E402  (bpy, and its openvdb)
import openvdb  # noqa: E402


def trilerp(A, p):
    p = np.clip(p, 0, np.array(A.shape[:3]) - 1.001)
    i = np.floor(p).astype(int)
    f = p - i
    out = 0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = ((f[..., 0] if dx else 1 - f[..., 0]) * (f[..., 1] if dy else 1 - f[..., 1])
                     * (f[..., 2] if dz else 1 - f[..., 2]))
                out = out + w * A[i[..., 0] + dx, i[..., 1] + dy, i[..., 2] + dz]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"))
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--times", type=int, default=8)
    ap.add_argument("--pad", type=int, default=20, help="voxels added around the grids' boxes")
    args = ap.parse_args()
    out = HERE / "out" / "advect"
    out.mkdir(parents=True, exist_ok=True)
    scene = json.load(open(ROOT / "scenes" / "fireball-blur.json"))
    med = scene["media"][0]
    src = str(ROOT / "scenes" / med["file"])
    names = [med["grid"], med["emission"]["grid"], med["emission"]["blackbody"]["grid"]]
    gd = openvdb.read(src, names[0])
    lo = np.array(gd.evalActiveVoxelBoundingBox()[0]) - args.pad
    hi = np.array(gd.evalActiveVoxelBoundingBox()[1]) + args.pad
    shape = tuple(hi - lo + 1)

    def dense(name, vec=False):
        g = openvdb.read(src, name)
        if g.transform.indexToWorld((1.0, 2.0, 3.0)) != gd.transform.indexToWorld((1.0, 2.0, 3.0)):
            sys.exit(f"{src}:{name}: another transform than {names[0]}'s")
        a = np.zeros(shape + ((3,) if vec else ()), np.float32)
        g.copyToArray(a, ijk=tuple(int(v) for v in lo))
        return a

    grids = {n: dense(n) for n in names}
    V = dense(med["velocity"]["grid"], True).astype(np.float64) * float(med["velocity"].get("scale", 1.0))
    h = gd.transform.voxelSize()[0]
    idx = np.stack(np.meshgrid(*[np.arange(n, dtype=np.float64) for n in shape], indexing="ij"), -1)
    o, c = scene["camera"]["shutter"]
    ts = o + (np.arange(args.times) + 0.5) / args.times * (c - o)
    static = json.loads(json.dumps(scene))
    del static["media"][0]["velocity"]
    del static["camera"]["shutter"]
    static["camera"]["resolution"] = [160, 120]
    acc = 0
    for k, t in enumerate(ts):
        p = idx - t * V / h                  # the identity transform: index units = world / h
        gs = []
        for n, A in grids.items():
            g = openvdb.FloatGrid()
            g.name = n
            g.transform = gd.transform
            g.copyFromArray(trilerp(A, p).astype(np.float32), ijk=tuple(int(v) for v in lo), tolerance=0.0)
            gs.append(g)
        openvdb.write(str(out / f"adv{k}.vdb"), grids=gs)
        s = json.loads(json.dumps(static))
        s["media"][0]["file"] = str(out / f"adv{k}.vdb")
        json.dump(s, open(out / f"adv{k}.json", "w"))
        subprocess.run(["nice", "-n", "19", args.murk, "render", str(out / f"adv{k}.json"), "-o", str(out / f"adv{k}.exr"),
                        "--spp", str(args.spp), "--threads", "2", "-q", "--seed", str(k),
                        "--set", "render.integrator=path"], check=True)
        img = mc.read_exr(out / f"adv{k}.exr")
        acc = acc + img / len(ts)
        print(f"t {t:+.3f}: mean {np.round(img.reshape(-1, 3).mean(0), 5)}", flush=True)
    print(f"mean of the {len(ts)} static renders of advected grids: {np.round(acc.reshape(-1, 3).mean(0), 5)}")


if __name__ == "__main__":
    main()
