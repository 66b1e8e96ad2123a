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

The same statistics for Blender Cycles (the peer of docs/checking-against-cycles.md),
on the same scene, resolution, samples and mask:

    bench/peers/.venv-cycles/bin/python bench/fireflies.py --peer cycles --ref murk-ref.npz \
        [--cycles-ref-spp 4096] [--renders 256] [--json out.json]

It needs murk's cached reference (--ref, written by a murk run) for the mask
(alpha and the emission pass are murk's); each pixel's mean is Cycles' own,
from a Cycles render of --cycles-ref-spp samples (Cycles' volume marching is
biased by its step, so its mean is not murk's). The scene is converted by
bench/cycles/murk2cycles.py's build(); CPU per sample is the difference of a
1-spp and the reference render's process CPU time (sync and BVH excluded).
No per-pass split for Cycles.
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


def statistics(x, mu, spp, ratio_bound, pass_x=None):
    """x: (renders, pixels) samples, mu: (pixels,) each pixel's mean; pass_x: {pass: (renders, pixels)}."""
    renders = x.shape[0]
    ratio = x / mu[None, :]
    out = ratio > ratio_bound
    m2 = (x * x).sum()
    per_pixel_var = x.var(axis=0, ddof=1) * spp
    img_means = x.mean(axis=1)
    res = {
        "outlier_fraction": float(out.mean()),
        "outlier_m2_share": float((x[out] ** 2).sum() / m2),
        "max_ratio": float(ratio.max()),
        "var_x_spp_mean": float(per_pixel_var.mean()),
        "var_x_spp_median": float(np.median(per_pixel_var)),
        # relative to each pixel's mean squared: comparable between renderers whose means differ
        "rel_var_x_spp_mean": float((per_pixel_var / mu ** 2).mean()),
        "mask_mean": float(x.mean()),
        "mask_mean_se": float(img_means.std(ddof=1) / np.sqrt(renders)),
        "ref_mask_mean": float(mu.mean()),
    }
    if pass_x is not None:
        P = pass_x
        res["m2_share_by_pass"] = {k: float((P[k] * x).sum() / m2) for k in P}
        res["outlier_m2_share_by_pass"] = {k: float((P[k][out] * x[out]).sum() / m2) for k in P}
        res["outliers_by_main_pass"] = {}
        if out.any():
            keys = list(P)
            main_pass = np.stack([P[k][out] for k in keys]).argmax(axis=0)
            res["outliers_by_main_pass"] = {keys[j]: int((main_pass == j).sum()) for j in range(len(keys))
                                            if (main_pass == j).any()}
    return res


def print_statistics(res, a, label):
    print(f"{label} {a.scene} {a.res[0]}x{a.res[1]}, {a.renders} renders x {a.spp} spp, sets {a.set}")
    print(f"  mask (alpha > 0.3, emission pass < 5%): {res['mask_pixels']} pixels")
    print(f"  samples above {a.ratio:g}x the pixel mean: {100 * res['outlier_fraction']:.3f}%, "
          f"{100 * res['outlier_m2_share']:.1f}% of the second moment, largest {res['max_ratio']:.1f}x")
    print(f"  per-pixel variance x spp: mean {res['var_x_spp_mean']:.5f}, median {res['var_x_spp_median']:.2e}; "
          f"relative to mean^2: {res['rel_var_x_spp_mean']:.3f}")
    print(f"  mask mean {res['mask_mean']:.5f} +- {res['mask_mean_se']:.5f} (reference {res['ref_mask_mean']:.5f})")
    print(f"  image mean {res['image_mean']:.5f} +- {res['image_mean_se']:.5f}")
    print(f"  CPU {res['cpu_s']:.2f} s, {res['cpu_us_per_sample']:.1f} us per sample; "
          f"variance x CPU per sample {res['var_x_spp_x_cpu']:.5f}")
    if "m2_share_by_pass" in res:
        print("  second moment by pass (all / outliers): " + ", ".join(
            f"{k} {100 * res['m2_share_by_pass'][k]:.1f}/{100 * res['outlier_m2_share_by_pass'][k]:.1f}%"
            for k in PASSES if res['m2_share_by_pass'][k] != 0))
        print(f"  outliers by the pass carrying most: {res['outliers_by_main_pass']}")


def run_cycles(a):
    """The same statistics for Cycles (run under bench/peers/.venv-cycles/bin/python)."""
    sys.path.insert(0, str(ROOT / "bench" / "cycles"))
    import murk2cycles as m2c
    import tempfile
    ov = {"camera.resolution": list(a.res), **m2c.parse_sets(a.set)}
    info = m2c.build(a.scene, ov, threads=a.threads if a.threads > 0 else 2)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="fireflies-cycles-"))

    def one(spp, seed):
        r = m2c.render(tmp / "img.exr", spp, seed)
        return m2c.read_exr(tmp / "img.exr").mean(axis=2), r["cpu"]

    one(1, 999999)  # sync the scene (persistent data), not counted
    cyc_ref_path = pathlib.Path(a.cycles_ref) if a.cycles_ref else None
    if cyc_ref_path and cyc_ref_path.exists():
        cz = np.load(cyc_ref_path)
        ref, cpu_ref = cz["mean"], float(cz["cpu"])
    else:
        ref, cpu_ref = one(a.cycles_ref_spp, a.ref_seed)
        if cyc_ref_path:
            np.savez(cyc_ref_path, mean=ref, cpu=cpu_ref, spp=a.cycles_ref_spp)
    if not (a.ref and pathlib.Path(a.ref).exists()):
        sys.exit("fireflies.py --peer cycles: needs --ref, murk's cached reference npz (the mask)")
    z = np.load(a.ref)
    ref_alpha, ref_em, ref_murk = z["alpha"], z["emission"], z["mean"]
    mask = (ref_alpha > 0.3) & (ref_em < 0.05 * ref_murk) & (ref_murk > 0)
    if ref.shape != mask.shape:
        sys.exit(f"fireflies.py: Cycles image {ref.shape} is not murk's reference {mask.shape}")
    mask &= ref > 0
    xs, whole, cpu1 = [], [], []
    for i in range(a.renders):
        b, c = one(a.spp, a.seed0 + i)
        xs.append(b[mask])
        whole.append(b.mean())
        cpu1.append(c)
    x = np.array(xs)
    res = statistics(x, ref[mask], a.spp, a.ratio)
    n_pix = a.res[0] * a.res[1]
    # per sample: the reference render's CPU less one render's fixed cost (the 1-spp renders' median)
    fixed = float(np.median(cpu1))  # a 1-spp render is nearly all fixed cost
    per_sample = (cpu_ref - fixed) / ((a.cycles_ref_spp - a.spp) * n_pix)
    res.update({
        "renderer": "cycles " + info["blender"], "settings": info["settings"], "scene": a.scene, "res": a.res,
        "renders": a.renders, "spp": a.spp, "sets": a.set, "mask_pixels": int(mask.sum()),
        "ref_spp": a.cycles_ref_spp, "murk_ref_mask_mean": float(ref_murk[mask].mean()),
        "image_mean": float(np.mean(whole)), "image_mean_se": float(np.std(whole, ddof=1) / np.sqrt(a.renders)),
        "cpu_s": float(np.sum(cpu1)), "cpu_fixed_per_render_s": fixed,
        "cpu_us_per_sample": 1e6 * per_sample,
    })
    res["var_x_spp_x_cpu"] = res["var_x_spp_mean"] * res["cpu_us_per_sample"]
    print_statistics(res, a, "cycles")
    print(f"  (murk's reference over the same mask: {res['murk_ref_mask_mean']:.5f}; "
          f"CPU per sample from the {a.cycles_ref_spp}-spp render less the fixed {fixed:.2f} s of a 1-spp one)")
    return res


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
    ap.add_argument("--peer", choices=("murk", "cycles"), default="murk")
    ap.add_argument("--cycles-ref-spp", type=int, default=4096)
    ap.add_argument("--cycles-ref", help="cache Cycles' reference (npz) here; reused when it exists")
    ap.add_argument("--json", help="write the numbers here")
    a = ap.parse_args(argv)
    if a.peer == "cycles":
        res = run_cycles(a)
        if a.json:
            pathlib.Path(a.json).write_text(json.dumps(res, indent=1))
        return res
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
    res = statistics(x, ref[mask], a.spp, a.ratio, {k: np.array(v) for k, v in pass_vals.items()})
    res.update({
        "renderer": "murk", "scene": a.scene, "res": a.res, "renders": a.renders, "spp": a.spp, "sets": a.set,
        "mask_pixels": n_mask, "ref_spp": a.ref_spp,
        "image_mean": float(np.mean(whole)),
        "image_mean_se": float(np.std(whole, ddof=1) / np.sqrt(a.renders)),
        "cpu_s": cpu,
        "cpu_us_per_sample": 1e6 * cpu / (a.renders * a.spp * a.res[0] * a.res[1]),
    })
    res["var_x_spp_x_cpu"] = res["var_x_spp_mean"] * res["cpu_us_per_sample"]
    print_statistics(res, a, "murk")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    main()
