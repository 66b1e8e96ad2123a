#!/usr/bin/env python3
"""How much of murk's lead is its sampler: RMSE at equal spp for murk (Owen-
scrambled Sobol pixel samples), Mitsuba llvm with its default `independent`
sampler and with its `ldsampler` (Mitsuba's low-discrepancy (0,2)-sequence
sampler), against the references that run.py cached.

    bench/peers/.venv/bin/python bench/peers/samplers.py [--spp 16 64] [--scenes cornell-smoke,cloud]

Run after run.py (it reads bench/peers/out/results.json for the reference
files and their noise). Prints a markdown table.
"""
import argparse
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "bench" / "mitsuba"))

import run as peers  # noqa: E402  (the same setup: variants, threads, roulette)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--scenes", default="cornell-smoke,cloud")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"))
    args = ap.parse_args()
    results = json.loads((peers.OUT / "results.json").read_text())
    import murk2mitsuba
    llvm = peers.Mitsuba("llvm_ad_rgb", args.threads)
    mk = peers.Murk(args.murk, args.threads)
    mi = llvm.mi
    print("| scene | spp | murk path (Sobol) | Mitsuba llvm `independent` | Mitsuba llvm `ldsampler` |")
    print("|---|---:|---:|---:|---:|")
    for name in args.scenes.split(","):
        scene = ROOT / "scenes" / f"{name}.json"
        ref = results["scenes"][name]["reference"]
        who, rspp = peers.REFS[name]
        refinfo = mk.reference(scene, rspp, peers.OUT / "refs") if who == "murk" else None
        if refinfo is None:
            print(f"| {name} | skipped: its reference is Mitsuba's | | | |")
            continue
        R, var = refinfo["img"], float(ref["noise_rmse"]) ** 2
        err = lambda img: float(np.sqrt(max(peers.mse(img, R) - var, 1e-30)))  # noqa: E731
        mi.set_variant("llvm_ad_rgb")
        for spp in args.spp:
            row = [err(mk.render(scene, HERE / "out" / "sampler-murk.exr", spp, 77, ["render.integrator=path"])["img"])]
            for sampler in ("independent", "ldsampler"):
                acc = None
                for chans, d in murk2mitsuba.passes(str(scene), spp=spp, seed=77, rr_depth=peers.MITSUBA_RR_DEPTH):
                    d["sensor"]["sampler"] = {"type": sampler, "sample_count": spp, "seed": 77}
                    img = np.array(mi.render(mi.load_dict(d), spp=spp), dtype=np.float64)[..., :3]
                    acc = np.zeros_like(img) if acc is None else acc
                    acc[..., chans] = img[..., chans]
                row.append(err(acc))
            print(f"| {name} | {spp} | " + " | ".join(f"{e:.4g}" for e in row) + " |", flush=True)


if __name__ == "__main__":
    main()
