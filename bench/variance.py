#!/usr/bin/env python3
"""Per-sample variance of a renderer, per pixel, from independent renders.

K renders of the same scene at s samples per pixel with different seeds give,
per pixel and channel, the sample variance v of the K images; the variance of
one sample is about s v (the s samples of a pixel are independent or, with
murk's stratified samplers, at most as variable as independent ones, so s v
is what a user sees at equal spp). The mean of s v over pixels and channels
is the number to compare; the darkest tenth of the pixels (by the mean image)
is reported separately, as that is where a poor light selection shows.

    python3 bench/variance.py SCENE --label before [--murk PATH] [--renders 8] [--spp 4] [--set K=V ...]
    bench/peers/.venv/bin/python bench/variance.py SCENE --label mitsuba --mitsuba
    python3 bench/variance.py --compare out/variance/SCENE/before out/variance/SCENE/after [--dark-from REF.exr]

Each run writes LABEL.json (summary) and LABEL.npz (mean image and per-pixel
per-sample variance) under --out (default out/variance/<scene name>/).
--compare prints the ratio of mean per-sample variance (second over first),
the ratio over the first's darkest tenth, and whether the means agree: the
largest |mean difference| over pixels in units of its standard error (about
4 or 5 for 128 x 128 x 3 pixels with no real difference).

The darkest tenth should be chosen by an image independent of both runs
(--dark-from: an EXR rendered with other seeds, e.g. a murk reference):
chosen by the first run's own mean image, it picks the pixels whose samples
happened to come out low, and those have a lower sample variance too, which
flatters the first run (on bench/scenes/smoke-quad-env.json Mitsuba's
darkest tenth by its own image read 1.40x murk's variance; by an
independent reference, see docs/performance.md).
"""
import argparse
import json
import os
import pathlib
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def murk_runs(murk_bin):
    """murk.runs, with MURK_BIN pointing at the binary to measure."""
    if murk_bin:
        os.environ["MURK_BIN"] = str(pathlib.Path(murk_bin).resolve())
    try:
        from murk import runs
    except ImportError as e:
        sys.exit(f"variance.py: cannot import the murk package ({e}); build murk and use the project's .venv")
    return runs


def render_murk(args, seeds):
    runs = murk_runs(args.murk)
    from murk._murk import read_exr

    imgs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            out = pathlib.Path(tmp) / f"r{seed}.exr"
            sets = runs.set_args({"render.spp": args.spp, "render.seed": seed}) + list(args.set)
            runs.render(args.scene, out, sets, threads=args.threads)
            imgs.append(np.asarray(read_exr(str(out))[0], dtype=np.float64)[..., :3])
    return imgs, runs.machine_info()


def render_mitsuba(args, seeds):
    """Mitsuba 3 (bench/peers/install.sh) through bench/mitsuba/murk2mitsuba.py, as bench/peers/run.py does."""
    sys.path.insert(0, str(ROOT / "bench" / "mitsuba"))
    from drjit_llvm import libllvm_path
    llvm = libllvm_path(19)
    if llvm:
        os.environ["DRJIT_LIBLLVM_PATH"] = llvm
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError:
        sys.exit("variance.py: mitsuba is not importable; run bench/peers/install.sh and use bench/peers/.venv/bin/python")
    import murk2mitsuba

    mi.set_variant(args.mitsuba_variant)
    dr.set_thread_count(args.threads)
    passes = [(ch, mi.load_dict(d)) for ch, d in murk2mitsuba.passes(args.scene, rr_depth=args.rr_depth)]
    imgs = []
    for seed in seeds:
        img = None
        for chans, sc in passes:
            im = np.array(mi.render(sc, seed=seed, spp=args.spp), dtype=np.float64)[..., :3]
            if img is None:
                img = np.zeros_like(im)
            img[..., chans] = im[..., chans]
        imgs.append(img)
    return imgs, {"renderer": f"mitsuba {mi.__version__} {args.mitsuba_variant}, rr_depth {args.rr_depth}"}


def summarise(imgs, spp):
    stack = np.stack(imgs)
    mean = stack.mean(axis=0)
    var = stack.var(axis=0, ddof=1) * spp  # per-sample variance, per pixel and channel
    lum = mean.mean(axis=2)
    dark = lum <= np.quantile(lum, 0.1)
    return mean, var, {
        "renders": len(imgs), "spp": spp,
        "image_mean": float(mean.mean()),
        "per_sample_variance": float(var.mean()),
        "per_sample_variance_darkest_tenth": float(var[dark].mean()),
    }


def dark_image(path):
    """Mean image (H, W, 3) of a saved run (.npz) or an EXR, for choosing the darkest tenth."""
    path = str(path)
    if path.endswith(".npz"):
        return np.load(path)["mean"]
    from murk._murk import read_exr

    return np.asarray(read_exr(path)[0], dtype=np.float64)[..., :3]


def compare(a_base, b_base, dark_from=None):
    a, b = np.load(str(a_base) + ".npz"), np.load(str(b_base) + ".npz")
    ia, ib = json.loads(pathlib.Path(str(a_base) + ".json").read_text()), json.loads(pathlib.Path(str(b_base) + ".json").read_text())
    sel = a["mean"] if dark_from is None else dark_image(dark_from)
    if sel.shape != a["mean"].shape:
        sys.exit(f"variance.py: --dark-from {dark_from} is {sel.shape[1]}x{sel.shape[0]}, the runs are "
                 f"{a['mean'].shape[1]}x{a['mean'].shape[0]}")
    lum = sel.mean(axis=2)
    dark = lum <= np.quantile(lum, 0.1)
    se = np.sqrt(a["var"] / (ia["renders"] * ia["spp"]) + b["var"] / (ib["renders"] * ib["spp"]))
    z = np.abs(a["mean"] - b["mean"]) / np.maximum(se, 1e-30)
    res = {
        "variance_ratio": float(b["var"].mean() / a["var"].mean()),
        "variance_ratio_darkest_tenth": float(b["var"][dark].mean() / a["var"][dark].mean()),
        "image_mean_a": float(a["mean"].mean()), "image_mean_b": float(b["mean"].mean()),
        # The whole image's mean: its standard error from the per-pixel ones (pixels independent).
        "image_mean_z": float(abs(a["mean"].mean() - b["mean"].mean()) / (np.sqrt((se ** 2).sum()) / se.size)),
        "max_pixel_z": float(z.max()),
        "darkest_tenth_chosen_by": "first run" if dark_from is None else str(dark_from),
    }
    print(json.dumps(res, indent=1))
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?")
    ap.add_argument("--label", default="murk")
    ap.add_argument("--murk", help="murk binary (default: $MURK_BIN, else the build next to the package)")
    ap.add_argument("--mitsuba", action="store_true", help="render with Mitsuba 3 instead of murk")
    ap.add_argument("--mitsuba-variant", default="llvm_ad_rgb")
    ap.add_argument("--rr-depth", type=int, default=5, help="Mitsuba's roulette depth (its default, 5)")
    ap.add_argument("--renders", type=int, default=8)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--set", action="append", default=[], help="murk --set override (murk only)")
    ap.add_argument("--out", help="output folder (default out/variance/<scene name>)")
    ap.add_argument("--dark-from", help="with --compare: choose the darkest tenth by this image (EXR or .npz), "
                    "independent of both runs")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two saved runs (paths without suffix)")
    args = ap.parse_args()
    if args.compare:
        compare(*args.compare, dark_from=args.dark_from)
        return
    if not args.scene:
        ap.error("a scene is required (or --compare A B)")
    if args.renders < 2:
        ap.error("--renders must be at least 2")
    out = pathlib.Path(args.out or ROOT / "out" / "variance" / pathlib.Path(args.scene).stem)
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(args.first_seed, args.first_seed + args.renders))
    imgs, machine = (render_mitsuba if args.mitsuba else render_murk)(args, seeds)
    mean, var, info = summarise(imgs, args.spp)
    info.update({"scene": str(args.scene), "label": args.label, "sets": args.set, "machine": machine})
    np.savez_compressed(out / f"{args.label}.npz", mean=mean, var=var)
    (out / f"{args.label}.json").write_text(json.dumps(info, indent=1) + "\n")
    print(json.dumps({k: info[k] for k in ("label", "image_mean", "per_sample_variance",
                                           "per_sample_variance_darkest_tenth")}))


if __name__ == "__main__":
    main()
