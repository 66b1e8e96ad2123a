#!/usr/bin/env python3
"""murk against Blender Cycles (bpy 4.5, CPU) on the three example scenes (issue #13, item 5c).

    bench/peers/.venv/bin/python bench/peers/cycles.py [--murk build/tools/murk] [--scenes cloud,...] [--write]
    bench/peers/.venv/bin/python bench/peers/cycles.py --report [--write]    # from out/cycles.json

Run from the Mitsuba venv (it reuses run.py's machinery: murk's reference,
the error metric, MSE x time = const for unbiased renderers); Cycles itself
runs as a subprocess in bench/peers/.venv-cycles (bench/cycles/murk2cycles.py).
Per scene:
 1. samples per second at equal spp: murk path and Cycles, back to back,
    --runs times; Cycles' time is a re-render with persistent data (its scene
    sync, BVH and grid upload are timed separately: the first 1-spp render).
 2. error: RMSE against the same kind of reference as run.py (`murk
    reference`, its noise subtracted), of one longer render each of murk
    path and Cycles (about --seconds each); time to reach the target RMSE of
    docs/performance.md's Mitsuba table (llvm's error at 60 s) from MSE x
    time = const, as run.py does for the unbiased renderers. Cycles 4.5
    ray-marches heterogeneous volumes (biased, step = voxel size x step
    rate): its points are marked if the error stops falling.
The cloud's Schlick phase has no Cycles equivalent: both render `cloud-hg`
(HG of the same mean cosine, run.py's hg_variant) against a murk reference
of cloud-hg.
"""
import argparse
import datetime
import json
import math
import os
import pathlib
import re
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import run  # noqa: E402
from docsection import write_section  # noqa: E402

ROOT, OUT = run.ROOT, run.OUT
CYCLES_PY = HERE / ".venv-cycles" / "bin" / "python"
M2C = ROOT / "bench" / "cycles" / "murk2cycles.py"
SCENES = {"cloud-hg": "scenes/cloud.json", "cornell-smoke": "scenes/cornell-smoke.json",
          "fog-glass": "scenes/fog-glass.json"}
MITSUBA_ROW = {"cloud-hg": "cloud", "cornell-smoke": "cornell-smoke", "fog-glass": "fog-glass"}


def mitsuba_table():
    """target RMSE, murk path / photon / llvm times from docs/performance.md's peers table."""
    rows = {}
    txt = (ROOT / "docs" / "performance.md").read_text()
    sec = txt[txt.find("### Time to reach the error Mitsuba"):]
    for line in sec.splitlines():
        m = re.match(r"\| (\S+) \| ([0-9.e+-]+) \| (.+?) \| (.+?) \| (.+?) \| ", line)
        if m:
            rows[m.group(1)] = {"target_rmse": float(m.group(2)), "reference": m.group(3), "murk_path": m.group(4),
                                "murk_photon": m.group(5)}
    return rows


def cycles_run(scene, out_pattern, spps, seed, threads, extra=()):
    cmd = [str(CYCLES_PY), str(M2C), str(scene), str(out_pattern), "--spp", ",".join(str(s) for s in spps),
           "--seed", str(seed), "--threads", str(threads), "--warmup", "--npy"] + list(extra)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"murk2cycles failed: {p.stderr[-1500:]} {p.stdout[-1500:]}")
    info, warm, renders = None, None, []
    for line in p.stdout.splitlines():
        if line.startswith("{"):
            d = json.loads(line)
            if "info" in d:
                info = d["info"]
            elif "warmup" in d:
                warm = d["warmup"]
            elif "render" in d:
                r = d["render"]
                r["img"] = np.load(r["out"][:-4] + ".npy")
                renders.append(r)
    return info, warm, renders, time.perf_counter() - t0


def bench(name, args, murk, log, table):
    odir = OUT / "cycles" / name
    odir.mkdir(parents=True, exist_ok=True)
    scene = ROOT / SCENES[name]
    if name == "cloud-hg":
        scene = run.hg_variant(scene, odir / "cloud-hg.json")
    sdesc, W, H = run.scene_info(scene)
    pix = W * H
    res = {"scene": os.path.relpath(scene, ROOT), "resolution": [W, H]}
    path_sets = ["render.integrator=path"]
    # ---- reference (murk path, two halves)
    ref = murk.reference(scene, args.ref_spp[name], OUT / "refs")
    ref_img, ref_var = ref.pop("img"), float(ref["noise_rmse"]) ** 2
    res["reference"] = {"renderer": "murk", **{k: ref[k] for k in ("spp", "noise_rmse", "cached", "seconds")}}
    log(f"{name}: reference murk {ref['spp']} spp, noise rmse {ref['noise_rmse']}")

    def err(img):
        return math.sqrt(max(run.mse(img, ref_img) - ref_var, 1e-30))

    # ---- 1. equal spp
    spp = args.sps_spp
    mp, cy, warms = [], [], []
    for rep in range(args.runs):
        mp.append(murk.render(scene, odir / "sps-path.exr", spp, 10 + rep, path_sets))
        info, warm, rs, wall = cycles_run(scene, odir / "sps-cycles-{i}.exr", [spp], 10 + rep, args.threads)
        cy.append(rs[0])
        warms.append(warm)
        log(f"{name}: {spp} spp murk path {mp[-1]['time']:.2f} s (cpu {mp[-1]['cpu']:.2f}), cycles {rs[0]['time']:.2f} s "
            f"(cpu {rs[0]['cpu']:.2f}; its first 1-spp render incl. sync {warm['time']:.2f} s; process {wall:.1f} s)")
    res["cycles_info"] = info
    res["sps"] = {
        "spp": spp,
        "murk-path": {"median_s": statistics.median(r["time"] for r in mp), "cpu_s": statistics.median(r["cpu"] for r in mp)},
        "cycles": {"median_s": statistics.median(r["time"] for r in cy), "cpu_s": statistics.median(r["cpu"] for r in cy),
                   "first_1spp_s": statistics.median(w["time"] for w in warms)},
        "ratio_murk_over_cycles": statistics.median(a["time"] / b["time"] for a, b in zip(mp, cy)),
        "cpu_ratio_murk_over_cycles": statistics.median(a["cpu"] / b["cpu"] for a, b in zip(mp, cy)),
        "loadavg": [r["loadavg"] for r in mp + cy]}
    for k in ("murk-path", "cycles"):
        res["sps"][k]["samples_per_s"] = pix * spp / res["sps"][k]["median_s"]
    # ---- 2. error from one longer render each (plus the equal-spp ones)
    curves = {"murk-path": [], "cycles": []}
    for r in mp[:1]:
        curves["murk-path"].append({"spp": spp, "time": r["time"], "cpu": r["cpu"], "rmse": err(r["img"])})
    for r in cy[:1]:
        curves["cycles"].append({"spp": spp, "time": r["time"], "cpu": r["cpu"], "rmse": err(r["img"])})
    sp_m = max(spp * 2, int(args.seconds / res["sps"]["murk-path"]["median_s"] * spp))
    sp_c = max(spp * 2, int(args.seconds / res["sps"]["cycles"]["median_s"] * spp))
    r = murk.render(scene, odir / "long-path.exr", sp_m, 500, path_sets)
    curves["murk-path"].append({"spp": sp_m, "time": r["time"], "cpu": r["cpu"], "rmse": err(r["img"])})
    log(f"{name}: murk path {sp_m} spp {r['time']:.1f} s rmse {curves['murk-path'][-1]['rmse']:.4g}")
    _, _, rs, _ = cycles_run(scene, odir / "long-cycles-{i}.exr", [sp_c], 500, args.threads)
    c = rs[0]
    curves["cycles"].append({"spp": sp_c, "time": c["time"], "cpu": c["cpu"], "rmse": err(c["img"]),
                             "mean_over_ref": (c["img"].reshape(-1, 3).mean(0) / ref_img.reshape(-1, 3).mean(0)).tolist()})
    log(f"{name}: cycles {sp_c} spp {c['time']:.1f} s rmse {curves['cycles'][-1]['rmse']:.4g}, mean / reference "
        f"{np.round(curves['cycles'][-1]['mean_over_ref'], 4)}")
    res["curves"] = curves
    row = table.get(MITSUBA_ROW[name])
    res["mitsuba_table"] = row
    return res


def analyse(R):
    for r in R["scenes"].values():
        row = r.get("mitsuba_table")
        target = row["target_rmse"] if row else None
        r["target_rmse"] = target
        r["time_to_target"] = {}
        r["cpu_to_target"] = {}
        for k, pts in r["curves"].items():
            t, how = run.time_to(pts, target, True)
            r["time_to_target"][k] = {"seconds": t, "how": how}
            t, how = run.time_to([{**p, "time": p["cpu"]} for p in pts], target, True)
            r["cpu_to_target"][k] = {"seconds": t, "how": how}
        # error trend: does the Cycles error fall as 1/sqrt(spp)? (a marching bias would flatten it)
        c = sorted(r["curves"]["cycles"], key=lambda p: p["spp"])
        if len(c) >= 2:
            r["cycles_error_slope"] = math.log(c[-1]["rmse"] / c[0]["rmse"]) / math.log(c[-1]["spp"] / c[0]["spp"])
        m = sorted(r["curves"]["murk-path"], key=lambda p: p["spp"])
        if len(m) >= 2:
            r["murk_error_slope"] = math.log(m[-1]["rmse"] / m[0]["rmse"]) / math.log(m[-1]["spp"] / m[0]["spp"])


def report(R):
    meta = R["meta"]
    L = [f"Produced by `bench/peers/.venv/bin/python bench/peers/cycles.py --write` on {meta['date']}: {meta['machine']}, "
         f"1-minute load average {meta['loadavg_start'][0]:.1f} at the start and {meta.get('loadavg_end', [float('nan')])[0]:.1f} "
         "at the end: **the machine was shared with other jobs (load above 2 on 2 cores), so times are noisy; the "
         "ratios come from renders run back to back and the CPU-time ratios are the steadier ones**. "
         f"{meta['threads']} threads for both. murk `{meta['murk_version']}` (commit {meta.get('murk_commit', '?')}), "
         f"Cycles {meta['blender']} (bpy from PyPI), CPU, settings in `docs/checking-against-cycles.md` (no denoising, "
         "no adaptive sampling, no clamping, light tree on, volume step rate 1, bounces max_depth - 1). "
         "Cycles' times are re-renders with persistent data; its scene sync + first 1-spp render is listed apart. "
         "`cloud-hg` is the cloud with HG of the Schlick phase's mean cosine (Cycles has no Schlick phase), so its "
         "reference is a murk reference of cloud-hg. References here: "
         + ", ".join(f"{n} murk {r['reference']['spp']} spp (noise {float(r['reference']['noise_rmse']):.2g})"
                     for n, r in R["scenes"].items()) + "." + (" " + meta["note"] if meta.get("note") else ""), ""]
    L.append("| scene | spp | murk path / Cycles CPU time (wall-time ratio) | murk path samples per CPU-s | "
             "Cycles samples per CPU-s | murk path samples/s (wall) | Cycles samples/s (wall) | "
             "Cycles sync + first 1-spp render s (wall) |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---:|")
    for n, r in R["scenes"].items():
        s = r["sps"]
        pix = r["resolution"][0] * r["resolution"][1] * s["spp"]
        L.append(f"| {n} | {s['spp']} | **{s['cpu_ratio_murk_over_cycles']:.2f}** ({s['ratio_murk_over_cycles']:.2f}) | "
                 f"{pix / s['murk-path']['cpu_s']:.3g} | {pix / s['cycles']['cpu_s']:.3g} | "
                 f"{s['murk-path']['samples_per_s']:.3g} | {s['cycles']['samples_per_s']:.3g} | "
                 f"{s['cycles']['first_1spp_s']:.2f} |")
    L.append("")
    L.append("The load was so high that both renderers got a fraction of a core (CPU time far below 2 x wall "
             "time), so the CPU times are the measure: CPU seconds / 2 is the wall time an idle 2-core machine would "
             "need, if both scale to 2 threads.")
    L.append("")
    L.append("Time to reach the target RMSE of the Mitsuba table above (Mitsuba llvm's error at 60 s, against that "
             "table's reference; for cloud-hg the cloud's target against a cloud-hg reference), from each renderer's "
             "longest render here (rmse² · t / target², as for the unbiased renderers above). murk photon and "
             "Mitsuba llvm from the table above (an earlier run, not measured again here).")
    L.append("")
    L.append("| scene | target RMSE | Cycles, CPU s / 2 (wall s) | murk path, CPU s / 2 (wall s), this run | "
             "murk path (table above) | murk photon (table above) | "
             "Mitsuba llvm | Cycles: spp, RMSE, mean / reference (R, G, B) | error slope vs spp: Cycles, murk path |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---|---|")
    half = lambda v: {**v, "seconds": v["seconds"] / 2 if v.get("seconds") else v.get("seconds")}
    for n, r in R["scenes"].items():
        tt, ct, row = r["time_to_target"], r["cpu_to_target"], r.get("mitsuba_table") or {}
        c = max(r["curves"]["cycles"], key=lambda p: p["spp"])
        L.append(f"| {n} | {r['target_rmse']:.4g} | {run.fmt_t(half(ct['cycles']))} ({run.fmt_t(tt['cycles'])}) | "
                 f"{run.fmt_t(half(ct['murk-path']))} ({run.fmt_t(tt['murk-path'])}) | "
                 f"{row.get('murk_path', '–')} | {row.get('murk_photon', '–')} | 60 s | {c['spp']}, {c['rmse']:.4g}, "
                 f"{', '.join(f'{x:.3f}' for x in c['mean_over_ref'])} | {r.get('cycles_error_slope', float('nan')):.2f}, "
                 f"{r.get('murk_error_slope', float('nan')):.2f} |")
    L.append("")
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"))
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--sps-spp", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=30.0, help="length of the longer render of each")
    ap.add_argument("--ref-spp", default="cloud-hg=256,cornell-smoke=256,fog-glass=1024",
                    help="murk reference spp per scene (run.py uses 1024, 512 and a Mitsuba 4096)")
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args()
    rp = OUT / "cycles.json"
    if args.report:
        R = json.load(open(rp))
        analyse(R)
        print(report(R))
        if args.write:
            write_section(ROOT / "docs" / "performance.md", "cycles", "## Against Blender Cycles\n\n" + report(R))
        return
    args.ref_spp = {k: int(v) for k, v in (x.split("=") for x in args.ref_spp.split(","))}
    if not CYCLES_PY.exists():
        run.die(f"{CYCLES_PY} missing; run bench/peers/install.sh")
    murk = run.Murk(args.murk, args.threads)
    for g in ("cloud", "fireball"):
        if not (ROOT / "scenes" / "generated" / f"{g}.vdb").exists():
            murk.run([f"gen-{g}", str(ROOT / "scenes" / "generated" / f"{g}.vdb")])
    OUT.mkdir(parents=True, exist_ok=True)
    logf = open(OUT / "cycles-log.txt", "a")

    def log(msg):
        line = f"{datetime.datetime.now():%H:%M:%S} [load {run.loadavg()}] {msg}"
        print(line, flush=True)
        logf.write(line + "\n")
        logf.flush()

    blender = subprocess.run([str(CYCLES_PY), "-c", "import bpy; print(bpy.app.version_string)"], capture_output=True,
                             text=True).stdout.strip().splitlines()[-1]
    R = json.load(open(rp)) if rp.exists() else {"scenes": {}}
    R["meta"] = {"machine": run.machine(), "date": f"{datetime.date.today()}", "murk_version": murk.version,
                 "murk_commit": run.git_commit(), "blender": blender, "threads": args.threads,
                 "loadavg_start": list(os.getloadavg())}
    table = mitsuba_table()
    for name in args.scenes.split(","):
        R["scenes"][name] = bench(name, args, murk, log, table)
        json.dump(R, open(rp, "w"), indent=1, default=float)
    R["meta"]["loadavg_end"] = list(os.getloadavg())
    analyse(R)
    json.dump(R, open(rp, "w"), indent=1, default=float)
    print(report(R))
    if args.write:
        write_section(ROOT / "docs" / "performance.md", "cycles", "## Against Blender Cycles\n\n" + report(R))


if __name__ == "__main__":
    main()
