#!/usr/bin/env python3
"""How murk's time and memory grow (issue #6 item 4), on the default cloud.

    python3 bench/peers/scaling.py [--murk build/tools/murk] [--runs 3] [--quick] [--write]

Four sweeps, each interleaved over its configurations (`--runs` rounds,
photon sweep 1, threads `--runs` + 1; medians reported):
  image size   path, 4 spp, 160x120 / 320x240 / 640x480
  photons      photon integrator, 1 spp at 160x120, volume photons 100k..6.4M
  grid         path, 4 spp, 320x240, the cloud at 1x / 2x / 4x voxel resolution
               (`murk gen-cloud --resolution 160 / 320 / 640`, same world size)
  threads      path 16 spp and photon (400k, 1 spp, 160x120) on 1 and 2 threads
Peak memory is the peak resident set of that one murk process (os.wait4).
With --write, the tables replace the section between <!-- scaling:begin -->
and <!-- scaling:end --> in docs/performance.md.
"""
import argparse
import datetime
import json
import os
import pathlib
import re
import statistics
import subprocess
import time

from docsection import write_section
from murkpkg import runs_for

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "bench" / "peers" / "out" / "scaling"
CLOUD = ROOT / "scenes" / "cloud.json"


def machine(runs):
    m = runs.machine_info()
    return f"{m['cpu']}, {m['cores']} logical cores"


def run_murk(runs, cfg):
    """One murk process (murk.runs.render): its timings and memory statistics from the EXR header, its own
    peak RSS and CPU time (os.wait4)."""
    out, spp, threads, sets = cfg
    rec = runs.render(CLOUD, out, runs.set_args({"render.spp": spp}) + list(sets), threads=threads)

    def mib(key):
        v = rec.get("stat:" + key)
        return v / 2 ** 20 if isinstance(v, (int, float)) else None

    return {"wall": rec["wall_s"], "maxrss_mib": rec["peak_rss_mb"], "cpu": rec["cpu_s"],
            "loadavg": round(rec["load_1min"], 2), "load": rec["stat:load_seconds"],
            "preprocess": rec["stat:preprocess_seconds"], "render": rec["stat:render_seconds"],
            "media_mib": mib("media_memory_bytes"), "photon_mib": mib("photons.memory_bytes"),
            "volume_stored": rec.get("stat:photons.volume.stored")}


def sweep(murk, configs, runs, log):
    """configs: [(label, [murk args])]; interleaved rounds; medians per label."""
    res = {label: [] for label, _ in configs}
    for _round in range(runs):
        for label, a in configs:
            res[label].append(run_murk(murk, a))
            r = res[label][-1]
            log(f"{label}: wall {r['wall']:.2f} s, load {r['load']:.2f}, pre {r['preprocess']:.2f}, "
                f"render {r['render']:.2f} s, rss {r['maxrss_mib']:.0f} MiB")
    out = []
    for label, _ in configs:
        rs = res[label]
        med = {k: statistics.median(r[k] for r in rs) for k in ("wall", "load", "preprocess", "render", "maxrss_mib", "cpu")}
        for k in ("media_mib", "photon_mib", "volume_stored"):
            med[k] = rs[0][k]
        med["loadavg"] = [r["loadavg"] for r in rs]
        med["render_min"], med["render_max"] = min(r["render"] for r in rs), max(r["render"] for r in rs)
        out.append({"label": label, **med})
    return out


def render_args(out, spp, threads, sets):
    return (out, spp, threads, sets)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"))
    ap.add_argument("--runs", type=int, default=2, help="rounds per sweep (photons: 1; threads: one more)")
    ap.add_argument("--quick", action="store_true", help="1 run, no 4x grid, fewer photons")
    ap.add_argument("--sweeps", default="image,photons,grid,threads",
                    help="run only these sweeps; the others are kept from out/scaling/results.json")
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--report", action="store_true", help="only rebuild the docs from out/scaling/results.json")
    a = ap.parse_args()
    res_path = OUT / "results.json"
    if a.report:
        R = json.load(open(res_path))
        print(report(R))
        if a.write:
            write_docs(R)
        return
    a.runs_mod = runs_for(a.murk)
    OUT.mkdir(parents=True, exist_ok=True)
    runs = 1 if a.quick else a.runs
    logf = open(OUT / "log.txt", "a")

    def log(msg):
        line = f"{datetime.datetime.now():%H:%M:%S} [load {os.getloadavg()[0]:.2f}] {msg}"
        print(line, flush=True)
        logf.write(line + "\n")

    path = ["render.integrator=path"]
    img = OUT / "img.exr"
    todo = set(a.sweeps.split(","))
    R = json.load(open(res_path)) if todo != {"image", "photons", "grid", "threads"} and res_path.exists() else {}
    R["meta"] = {"machine": machine(a.runs_mod), "date": f"{datetime.date.today()}", "murk": os.path.relpath(a.murk, ROOT),
                 "runs": runs, "loadavg_start": list(os.getloadavg())}
    sizes = [(160, 120), (320, 240), (640, 480)]
    if "image" in todo:
        sweep_image(a, R, sizes, path, img, runs, log)
    if "photons" in todo:
        sweep_photons(a, R, img, runs, log)
    if "grid" in todo:
        sweep_grid(a, R, path, img, runs, log)
    if "threads" in todo:
        sweep_threads(a, R, path, img, runs, log)
    R["meta"]["loadavg_end"] = list(os.getloadavg())
    json.dump(R, open(res_path, "w"), indent=1)
    print(report(R))
    if a.write:
        write_docs(R)


def sweep_image(a, R, sizes, path, img, runs, log):
    R["image"] = sweep(a.runs_mod, [(f"{w}x{h}", render_args(img, 4, 2, path + [f"camera.resolution=[{w},{h}]"]))
                                for w, h in sizes], runs, log)
    for row, (w, h) in zip(R["image"], sizes):
        row["pixels"] = w * h


def sweep_photons(a, R, img, runs, log):
    photons = [100000, 400000, 1600000] + ([] if a.quick else [6400000])
    R["photons"] = sweep(a.runs_mod, [(f"{n // 1000}k", render_args(img, 1, 2, [
        "render.integrator=photon", "camera.resolution=[160,120]", f"render.photons.volume={n}"])) for n in photons],
        1, log)


def sweep_grid(a, R, path, img, runs, log):
    grids = [1, 2] + ([] if a.quick else [4])
    cfgs = []
    for g in grids:
        vdb = ROOT / "scenes" / "generated" / "cloud.vdb" if g == 1 else OUT / f"cloud-{160 * g}.vdb"
        if not vdb.exists():
            t0 = time.perf_counter()
            subprocess.run([a.murk, "gen-cloud", str(vdb), "--resolution", str(160 * g)], check=True)
            log(f"gen-cloud --resolution {160 * g}: {time.perf_counter() - t0:.1f} s")
        cfgs.append((f"{g}x ({160 * g}^3 box)", render_args(img, 4, 2, path + [f"media.0.file={json.dumps(str(vdb))}"])))
    R["grid"] = sweep(a.runs_mod, cfgs, runs, log)
    for row, g in zip(R["grid"], grids):
        vdb = ROOT / "scenes" / "generated" / "cloud.vdb" if g == 1 else OUT / f"cloud-{160 * g}.vdb"
        info = subprocess.run([a.murk, "info", str(vdb)], capture_output=True, text=True).stdout
        m = re.search(r"active voxels\s+(\d+)", info)
        row["active_voxels"] = int(m.group(1)) if m else None
        row["file_mib"] = vdb.stat().st_size / 2 ** 20


def sweep_threads(a, R, path, img, runs, log):
    R["threads"] = sweep(a.runs_mod, [(f"path 16 spp, {t} thread{'s' if t > 1 else ''}", render_args(img, 16, t, path))
                                  for t in (1, 2)] +
                         [(f"photon 400k 1 spp 160x120, {t} thread{'s' if t > 1 else ''}", render_args(
                             img, 1, t, ["render.integrator=photon", "camera.resolution=[160,120]"])) for t in (1, 2)],
                         runs + 1, log)


def report(R):
    m = R["meta"]
    L = [f"Produced by `python3 bench/peers/scaling.py --write` on {m['date']}: {m['machine']} (shared with other "
         f"jobs: the load average during each sweep is given), murk `{m['murk']}`, median of "
         f"{m['runs']} interleaved runs (photon sweep: 1; threads: {m['runs'] + 1}). Times in seconds; `load` = VDB read + majorant + Embree; peak RSS of the murk "
         "process.", ""]

    def table(title, note, rows, cols):
        la = [x for r in rows for x in r["loadavg"]]
        L.append(f"**{title}** ({note}; load average {min(la):.1f} to {max(la):.1f})")
        L.append("")
        L.append("| " + " | ".join(c[0] for c in cols) + " |")
        L.append("|" + "|".join("---" if i == 0 else "---:" for i in range(len(cols))) + "|")
        for r in rows:
            L.append("| " + " | ".join(c[1](r) for c in cols) + " |")
        L.append("")

    base = R["image"][0]
    table("Image size", "path, 4 spp, 2 threads", R["image"], [
        ("image", lambda r: r["label"]), ("render s", lambda r: f"{r['render']:.2f}"),
        ("render / smallest", lambda r: f"{r['render'] / base['render']:.2f}"),
        ("pixels / smallest", lambda r: f"{r['pixels'] / base['pixels']:.0f}"),
        ("peak RSS MiB", lambda r: f"{r['maxrss_mib']:.0f}")])
    base = R["photons"][0]
    table("Volume photons", "photon integrator, 1 spp, 160x120, 2 threads", R["photons"], [
        ("photons", lambda r: r["label"]), ("preprocess s (trace + build)", lambda r: f"{r['preprocess']:.2f}"),
        ("render s", lambda r: f"{r['render']:.2f}"), ("photon maps MiB", lambda r: f"{r['photon_mib']:.0f}" if r["photon_mib"] else "–"),
        ("peak RSS MiB", lambda r: f"{r['maxrss_mib']:.0f}")])
    base = R["grid"][0]
    table("Grid resolution", "path, 4 spp, 320x240, 2 threads; the same cloud sampled finer", R["grid"], [
        ("grid", lambda r: r["label"]), ("active voxels", lambda r: f"{r['active_voxels'] / 1e6:.1f} M"),
        ("file MiB", lambda r: f"{r['file_mib']:.0f}"), ("load s", lambda r: f"{r['load']:.2f}"),
        ("render s", lambda r: f"{r['render']:.2f}"), ("render / 1x", lambda r: f"{r['render'] / base['render']:.2f}"),
        ("media MiB", lambda r: f"{r['media_mib']:.0f}" if r["media_mib"] is not None else "–"),
        ("peak RSS MiB", lambda r: f"{r['maxrss_mib']:.0f}")])
    th = R["threads"]
    table("Threads", "the default cloud at 320x240 unless stated", th, [
        ("configuration", lambda r: r["label"]), ("preprocess s", lambda r: f"{r['preprocess']:.2f}"),
        ("render s [min, max]", lambda r: f"{r['render']:.2f} [{r['render_min']:.2f}, {r['render_max']:.2f}]"),
        ("CPU s", lambda r: f"{r['cpu']:.2f}"), ("peak RSS MiB", lambda r: f"{r['maxrss_mib']:.0f}")])
    sp = [th[0]["render"] / th[1]["render"], th[2]["render"] / th[3]["render"]]
    L.append(f"Speed-up from 1 to 2 threads: path {sp[0]:.2f}x, photon render {sp[1]:.2f}x (2 hardware threads, "
             "shared with other jobs).")
    return "\n".join(L)


def write_docs(R):
    doc = ROOT / "docs" / "performance.md"
    write_section(doc, "scaling", "## Scaling\n\n" + report(R))
    print(f"wrote {doc}")


if __name__ == "__main__":
    main()
