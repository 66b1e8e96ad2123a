#!/usr/bin/env python3
"""Fireflies in the path tracer's fire-lit smoke (issue #13), reproducibly.

Renders N images of SPP samples per pixel with different seeds (default
sixteen 1-spp images, so every pixel value is one sample) and a reference
image (REF_SPP samples, its own seed) that gives each pixel's mean and the
mask. The mask is the outer smoke: alpha > 0.3 and the `emission` pass (light
seen directly) under 5% of the pixel's value, in the reference. Over the mask
(channel means of RGB) it prints

  * the fraction of samples above 16x their pixel's mean, their share of the
    second moment (sum of x^2 over them / sum of x^2 over all), the largest
    ratio x / mean;
  * per pixel, the variance of one sample (sample variance of the N values
    times SPP), mean and median over the mask, and the image mean with its
    standard error;
  * per technique: every pixel value is the sum of the passes (emission,
    volume_direct = single scattering at a camera ray's first vertex,
    volume_indirect, surface_direct = the floor, surface_indirect, caustics),
    so sum_p x_p x over samples splits the second moment by pass, over all
    samples and over the outliers; and which pass carries most of each
    outlier;
  * user CPU time per sample of the N renders (getrusage; the machine may be
    shared, so compare runs made one after the other).

    .venv/bin/python bench/fireflies.py [--scene scenes/fireball.json] [--res 40 30]
        [--renders 16] [--spp 1] [--ref-spp 256] [--set render.emission_distance=free_flight]
        [--json out.json]

Both sets of renders run in this process through the murk Python module
(the build's python/ folder on the path, as tools/bootstrap.sh sets up).
"""
import argparse
import json
import pathlib
import resource
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
PASSES = ["emission", "volume_direct", "volume_indirect", "surface_direct", "surface_indirect", "caustics"]


def cpu_user():
    return resource.getrusage(resource.RUSAGE_SELF).ru_utime


def render(murk, scene, seed, spp, threads):
    s = scene.copy()
    s.seed = seed
    s.spp = spp
    r = murk.render(s, threads=threads, passes=True)
    p = r.passes
    beauty = np.asarray(r.beauty, dtype=np.float64).mean(axis=2)
    parts = {k: np.asarray(p[k], dtype=np.float64)[..., :3].mean(axis=2) for k in PASSES if k in p}
    return beauty, np.asarray(r.alpha, dtype=np.float64), parts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "fireball.json"))
    ap.add_argument("--res", type=int, nargs=2, default=[40, 30])
    ap.add_argument("--renders", type=int, default=16)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--ref-spp", type=int, default=256)
    ap.add_argument("--ref-seed", type=int, default=1000003)
    ap.add_argument("--ref", help="cache the reference (npz) here; reused when it exists")
    ap.add_argument("--seed0", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--ratio", type=float, default=16.0)
    ap.add_argument("--set", action="append", default=[], help="dotted.key=VALUE, as murk render --set")
    ap.add_argument("--json", help="write the numbers here")
    a = ap.parse_args(argv)
    try:
        import murk
    except ImportError as e:
        sys.exit(f"fireflies.py: cannot import murk ({e}); build murk and use the project's .venv")

    scene = murk.Scene.load(a.scene, a.set)
    scene.resolution = a.res

    if a.ref and pathlib.Path(a.ref).exists():
        z = np.load(a.ref)
        ref, ref_alpha, ref_em = z["mean"], z["alpha"], z["emission"]
    else:
        ref, ref_alpha, parts = render(murk, scene, a.ref_seed, a.ref_spp, 0)
        ref_em = parts["emission"]
        if a.ref:
            np.savez(a.ref, mean=ref, alpha=ref_alpha, emission=ref_em)
    mask = (ref_alpha > 0.3) & (ref_em < 0.05 * ref) & (ref > 0)
    n_mask = int(mask.sum())

    xs, pass_vals, whole = [], {k: [] for k in PASSES}, []
    t0 = cpu_user()
    for i in range(a.renders):
        b, _, parts = render(murk, scene, a.seed0 + i, a.spp, a.threads)
        xs.append(b[mask])
        whole.append(b.mean())
        for k in PASSES:
            pass_vals[k].append(parts[k][mask] if k in parts else np.zeros(n_mask))
    cpu = cpu_user() - t0
    x = np.array(xs)  # (N, pixels)
    P = {k: np.array(v) for k, v in pass_vals.items()}
    mu = ref[mask][None, :]
    ratio = x / mu
    out = ratio > a.ratio
    m2 = (x * x).sum()
    per_pixel_var = x.var(axis=0, ddof=1) * a.spp
    img_means = x.mean(axis=1)
    res = {
        "scene": a.scene, "res": a.res, "renders": a.renders, "spp": a.spp, "sets": a.set,
        "mask_pixels": n_mask, "ref_spp": a.ref_spp,
        "outlier_fraction": float(out.mean()),
        "outlier_m2_share": float((x[out] ** 2).sum() / m2),
        "max_ratio": float(ratio.max()),
        "var_x_spp_mean": float(per_pixel_var.mean()),
        "var_x_spp_median": float(np.median(per_pixel_var)),
        "mask_mean": float(x.mean()),
        "mask_mean_se": float(img_means.std(ddof=1) / np.sqrt(a.renders)),
        "ref_mask_mean": float(ref[mask].mean()),
        "image_mean": float(np.mean(whole)),
        "image_mean_se": float(np.std(whole, ddof=1) / np.sqrt(a.renders)),
        "cpu_user_s": cpu,
        "cpu_us_per_sample": 1e6 * cpu / (a.renders * a.spp * a.res[0] * a.res[1]),
        "m2_share_by_pass": {k: float((P[k] * x).sum() / m2) for k in PASSES},
        "outlier_m2_share_by_pass": {k: float((P[k][out] * x[out]).sum() / m2) for k in PASSES},
        "outliers_by_main_pass": {},
    }
    if out.any():
        stack = np.stack([P[k][out] for k in PASSES])
        main_pass = stack.argmax(axis=0)
        res["outliers_by_main_pass"] = {PASSES[j]: int((main_pass == j).sum()) for j in range(len(PASSES))
                                        if (main_pass == j).any()}
    res["var_x_spp_x_cpu"] = res["var_x_spp_mean"] * res["cpu_us_per_sample"]
    print(f"{a.scene} {a.res[0]}x{a.res[1]}, {a.renders} renders x {a.spp} spp, sets {a.set}")
    print(f"  mask (alpha > 0.3, emission pass < 5%): {n_mask} pixels")
    print(f"  samples above {a.ratio:g}x the pixel mean: {100 * res['outlier_fraction']:.3f}%, "
          f"{100 * res['outlier_m2_share']:.1f}% of the second moment, largest {res['max_ratio']:.1f}x")
    print(f"  per-pixel variance x spp: mean {res['var_x_spp_mean']:.5f}, median {res['var_x_spp_median']:.2e}")
    print(f"  mask mean {res['mask_mean']:.5f} +- {res['mask_mean_se']:.5f} (reference {res['ref_mask_mean']:.5f})")
    print(f"  image mean {res['image_mean']:.5f} +- {res['image_mean_se']:.5f}")
    print(f"  user CPU {cpu:.2f} s, {res['cpu_us_per_sample']:.1f} us per sample; "
          f"variance x CPU per sample {res['var_x_spp_x_cpu']:.5f}")
    print("  second moment by pass (all / outliers): " + ", ".join(
        f"{k} {100 * res['m2_share_by_pass'][k]:.1f}/{100 * res['outlier_m2_share_by_pass'][k]:.1f}%"
        for k in PASSES if res['m2_share_by_pass'][k] != 0))
    print(f"  outliers by the pass carrying most: {res['outliers_by_main_pass']}")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    main()
