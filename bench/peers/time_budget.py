#!/usr/bin/env python3
"""Time budgets against Mitsuba 3 (issue #11's wall-time targets).

    bench/peers/.venv/bin/python bench/peers/time_budget.py [--scenes cloud,...] [--budgets 12:60,60:300] [--write]

For each example scene: the reference of bench/peers/run.py (cached in
bench/peers/out/refs, its noise subtracted from every MSE), then

  Mitsuba llvm_ad_rgb: a warm-up render (JIT), a short render for its
      samples/s, and one render of about --peer-seconds (60); being
      unbiased, its MSE x time is constant, so that render gives its RMSE
      at every peer time (rmse * sqrt(t / T)); with --measure-peer it also
      renders each peer time itself;
  murk: `render.time_limit` = each murk time of --budgets (the whole wall
      time, scene load included, as `murk render --time`), photon and path
      integrators at the scene's settings, the progressive defaults
      choosing the passes; wall time, passes, RMSE and relMSE of each.

A budget pair "12:60" reads: murk photon with --time 12 against the error
Mitsuba llvm reaches in 60 s, judged twice: by RMSE (the measure of
docs/performance.md's other tables) and by relMSE (the issue's words), both
with the reference's noise subtracted pixel by pixel (its "noise" layer, the
halves' (A - B) / 2, as `murk compare` does). Mitsuba's corrected relMSE
scales with 1 / time like its MSE. The uncorrected relMSE of `murk compare`
is kept in the JSON.
Results go to bench/peers/out/time_budget.json; --write puts the table into
docs/performance.md (between <!-- timebudget:begin --> and <!-- timebudget:end -->).
"""
import argparse
import datetime
import json
import math
import os
import time

import numpy as np

import run as peers_run
from docsection import write_section
from run import OUT, REFS, ROOT, SCENES, Mitsuba, Murk, mitsuba_reference, scene_info, setup_mitsuba


def errors(img, ref_img, ref_noise):
    """(RMSE, relMSE as murk compare, relMSE) of img: the first and last with the reference's per-pixel
    noise subtracted, as murk compare's rmse_noise_corrected and relmse_noise_corrected."""
    d2, n2, w = (img - ref_img) ** 2, ref_noise ** 2, 1 / (ref_img ** 2 + 0.01)
    return (math.sqrt(max(float(np.mean(d2 - n2)), 1e-30)), float(np.mean(d2 * w)), float(np.mean((d2 - n2) * w)))


def bench_scene(name, args, murk, llvm, log):
    scene = ROOT / SCENES[name]
    _, W, H = scene_info(scene)
    odir = OUT / "time_budget" / name
    odir.mkdir(parents=True, exist_ok=True)
    who, rspp = REFS[name]
    ref = murk.reference(scene, rspp, OUT / "refs") if who == "murk" else mitsuba_reference(scene, rspp, llvm)
    ref_img, ref_noise = ref.pop("img"), ref.pop("noise_px")
    if ref_noise is None:
        peers_run.die(f"{name}: the reference has no per-pixel noise layer")
    log(f"{name}: reference {who} {ref['spp']} spp, noise rmse {float(ref['noise_rmse']):.4g}")
    res = {"scene": str(SCENES[name]), "resolution": [W, H],
           "reference": {"renderer": who, "spp": ref["spp"], "noise_rmse": float(ref["noise_rmse"])}}

    passes, t_load = llvm.load(scene)
    llvm.render(passes, 1, 99)  # JIT warm-up
    probe = llvm.render(passes, 4, 98)
    spp = max(4, round(4 * args.peer_seconds / probe["time"]))
    r = llvm.render(passes, spp, 97)
    e, rel, relc = errors(r.pop("img"), ref_img, ref_noise)
    res["llvm"] = {"load_s": t_load, "spp": spp, "time": r["time"], "cpu": r["cpu"], "rmse": e, "relmse": rel,
                   "relmse_nc": relc, "loadavg": r["loadavg"]}
    log(f"{name}: llvm {spp} spp {r['time']:.1f} s rmse {e:.4g} relmse {relc:.4g}")
    res["llvm_at"] = {}
    for _, p in args.pairs:
        res["llvm_at"][str(p)] = {"rmse": e * math.sqrt(r["time"] / p), "relmse_nc": relc * r["time"] / p,
                                  "how": "MSE x time"}
        if args.measure_peer and abs(p - r["time"]) > 0.05 * p:
            s = max(1, round(spp * p / r["time"]))
            q = llvm.render(passes, s, 96)
            qe, qrel, qrelc = errors(q.pop("img"), ref_img, ref_noise)
            res["llvm_at"][str(p)].update(measured_rmse=qe, measured_relmse=qrel, measured_relmse_nc=qrelc,
                                          measured_time=q["time"], spp=s)
            log(f"{name}: llvm {s} spp {q['time']:.1f} s rmse {qe:.4g} (predicted {res['llvm_at'][str(p)]['rmse']:.4g})")

    res["murk"] = {}
    for integrator in ("photon", "path"):
        for m, _ in args.pairs:
            out = odir / f"{integrator}-{m:g}.exr"
            rec = murk.runs.render(scene, out, [f"render.integrator={integrator}", f"render.time_limit={m:g}",
                                                "render.seed=4242"], threads=args.threads)
            e, rel, relc = errors(peers_run.read_exr(out), ref_img, ref_noise)
            key = f"{integrator}-{m:g}"
            res["murk"][key] = {"time_limit": m, "wall": rec["wall_s"], "cpu": rec["cpu_s"], "rmse": e, "relmse": rel,
                                "relmse_nc": relc,
                                "passes": int(float(rec.get("stat:passes", 1))),
                                "loadavg": round(rec["load_1min"], 2)}
            log(f"{name}: murk {key}: {rec['wall_s']:.1f} s wall, {res['murk'][key]['passes']} passes, rmse {e:.4g} relmse {relc:.4g}")
    return res


def table(R):
    pairs = R["meta"]["pairs"]
    L = ["## Time budgets against Mitsuba 3 (issue #11)", "",
         f"Produced by `bench/peers/.venv/bin/python bench/peers/time_budget.py --write` on {R['meta']['date']}: "
         f"{R['meta']['machine']}, 1-minute load average {R['meta']['loadavg_start']:.1f} at the start and "
         f"{R['meta']['loadavg_end']:.1f} at the end, {R['meta']['threads']} threads for both. murk commit "
         f"{R['meta']['murk_commit']}, Mitsuba {R['meta']['mitsuba']} llvm_ad_rgb (volpath, default roulette). "
         "murk runs with `render.time_limit` (= `murk render --time`: wall time including scene load) at the "
         "scene's settings and murk's progressive defaults; Mitsuba's error at each peer time comes from one "
         f"render of about {R['meta']['peer_seconds']:g} s (MSE x time constant for an unbiased renderer). "
         "Both measures have the reference's noise subtracted: RMSE over pixels and channels (as in the peer "
         "tables above) and relMSE, the mean of (a - b)^2 / (b^2 + 0.01) with the reference's per-pixel "
         "variance (its halves' ((A - B) / 2)^2) subtracted, as `murk compare` reports it "
         "(`relmse_noise_corrected`). A ratio below 1 meets the target.", ""]
    L.append("| scene | murk --time | photon: wall s, passes | Mitsuba llvm time | photon RMSE / llvm RMSE "
             "| photon relMSE / llvm relMSE | met: RMSE, relMSE | path at the same --time: RMSE ratio, relMSE ratio |")
    L.append("|---|---:|---|---:|---|---|---|---|")
    for name, r in R["scenes"].items():
        for m, p in pairs:
            ph = r["murk"][f"photon-{m:g}"]
            pa = r["murk"][f"path-{m:g}"]
            tgt = r["llvm_at"][str(p)]
            q = ph["rmse"] / tgt["rmse"]
            qr = ph["relmse_nc"] / tgt["relmse_nc"]
            meas = f" (measured {tgt['measured_rmse']:.4g})" if "measured_rmse" in tgt else ""
            L.append(f"| {name} | {m:g} | {ph['wall']:.1f}, {ph['passes']} | {p:g} s | "
                     f"{ph['rmse']:.4g} / {tgt['rmse']:.4g}{meas} = **{q:.2f}** | "
                     f"{ph['relmse_nc']:.3g} / {tgt['relmse_nc']:.3g} = **{qr:.2f}** | "
                     f"{'yes' if q <= 1 else 'no'}, {'yes' if qr <= 1 else 'no'} | "
                     f"{pa['rmse'] / tgt['rmse']:.2f}, {pa['relmse_nc'] / tgt['relmse_nc']:.2f} |")
    L.append("")
    L.append("References: " + "; ".join(f"{n} {r['reference']['renderer']} {r['reference']['spp']} spp (noise "
                                          f"{r['reference']['noise_rmse']:.2g})" for n, r in R["scenes"].items())
             + ". Mitsuba's longest render per scene: " + "; ".join(
                 f"{n} {r['llvm']['spp']} spp in {r['llvm']['time']:.0f} s, RMSE {r['llvm']['rmse']:.4g}, "
                 f"relMSE {r['llvm']['relmse_nc']:.3g}" for n, r in R["scenes"].items()) + ".")
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"))
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--budgets", default="12:60,60:300", help="murk seconds:Mitsuba seconds pairs")
    ap.add_argument("--peer-seconds", type=float, default=60.0,
                    help="length of the Mitsuba render whose MSE x time gives its RMSE at every peer time")
    ap.add_argument("--measure-peer", action="store_true", help="also render Mitsuba at each peer time")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--write", action="store_true", help="update docs/performance.md")
    ap.add_argument("--report", action="store_true", help="only rebuild the table from out/time_budget.json")
    args = ap.parse_args()
    path = OUT / "time_budget.json"
    if args.report:
        R = json.load(open(path))
    else:
        args.pairs = [tuple(float(x) for x in b.split(":")) for b in args.budgets.split(",")]
        mi = setup_mitsuba()
        murk = Murk(args.murk, args.threads)
        llvm = Mitsuba("llvm_ad_rgb", args.threads)
        OUT.mkdir(parents=True, exist_ok=True)

        def log(msg):
            print(f"{datetime.datetime.now():%H:%M:%S} [load {os.getloadavg()[0]:.2f}] {msg}", flush=True)

        R = {"meta": {"date": f"{datetime.date.today()}", "machine": peers_run.machine(),
                      "murk_commit": peers_run.git_commit(), "mitsuba": mi.__version__, "threads": args.threads,
                      "pairs": args.pairs, "peer_seconds": args.peer_seconds,
                      "loadavg_start": os.getloadavg()[0]}, "scenes": {}}
        t0 = time.time()
        for name in [n for n in args.scenes.split(",") if n]:
            if name not in SCENES:
                peers_run.die(f"unknown scene {name!r}; choose from {', '.join(SCENES)}")
            R["scenes"][name] = bench_scene(name, args, murk, llvm, log)
        R["meta"]["loadavg_end"] = os.getloadavg()[0]
        R["meta"]["seconds"] = time.time() - t0
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(R, indent=1))
        tmp.replace(path)
    print(table(R))
    if args.write:
        write_section(ROOT / "docs" / "performance.md", "timebudget", table(R))


if __name__ == "__main__":
    main()
