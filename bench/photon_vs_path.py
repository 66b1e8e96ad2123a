#!/usr/bin/env python3
"""Error against time: the photon integrator against the path tracer.

For each scene: a converged `path` reference from `murk reference` (cached
in out/pvp/refs), the path tracer at a ladder of spp, and the photon
integrator at its defaults over a ladder of spp (plus any extra settings).
Time is the CPU time (user + system, all threads) of the whole `murk render`
process (start-up, load, photon tracing, render): on a shared machine it
measures work more stably than wall time. Divide by the thread count for an
ideal wall time.

Path tracing is unbiased, so its error falls as 1/spp: a least-squares fit
of time = a + b / E over its ladder (a: start-up and load; E: MSE or relMSE)
gives the time the path tracer needs to reach a given error. The table
states, for each photon render, that equal-error path time and the ratio
photon time / path time (below 1: photon mapping wins), for RMSE and for
relMSE. RMSE is dominated by the few pixels that see an emitter's edge,
which only spp resolves; relMSE weighs every pixel by its own brightness.

    .venv/bin/python bench/photon_vs_path.py [--scene S ...] [--resolution W H] [--ref-spp N] [--threads 2]
"""
import argparse
import json
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENES = [("cloud", [160, 120]), ("cornell-smoke", [128, 128]), ("fog-glass", [160, 120])]

try:
    from murk import runs  # the project's .venv (bootstrap links the build's package), or PYTHONPATH=build/python
except ImportError as e:
    sys.exit(f"photon_vs_path.py: cannot import the murk package ({e}); run it with the project's .venv/bin/python")


def render(scene, out, sets, threads):
    """CPU seconds (user + system) of one `murk render` process: on a shared machine the stabler measure of work."""
    return runs.render(scene, out, sets, threads=threads)["cpu_s"]


def compare(a, b):
    return runs.compare(a, b, flip=False)


def bench_scene(name, res, args, out):
    scene = ROOT / "scenes" / f"{name}.json"
    if res is None:  # the scene's own resolution
        res = json.loads(scene.read_text())["camera"]["resolution"]
    sres = f"camera.resolution=[{res[0]},{res[1]}]"
    ref = out / f"{name}-{res[0]}x{res[1]}-ref.exr"
    ref_spp = args.ref_spp_by_scene.get(name, args.ref_spp)
    if name in args.ref_file:  # a given reference (e.g. Mitsuba's, converted), with its noise RMSE
        path, noise = args.ref_file[name]
        ref, ref_spp = pathlib.Path(path), f"given ({path})"
    else:
        info = runs.reference(scene, [sres], spp=ref_spp, threads=args.threads, output=ref,
                              cache=str(args.refs or out / "refs"))
        noise = float(info.get("noise_rmse") or 0.0)

    def corrected(m):  # the reference's own noise is in every MSE: take it out (as bench/peers/run.py)
        m["rmse_raw"] = m["rmse"]
        m["rmse"] = math.sqrt(max(m["rmse"] ** 2 - noise ** 2, 1e-30))
        return m
    rows, fit = [], []
    for spp in args.path_spp:
        img = out / f"{name}-path-{spp}.exr"
        t = render(scene, img, [sres, "render.integrator=\"path\"", f"render.spp={spp}", "render.seed=1"], args.threads)
        m = corrected(compare(img, ref))
        fit.append((t, m["rmse"] ** 2, m["relmse"]))
        rows.append((f"path {spp} spp", t, m))
    # time = a + b / E, least squares in (1/E, time), for E = MSE and relMSE
    def line(xs, ys):
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / max(1e-300, sum((x - mx) ** 2 for x in xs))
        return my - b * mx, b
    a_mse, b_mse = line([1 / f[1] for f in fit], [f[0] for f in fit])
    a_rel, b_rel = line([1 / f[2] for f in fit], [f[0] for f in fit])
    for spp in args.photon_spp:
        img = out / f"{name}-photon-{spp}.exr"
        t = render(scene, img, [sres, "render.integrator=\"photon\"", f"render.spp={spp}", "render.seed=1"] + args.set,
                   args.threads)
        rows.append((f"photon {spp} spp", t, corrected(compare(img, ref))))
    for spp in args.adaptive_spp:  # adaptive sampling up to 16x
        img = out / f"{name}-photon-{spp}-adaptive.exr"
        t = render(scene, img, [sres, "render.integrator=\"photon\"", f"render.spp={spp}", "render.seed=1",
                                f"render.adaptive.max_spp={16 * spp}"] + args.set, args.threads)
        rows.append((f"photon {spp} spp, adaptive to {16 * spp}", t, corrected(compare(img, ref))))
    print(f"\n### {name} ({res[0]}x{res[1]}; reference path {ref_spp} spp, its noise RMSE {noise:.3g}, "
          "subtracted from every RMSE (relMSE is raw); "
          f"path fit: t = {a_mse:.2f} s + {b_mse:.3g} / MSE)\n")
    print("| render | CPU s | RMSE | relMSE | SSIM | mean / ref | path s at this RMSE | photon / path | "
          "path s at this relMSE | photon / path |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, t, m in rows:
        cells = ["", "", "", ""]
        if label.startswith("photon"):
            tm, tr = a_mse + b_mse / m["rmse"] ** 2, a_rel + b_rel / m["relmse"]
            cells = [f"{tm:.3g}", f"**{t / tm:.2f}**", f"{tr:.3g}", f"**{t / tr:.2f}**"]
        print(f"| {label} | {t:.2f} | {m['rmse']:.4g} | {m['relmse']:.4g} | {m['ssim']:.3f} | "
              f"{m['mean_a'] / m['mean_b']:.4f} | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", action="append", help="scene name in scenes/ (default: cloud, cornell-smoke, fog-glass)")
    ap.add_argument("--resolution", type=int, nargs=2)
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--native", action="store_true",
                    help="each scene at its own resolution; references at 1024 spp (Cornell 512), the peers bench's")
    ap.add_argument("--refs", help="reference cache folder (default out/pvp/refs)")
    ap.add_argument("--ref-file", action="append", default=[], metavar="SCENE=EXR:NOISE",
                    help="use this reference image (and its noise RMSE) for SCENE instead of murk reference")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--path-spp", type=int, nargs="+", default=[4, 16, 64])
    ap.add_argument("--photon-spp", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--adaptive-spp", type=int, nargs="*", default=[4],
                    help="photon renders with adaptive sampling from this spp to 16x it")
    ap.add_argument("--set", action="append", default=[], help="extra K=V for the photon renders")
    args = ap.parse_args()
    out = ROOT / "out" / "pvp"
    out.mkdir(parents=True, exist_ok=True)
    scenes = [(s, dict(SCENES).get(s, [160, 120])) for s in args.scene] if args.scene else SCENES
    args.ref_spp_by_scene = {}
    args.ref_file = {k: (v.rsplit(":", 1)[0], float(v.rsplit(":", 1)[1]))
                     for k, v in (r.split("=", 1) for r in args.ref_file)}
    if args.native:
        scenes = [(s, None) for s, _ in scenes]
        args.ref_spp_by_scene = {"cloud": 1024, "cornell-smoke": 512, "fog-glass": 1024}
    m = runs.machine_info()
    print(f"murk {m['murk_bin']} ({m['murk']}, {m['source']}); {m['cpu']}, {m['cores']} hardware threads, "
          f"{args.threads} render threads; load average at start {m['loadavg'].split()[0]}")
    for name, res in scenes:
        bench_scene(name, args.resolution or res, args, out)


if __name__ == "__main__":
    main()
