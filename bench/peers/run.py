#!/usr/bin/env python3
"""murk against the renderers a user would pick instead (issue #6).

    bench/peers/.venv/bin/python bench/peers/run.py [--murk build/tools/murk] [--quick] [--write]
    bench/peers/.venv/bin/python bench/peers/run.py --report     # tables/chart from out/results.json

Peers: Mitsuba 3.9.1 `llvm_ad_rgb` and `scalar_rgb` (volpath; scenes converted
by bench/mitsuba/murk2mitsuba.py, which refuses what it cannot convert
faithfully) and OpenVDB's `vdb_render` (single scattering from one
directional light, no surfaces: only on the cloud, against a murk scene
restricted to that model). Install them with bench/peers/install.sh.

For each scene (scenes/cloud.json, cornell-smoke.json, fog-glass.json):
 1. samples per second at equal spp: murk path, Mitsuba llvm, Mitsuba
    scalar, interleaved, median of --runs; Mitsuba's scene load and its
    first render (JIT compile for llvm) are timed separately. murk's time
    to first pixel (load = VDB read + majorant + Embree; preprocess = photon
    maps) against its render time.
 2. error against time: a converged reference (`murk reference`, path
    tracer, two halves, or the same with Mitsuba llvm for fog-glass; its
    own noise is subtracted from every MSE), then
    ladders of renders at budget x 1/64, 1/16, 1/4, 1 (predicted from step
    1) for each renderer, interleaved level by level, and murk's photon
    integrator at growing photon counts and spp. From the curves (log-log
    interpolation, or MSE x time = const for the unbiased ones): the time
    each needs to reach the RMSE Mitsuba llvm reaches in --budget seconds.
 3. vdb_render on the cloud (single-scattering model) against murk path
    with max_depth 1 and murk's marcher on the same restricted scene.
Times are render times (murk: photon preprocess + render; Mitsuba:
mi.render, steady state), all on --threads (2) threads. Results go to
bench/peers/out/results.json; --write puts tables and a chart into
docs/performance.md (between <!-- peers:begin --> and <!-- peers:end -->).
"""
import argparse
import datetime
import hashlib
import json
import math
import os
import pathlib
import re
import resource
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

from docsection import write_section
from murkpkg import runs_for

ROOT = pathlib.Path(__file__).resolve().parents[2]
HERE = ROOT / "bench" / "peers"
OUT = HERE / "out"
sys.path.insert(0, str(ROOT / "bench" / "mitsuba"))
SCENES = {"cloud": "scenes/cloud.json", "cornell-smoke": "scenes/cornell-smoke.json",
          "fog-glass": "scenes/fog-glass.json"}
# Reference per scene: renderer and spp. fog-glass: murk's path tracer has
# ~3x Mitsuba's per-sample variance there (caustics through the glass), so a
# Mitsuba reference of equal noise is cheaper.
# Its noise is subtracted, which is exact in expectation and accurate to ~1 %
# for smooth images; fireflies (fog-glass) need a reference much better
# than the renders it judges.
REFS = {"cloud": ("murk", 1024), "cornell-smoke": ("murk", 512), "fog-glass": ("llvm", 4096),
        "cloud-ss": ("murk", 512)}
SPS_SPP = 16        # equal-spp comparison at most this spp ...
SPS_SECONDS = 12    # ... and at most about this long for the slowest renderer
LEVELS = [1 / 64, 1 / 16, 1 / 4, 1]
# Photon ladder per level: (multiple of murk's default photon budgets, spp).
# Photons and spp both: the cloud's error floor is the maps' noise (more
# photons), the Cornell room's and the fog's the light's edge (more spp).
PHOTON_LADDER = [[(0.5, 1)], [(1, 4)], [(2, 4), (1, 16)], [(4, 4), (4, 16), (16, 16)]]
# The photon integrator's camera pass with adaptive sampling up to this
# multiple of the ladder's spp (render.adaptive; a murk extension).
PHOTON_ADAPTIVE = 16
PHOTON_MAPS = {"volume": 200000, "indirect": 100000, "caustic": 100000, "volume_caustic": 100000}  # murk's defaults
# vdb_render ladder: (primary step, shadow step) in voxels, supersampling factor.
VDB_LADDER = [(2, 6, 1), (1, 3, 1), (0.5, 1.5, 1), (0.5, 1.5, 2), (0.25, 0.75, 1)]
NAMES = {"murk-path": "murk path", "murk-photon": "murk photon (adaptive sampling)", "murk-march": "murk marcher (0 photons)", "llvm": "Mitsuba llvm_ad_rgb",
         "scalar": "Mitsuba scalar_rgb", "vdb_render": "vdb_render"}


def die(msg):
    sys.exit(f"run.py: {msg}")


def setup_mitsuba():
    from drjit_llvm import libllvm_path
    llvm = libllvm_path(19)
    if not llvm:
        die("libLLVM 19 not found (ldconfig -p, llvm-config-19, DRJIT_LIBLLVM_PATH); run bench/peers/install.sh "
            "(or set DRJIT_LIBLLVM_PATH)")
    os.environ["DRJIT_LIBLLVM_PATH"] = llvm
    try:
        import mitsuba as mi
    except ImportError:
        die("mitsuba is not importable; run bench/peers/install.sh and use bench/peers/.venv/bin/python")
    if mi.__version__ != "3.9.1":
        print(f"warning: mitsuba {mi.__version__}, the benchmark was written for 3.9.1", file=sys.stderr)
    mi.set_variant("scalar_rgb")
    return mi


def machine():
    m = RUNS.machine_info() if RUNS else {"cpu": "unknown CPU", "cores": os.cpu_count()}
    return f"{m['cpu']}, {m['cores']} logical cores"


def loadavg():
    return round(os.getloadavg()[0], 2)


def read_exr(path):
    import mitsuba as mi
    return np.array(mi.Bitmap(str(path)), dtype=np.float64)[..., :3]


def read_exr_noise(path):
    """The "noise" layer of a murk reference ((A - B) / 2 of its halves per pixel), or None."""
    import mitsuba as mi
    layers = dict(mi.Bitmap(str(path)).split())
    return np.array(layers["noise"], dtype=np.float64)[..., :3] if "noise" in layers else None


def mse(img, ref):
    return float(np.mean((img - ref) ** 2))


RUNS = None  # murk.runs, once a Murk is made (murkpkg.runs_for)


class Murk:
    def __init__(self, binary, threads):
        global RUNS
        self.runs = RUNS = runs_for(binary)
        self.bin = os.environ["MURK_BIN"]
        self.threads = threads
        self.version = self.runs.machine_info()["murk"]

    def run(self, args):
        """Runs murk; returns (stdout, stderr, wall seconds)."""
        t0 = time.perf_counter()
        p = subprocess.Popen([self.bin] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out, err = p.communicate()
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            raise RuntimeError(f"murk {' '.join(args)} failed (exit {p.returncode}): {err.strip()[-600:]}")
        return out, err, wall

    def render(self, scene, out, spp, seed, sets=()):
        """murk.runs.render: times from the EXR header's statistics, CPU time of that one process."""
        rec = self.runs.render(scene, out, self.runs.set_args({"render.spp": spp, "render.seed": seed}) + list(sets),
                               threads=self.threads)
        load, pre, ren = (float(rec[f"stat:{k}_seconds"]) for k in ("load", "preprocess", "render"))
        return {"time": pre + ren, "wall": rec["wall_s"], "load": load, "preprocess": pre, "render": ren,
                "cpu": rec["cpu_s"], "loadavg": round(rec["load_1min"], 2), "img": read_exr(out)}

    def reference(self, scene, spp, cache):
        """murk.runs.reference (murk.reference, in this process; cached in `cache`)."""
        info = self.runs.reference(scene, [], spp=spp, threads=self.threads, output="", cache=str(cache))
        info["seconds"] = info["wall_s"]
        info["img"] = read_exr(info["reference"])
        info["noise_px"] = read_exr_noise(info["reference"])
        return info


# Mitsuba's own default roulette (from depth 5, survival capped at 0.95), as a
# user would run it and like murk's roulette. (murk2mitsuba switches roulette
# off above albedo 0.9 for the equal-spp checks, where the cap's heavy tail
# matters; without roulette every path in the closed Cornell room runs to max_depth.)
MITSUBA_RR_DEPTH = 5


class Mitsuba:
    def __init__(self, variant, threads):
        import mitsuba as mi
        import drjit as dr
        self.mi, self.dr, self.variant, self.threads = mi, dr, variant, threads

    def load(self, scene):
        import murk2mitsuba
        self.mi.set_variant(self.variant)
        self.dr.set_thread_count(self.threads)
        t0 = time.perf_counter()
        passes = [(ch, self.mi.load_dict(d)) for ch, d in murk2mitsuba.passes(str(scene), rr_depth=MITSUBA_RR_DEPTH)]
        return passes, time.perf_counter() - t0

    def render(self, passes, spp, seed):
        mi = self.mi
        mi.set_variant(self.variant)
        self.dr.set_thread_count(self.threads)
        film = passes[0][1].sensors()[0].film().crop_size()
        # llvm renders spp x pixels lanes at once: cap a launch at 4M lanes
        chunk = max(1, (1 << 22) // int(film[0] * film[1])) if self.variant.startswith("llvm") else spp
        img = None
        r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
        for chans, sc in passes:
            acc, done, k = 0.0, 0, 0
            while done < spp:
                n = min(chunk, spp - done)
                acc = acc + n * np.array(mi.render(sc, seed=seed * 1009 + k, spp=n), dtype=np.float64)[..., :3]
                done, k = done + n, k + 1
            if img is None:
                img = np.zeros_like(acc)
            img[..., chans] = acc[..., chans] / spp
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        t = time.perf_counter() - t0
        return {"time": t, "wall": t, "cpu": r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime,
                "loadavg": loadavg(), "img": img}


def scene_info(path):
    s = json.load(open(path))
    w, h = s["camera"].get("resolution", [640, 480])
    return s, int(w), int(h)


UNBIASED = {"murk-path", "llvm", "scalar"}


def time_to(pts, target, unbiased):
    """Time a renderer needs to reach RMSE `target`, from its (time, rmse)
    points. Unbiased Monte Carlo has MSE x time constant, so its longest
    render (the least affected by load swings and fixed costs) gives
    t (rmse / target)^2 ('fit'). Biased (photon, marcher): the lower envelope
    of the points, log-log interpolation ('interp'), or along its last slope
    for at most 3x its longest time ('extrap'). Returns (seconds or None, how)."""
    pts = sorted(((p["time"], p["rmse"]) for p in pts if p["rmse"] > 0))
    if not pts or target is None:
        return None, "none"
    if unbiased:
        t, e = max(pts)
        return t * (e / target) ** 2, "fit"
    env = []
    for t, e in pts:
        if not env or e < env[-1][1]:
            env.append((t, e))
    if env[0][1] <= target:
        return env[0][0], "at most"
    for (t0, e0), (t1, e1) in zip(env, env[1:]):
        if e1 <= target:
            f = math.log(e0 / target) / math.log(e0 / e1)
            return math.exp(math.log(t0) + f * math.log(t1 / t0)), "interp"
    if len(env) >= 2:
        (t0, e0), (t1, e1) = env[-2], env[-1]
        slope = math.log(e1 / e0) / math.log(t1 / t0)   # d log e / d log t
        t = t1 * (target / e1) ** (1 / slope) if slope < -0.25 else math.inf
        if t <= 3 * t1:
            return t, "extrap"
    return None, "none"


def llvm_target(llvm_pts, budget):
    """RMSE Mitsuba llvm reaches in `budget` seconds, from its longest render (MSE x time constant)."""
    p = max(llvm_pts, key=lambda p: p["time"])
    return p["rmse"] * math.sqrt(p["time"] / budget)


def analyse(R):
    """Targets and times to reach them, from the curves (also in --report mode)."""
    B = R["meta"]["budget"]
    for r in R["scenes"].values():
        r["target_rmse"] = llvm_target(r["curves"]["llvm"], B)
        r["time_to_target"] = {k: dict(zip(("seconds", "how"), time_to(pts, r["target_rmse"], k in UNBIASED)))
                               for k, pts in r["curves"].items()}
        # unbiased: the time ratio to any error is (MSE x time) / (MSE x time); also in CPU time, which the
        # other jobs on the machine disturb less than wall time
        eff = {k: max(r["curves"][k], key=lambda p: p["time"]) for k in UNBIASED}
        r["path_over_llvm_cpu"] = (eff["murk-path"]["rmse"] ** 2 * eff["murk-path"]["cpu"]) / (
            eff["llvm"]["rmse"] ** 2 * eff["llvm"]["cpu"])
        # cost per sample in the longest renders (large spp, fixed costs amortised), wall and CPU
        r["per_sample_long"] = {k: {w: (eff["murk-path"][w] / eff["murk-path"]["spp"]) / (eff[k][w] / eff[k]["spp"])
                                    for w in ("time", "cpu")} for k in ("llvm", "scalar")}
    v = R.get("vdb")
    if v:
        v["vdb_default"] = next(p for p in v["curves"]["vdb_render"]
                                if (p["step"], p["shadow_step"], p["supersample"]) == (1, 3, 1))
        v["vdb_best_rmse"] = min(p["rmse"] for p in v["curves"]["vdb_render"])
        for k in ("murk-path", "murk-march"):
            for what, e in (("default", v["vdb_default"]["rmse"]), ("best", v["vdb_best_rmse"])):
                v[f"{k}_to_vdb_{what}"] = dict(zip(("seconds", "how"), time_to(v["curves"][k], e, k in UNBIASED)))


def mitsuba_reference(scene, spp, peer):
    """Two independent halves of spp/2 with a Mitsuba variant, cached by scene
    file, spp and variant; noise_rmse and the per-pixel noise_px ((A - B) / 2)
    as murk reference computes them."""
    import mitsuba as mi
    key = hashlib.sha256(pathlib.Path(scene).read_bytes() + f"{spp} {peer.variant} {mi.__version__} rr{MITSUBA_RR_DEPTH}".encode())
    cache = OUT / "refs" / f"mitsuba-{pathlib.Path(scene).stem}-{key.hexdigest()[:16]}.npz"
    t0 = time.perf_counter()
    z = np.load(cache) if cache.exists() else None
    if z is not None and "noise_px" in z.files:  # entries without noise_px are rendered again
        img, noise, noise_px, hit = z["img"], float(z["noise"]), z["noise_px"], True
    else:
        passes, _ = peer.load(scene)
        a, b = (peer.render(passes, spp // 2, seed)["img"] for seed in (777, 778))
        img, noise_px, hit = (a + b) / 2, (a - b) / 2, False
        noise = float(np.sqrt(np.mean(noise_px ** 2)))
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(cache, img=img, noise=noise, noise_px=noise_px)
    return {"spp": spp, "noise_rmse": noise, "cached": hit, "seconds": time.perf_counter() - t0, "img": img,
            "noise_px": noise_px}


def hg_variant(scene, out):
    """The scene with each Schlick phase replaced by HG of the same mean cosine
    (timing only: Mitsuba has no built-in Schlick, and its Python plugin runs
    through the interpreter per call under scalar_rgb)."""
    s = json.load(open(scene))
    for m in s.get("media", []):
        ph = m.get("phase", {})
        if ph.get("type") == "schlick":
            k, c = ph["k"], np.linspace(-1, 1, 200001)
            p = (1 - k * k) / (2 * (1 - k * c) ** 2)              # pdf of cos t
            m["phase"] = {"type": "hg", "g": round(float(np.trapz(c * p, c)), 4)}
        if "file" in m:
            m["file"] = str((pathlib.Path(scene).parent / m["file"]).resolve())
    json.dump(s, open(out, "w"), indent=1)
    return out


def bench_scene(name, scene, args, murk, peers, log, sps_only=False):
    sdesc, W, H = scene_info(scene)
    pix = W * H
    odir = OUT / name
    odir.mkdir(parents=True, exist_ok=True)
    res = {"scene": os.path.relpath(scene, ROOT), "resolution": [W, H]}
    path_sets = ["render.integrator=path"]
    photon_sets = ["render.integrator=photon"]

    # ---- Mitsuba scene load (conversion + load_dict), first render (JIT)
    loaded = {}
    for k, m in peers.items():
        passes, t_load = m.load(scene)
        first = m.render(passes, 1, 99)
        loaded[k] = passes
        res[f"{k}_load_s"] = t_load
        res[f"{k}_first_render_1spp_s"] = first["time"]
        res[f"{k}_passes"] = len(passes)
        log(f"{name}: {k} load {t_load:.2f} s, first 1-spp render {first['time']:.2f} s, {len(passes)} pass(es)")

    # ---- 1. samples/s at equal spp, interleaved
    slowest = max(res[f"{k}_first_render_1spp_s"] for k in peers)
    spp = int(min(args.sps_spp, max(1, 2 ** math.floor(math.log2(max(args.sps_seconds / slowest, 1))))))
    runs = {k: [] for k in ["murk-path"] + list(peers)}
    for rep in range(args.runs):
        runs["murk-path"].append(murk.render(scene, odir / "sps.exr", spp, 10 + rep, path_sets))
        for k, m in peers.items():
            runs[k].append(m.render(loaded[k], spp, 10 + rep))
    sps = {}
    for k, rs in runs.items():
        t = statistics.median(r["time"] for r in rs)
        sps[k] = {"spp": spp, "median_s": t, "min_s": min(r["time"] for r in rs), "max_s": max(r["time"] for r in rs),
                  "cpu_s": statistics.median(r["cpu"] for r in rs), "samples_per_s": pix * spp / t,
                  "loadavg": [r["loadavg"] for r in rs]}
    for k in peers:   # per-repetition ratios (runs adjacent in time): robust to load drift
        sps[k]["ratio_murk_over_peer"] = statistics.median(
            a["time"] / b["time"] for a, b in zip(runs["murk-path"], runs[k]))
        sps[k]["cpu_ratio_murk_over_peer"] = statistics.median(
            a["cpu"] / b["cpu"] for a, b in zip(runs["murk-path"], runs[k]))
    res["sps"] = sps
    log(f"{name}: samples/s at {spp} spp " + ", ".join(f"{k} {v['samples_per_s']:.3g}" for k, v in sps.items()))
    if sps_only:
        return res

    # ---- time to first pixel, path at the scene's spp but at least 16 (photon: from its ladder below)
    spp0 = max(16, int(sdesc.get("render", {}).get("spp", 16)))
    r = murk.render(scene, odir / "ttfp-path.exr", spp0, 5, path_sets)
    res["first_pixel"] = {"path": {"spp": spp0, **{kk: r[kk] for kk in ("load", "preprocess", "render", "wall")}}}

    # ---- 2. reference
    who, rspp = args.refs[name]
    ref = murk.reference(scene, rspp, OUT / "refs") if who == "murk" else mitsuba_reference(scene, rspp, peers[who])
    ref_img, ref_var = ref.pop("img"), float(ref["noise_rmse"]) ** 2
    res["reference"] = {"renderer": who, **{k: ref[k] for k in ("spp", "noise_rmse", "cached", "seconds")}}
    log(f"{name}: reference {who} {ref['spp']} spp, noise rmse {ref['noise_rmse']}, "
        + ("cached" if ref["cached"] else f"{ref['seconds']:.0f} s"))

    def err(img):
        return math.sqrt(max(mse(img, ref_img) - ref_var, 1e-30))

    def relmse(img):   # as `murk compare`; not corrected for the reference's noise
        return float(np.mean((img - ref_img) ** 2 / (ref_img ** 2 + 0.01)))

    # ---- ladders, level by level, interleaved; llvm first, since its curve sets the target
    curves = {k: [] for k in ["llvm", "scalar", "murk-path", "murk-photon"]}
    target = None
    for li, frac in enumerate(LEVELS):
        last = li == len(LEVELS) - 1
        for k, pts in curves.items():
            if last and k != "llvm" and pts and min(p["rmse"] for p in pts) <= target:
                continue                          # already below the target: no costlier point needed
            if k == "murk-photon":
                for f, s in PHOTON_LADDER[li]:
                    if pts:                       # camera pass ~ spp, photon tracing ~ photons
                        q = pts[-1]
                        pred = (q["time"] - q["preprocess"]) * s / q["spp"] + q["preprocess"] * f / q["f"]
                        if pred > 1.5 * args.budget or min(p["rmse"] for p in pts) <= (target or 0):
                            continue
                    sets = photon_sets + [f"render.photons.{mp}={int(n * f)}" for mp, n in PHOTON_MAPS.items()]
                    sets.append(f"render.adaptive.max_spp={PHOTON_ADAPTIVE * s}")
                    r = murk.render(scene, odir / f"photon-{len(pts)}.exr", s, 1000 + len(pts), sets)
                    img = r.pop("img")
                    r.update(f=f, spp=s, rmse=err(img), relmse=relmse(img))
                    pts.append(r)
                    log(f"{name}: {k:11s} photons x{f:g} spp {s:4d} {r['time']:7.2f} s rmse {r['rmse']:.4g}")
                continue
            s = max(1, round(sps[k]["samples_per_s"] * args.budget * frac / pix))
            if pts and s <= pts[-1]["spp"]:
                s = 2 * pts[-1]["spp"]
            if k == "murk-path":
                r = murk.render(scene, odir / f"path-{li}.exr", s, 1000 + li, path_sets)
            else:
                r = peers[k].render(loaded[k], s, 1000 + li)
            img = r.pop("img")
            r.update(spp=s, rmse=err(img), relmse=relmse(img))
            pts.append(r)
            log(f"{name}: {k:11s} level {li} spp {s:5d} {r['time']:7.2f} s rmse {r['rmse']:.4g}")
            if k == "llvm":
                target = llvm_target(pts, args.budget)
    res["curves"] = curves
    for p in curves["murk-photon"]:
        if p["f"] == 1:
            res["first_pixel"]["photon"] = {"spp": p["spp"], **{kk: p[kk] for kk in ("load", "preprocess", "render", "wall")}}
    for v in res["first_pixel"].values():
        v["fraction"] = (v["load"] + v["preprocess"]) / (v["load"] + v["preprocess"] + v["render"])
    log(f"{name}: first pixel " + ", ".join(f"{k} {v['load']:.2f}+{v['preprocess']:.2f} s of {v['wall']:.2f} s"
                                             for k, v in res["first_pixel"].items()))
    log(f"{name}: target rmse {target:.4g} (llvm at {args.budget:g} s); time to target " +
        ", ".join(f"{k} {fmt_t(dict(zip(('seconds', 'how'), time_to(pts, target, k in UNBIASED))))}"
                  for k, pts in curves.items()))
    return res


def vdb_scene(base_path, out_path):
    """The cloud restricted to vdb_render's model: the directional light only,
    no environment, no surfaces, isotropic phase, single scattering."""
    s = json.load(open(base_path))
    base = base_path.parent
    lights = [l for l in s["lights"] if l["type"] == "directional"]
    if len(lights) != 1 or len(s.get("media", [])) != 1 or s["media"][0]["type"] != "vdb":
        raise ValueError(f"{base_path}: vdb_render needs one directional light and one VDB medium")
    med = dict(s["media"][0])
    med["file"] = str((base / med["file"]).resolve())
    med["phase"] = {"type": "isotropic"}
    if "transform" in med:
        raise ValueError(f"{base_path}: vdb_render renders the grid in its own space; no transform allowed")
    ss = {"camera": s["camera"], "lights": lights, "media": [med],
          "render": {"integrator": "path", "max_depth": 1, "spp": 16, "seed": 0}}
    json.dump(ss, open(out_path, "w"), indent=1)
    return ss


def vdb_render_args(ss, vdb_out, step, shadow_step, supersample, threads):
    import pyopenvdb as vdb
    cam, light, med = ss["camera"], ss["lights"][0], ss["media"][0]
    grid = vdb.read(med["file"], med.get("grid", "density"))
    vs = grid.transform.voxelSize()
    if max(vs) - min(vs) > 1e-9 * max(vs):
        raise ValueError("vdb_render: non-uniform voxels")
    vs = vs[0]
    W, H = cam["resolution"]
    ds = float(med.get("density_scale", 1.0))
    sa = np.array(med.get("sigma_a", 0.0), float) * np.ones(3) * ds * vs   # per voxel of path
    ssc = np.array(med.get("sigma_s", 1.0), float) * np.ones(3) * ds * vs
    fov_h = 2 * math.degrees(math.atan(math.tan(math.radians(cam.get("fov", 40)) / 2) * W / H))
    d = -np.array(light["direction"], float)
    d /= np.linalg.norm(d)
    col = np.array(light["irradiance"], float) * np.ones(3) / (4 * math.pi)   # E * isotropic phase
    csv = lambda v: ",".join(f"{x:.9g}" for x in v)
    return ["vdb_render", med["file"], str(vdb_out), "-name", med.get("grid", "density"),
            "-res", f"{W * supersample}x{H * supersample}", "-fov", f"{fov_h:.9g}",
            "-translate", csv(cam["position"]), "-lookat", csv(cam["look_at"]), "-up", csv(cam.get("up", [0, 1, 0])),
            "-light", csv(list(d) + list(col)), "-scatter", csv(ssc), "-absorb", csv(sa),
            "-gain", "0", "-cutoff", "1e-5", "-step", f"{step:g}", "-shadowstep", f"{shadow_step:g}",
            "-cpus", str(threads), "-compression", "none", "-v"]


def bench_vdb_render(args, murk, log):
    if not shutil.which("vdb_render"):
        die("vdb_render not found; run bench/peers/install.sh (Debian package libopenvdb-tools)")
    odir = OUT / "cloud-ss"
    odir.mkdir(parents=True, exist_ok=True)
    scene = odir / "cloud-ss.json"
    ss = vdb_scene(ROOT / SCENES["cloud"], scene)
    W, H = ss["camera"]["resolution"]
    ref = murk.reference(scene, args.refs["cloud-ss"][1], OUT / "refs")
    ref_img, ref_var = ref.pop("img"), float(ref["noise_rmse"]) ** 2
    res = {"reference": {k: ref[k] for k in ("spp", "noise_rmse", "cached", "seconds")}, "curves": {}}
    log(f"cloud-ss: reference {ref['spp']} spp, noise rmse {ref['noise_rmse']}")

    def err(img):
        return math.sqrt(max(mse(img, ref_img) - ref_var, 1e-30))

    vpts, mpts, marcher = [], [], []
    ladder = VDB_LADDER[:3] if args.quick else VDB_LADDER
    murk_spp = [1, 4, 16, 64, 256][:len(ladder)]
    march_spp = [1, 4, 16][:len(ladder) - 2]
    for i, (st, sst, sup) in enumerate(ladder):
        out = odir / f"vdb-{i}.exr"
        cmd = vdb_render_args(ss, out, st, sst, sup, args.threads)
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        p = subprocess.run(cmd, capture_output=True, text=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if p.returncode != 0:
            raise RuntimeError(f"vdb_render failed: {p.stderr[-400:]}")
        m = re.search(r"ray-tracing \S+\.\.\.\s*vdb_render: \.\.\.completed in ([0-9.e+-]+) sec", p.stdout + p.stderr)
        t = float(m.group(1)) if m else float("nan")
        img = read_exr(out)
        if sup > 1:
            img = img.reshape(H, sup, W, sup, 3).mean(axis=(1, 3))
        pt = {"step": st, "shadow_step": sst, "supersample": sup, "time": t, "rmse": err(img),
              "mean_ratio": float(img.mean() / ref_img.mean()), "cpu": r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime,
              "loadavg": loadavg()}
        vpts.append(pt)
        log(f"cloud-ss: vdb_render step {st}/{sst} x{sup}: {t:.2f} s rmse {pt['rmse']:.4g} mean/ref {pt['mean_ratio']:.4f}")
        if i < len(murk_spp):
            r = murk.render(scene, odir / f"murk-{i}.exr", murk_spp[i], 200 + i)
            r["spp"] = murk_spp[i]
            img = r.pop("img")
            r["rmse"], r["mean_ratio"] = err(img), float(img.mean() / ref_img.mean())
            mpts.append(r)
            log(f"cloud-ss: murk path max_depth 1, {r['spp']} spp: {r['time']:.2f} s rmse {r['rmse']:.4g}")
        if i < len(march_spp):   # murk's own ray marcher (photon integrator, no photons): the same model as vdb_render
            r = murk.render(scene, odir / f"march-{i}.exr", march_spp[i], 300 + i,
                            ["render.integrator=photon", "render.photons.volume=0"])
            r["spp"] = march_spp[i]
            img = r.pop("img")
            r["rmse"], r["mean_ratio"] = err(img), float(img.mean() / ref_img.mean())
            marcher.append(r)
            log(f"cloud-ss: murk marcher (photon, 0 photons), {r['spp']} spp: {r['time']:.2f} s rmse {r['rmse']:.4g}")
    res["curves"] = {"vdb_render": vpts, "murk-path": mpts, "murk-march": marcher}
    return res


# ---------------------------------------------------------------- report

def fmt_t(v):
    if v.get("seconds") is None:
        return "not reached"
    return f"{v['seconds']:.3g} s" + {"extrap": " (extrapolated)", "at most": " (at most)"}.get(v["how"], "")


def targets(R):
    """The issue's three targets, per scene: met, or missed by how much."""
    L = ["### Targets (issue #6)", "", "| scene | murk path samples/s ≥ llvm | murk photon time to llvm's "
         f"{R['meta']['budget']:g}-s error ≤ 1/5 | time to first pixel < 10 % of the render |", "|---|---|---|---|"]
    for name, r in R["scenes"].items():
        q = r["sps"]["llvm"]["ratio_murk_over_peer"]
        a = f"met: {1 / q:.2f}x llvm" if q <= 1 else f"missed: {1 / q:.2f}x llvm (needs {q:.2f}x faster)"
        pl = r["per_sample_long"]["llvm"]
        a += f"; longest renders: {1 / pl['time']:.2f}x (CPU time {1 / pl['cpu']:.2f}x)"
        tt, tl = r["time_to_target"], R["meta"]["budget"]
        if tt["murk-photon"]["seconds"] and tl:
            f = tt["murk-photon"]["seconds"] / tl
            b = f"met: {f:.2f}" if f <= 0.2 else f"missed: {f:.2f} of llvm's time ({f / 0.2:.1f}x too slow)"
        else:
            best = min(r["curves"]["murk-photon"], key=lambda p: p["rmse"])
            b = (f"missed: never reached; best RMSE {best['rmse']:.3g} ({best['rmse'] / r['target_rmse']:.1f}x the "
                 f"target) in {best['time']:.0f} s")
        fp = r["first_pixel"]
        c = ", ".join(f"{k} {'met' if fp[k]['fraction'] < 0.1 else 'missed'} ({100 * fp[k]['fraction']:.1f} %)"
                      for k in ("path", "photon") if k in fp)
        L.append(f"| {name} | {a} | {b} | {c} |")
    L.append("")
    return L


def report(R):
    L = []
    meta = R["meta"]
    B = meta["budget"]
    L.append(f"Produced by `bench/peers/.venv/bin/python bench/peers/run.py{' --quick' if meta['quick'] else ''} --write` "
             f"on {meta['date']}: {meta['machine']}, 1-minute load average {meta['loadavg_start'][0]:.1f} at the start "
             f"and {meta.get('loadavg_end', [float('nan')])[0]:.1f} at the end (the machine was shared with other jobs when above 1), {meta['threads']} threads for every "
             f"renderer. murk `{meta['murk_version']}` (`{meta['murk']}`, commit {meta.get('murk_commit', '?')}), Mitsuba {meta['mitsuba']} `volpath` with its "
             "default roulette (`rr_depth` 5) and its default `independent` sampler (murk places a pixel's samples "
             "at Owen-scrambled Sobol points, stratified; Mitsuba has stratified samplers too, not used here). "
             f"murk photon renders use adaptive sampling up to {PHOTON_ADAPTIVE}x their spp (`render.adaptive`); "
             "murk path renders do not. Ratios are murk time / peer time: below 1, murk is faster."
             + "".join(f" Re-run separately on {rr['date']} with commit {rr.get('murk_commit', '?')}: {rr['scenes']} (load average "
                       f"{rr['loadavg_start'][0]:.1f} at the start, {rr.get('loadavg_end', [float('nan')])[0]:.1f} "
                       "at the end)." for rr in meta.get("reruns", [])))
    L.append("")
    L += targets(R)
    L.append("### Samples per second at equal spp")
    L.append("")
    L.append("Render time only (Mitsuba: steady-state `mi.render`, after its JIT warm-up; murk: the render, without "
             "scene load). Median of the per-repetition ratios (murk and the peer ran back to back); the CPU-time ratio "
             "is less sensitive to the other jobs on the machine.")
    L.append("")
    L.append("| scene | spp | murk path / llvm_ad_rgb | murk path / scalar_rgb | CPU-time ratio llvm, scalar | murk path samples/s | llvm samples/s | scalar samples/s | Mitsuba passes |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in list(R["scenes"].items()) + list(R.get("timing_only", {}).items()):
        s = r["sps"]
        L.append(f"| {name} | {s['murk-path']['spp']} | **{s['llvm']['ratio_murk_over_peer']:.2f}** | "
                 f"**{s['scalar']['ratio_murk_over_peer']:.2f}** | {s['llvm']['cpu_ratio_murk_over_peer']:.2f}, "
                 f"{s['scalar']['cpu_ratio_murk_over_peer']:.2f} | {s['murk-path']['samples_per_s']:.3g} | "
                 f"{s['llvm']['samples_per_s']:.3g} | {s['scalar']['samples_per_s']:.3g} | {r['llvm_passes']} |")
    L.append("")
    L.append("The same ratio from the longest renders of the error ladders below (murk path and Mitsuba at "
             "their own, similar spp; time per sample): " + "; ".join(
                 f"{n}: llvm {r['per_sample_long']['llvm']['time']:.2f} (CPU {r['per_sample_long']['llvm']['cpu']:.2f}), "
                 f"scalar {r['per_sample_long']['scalar']['time']:.2f} (CPU {r['per_sample_long']['scalar']['cpu']:.2f})"
                 for n, r in R["scenes"].items()) + ".")
    L.append("")
    L.append("Mitsuba's costs outside the render, per scene: scene load (conversion in Python plus `load_dict`) and "
             "the first 1-spp render (for llvm: kernel compilation; drjit caches kernels on disk, so a first run on a "
             "fresh machine is slower still):")
    L.append("")
    L.append("| scene | llvm load s | llvm first 1-spp render s | scalar load s | scalar first 1-spp render s |")
    L.append("|---|---:|---:|---:|---:|")
    for name, r in list(R["scenes"].items()) + list(R.get("timing_only", {}).items()):
        L.append(f"| {name} | {r['llvm_load_s']:.2f} | {r['llvm_first_render_1spp_s']:.2f} | {r['scalar_load_s']:.2f} | "
                 f"{r['scalar_first_render_1spp_s']:.2f} |")
    L.append("")
    L.append(f"### Time to reach the error Mitsuba llvm_ad_rgb reaches in {B:g} s")
    L.append("")
    L.append("RMSE over pixels and channels against a converged reference, rendered as two independent halves "
             "whose noise (`noise_rmse`) is subtracted from every MSE: `murk reference` (path tracer), or for "
             "fog-glass Mitsuba llvm (its per-sample variance is lower there). murk and Mitsuba agree within noise "
             "(`docs/checking-against-mitsuba.md`), and every unbiased curve keeps falling towards the reference. "
             "For the unbiased renderers MSE x time is constant, so the target (llvm's RMSE at the budget) and "
             "their times to reach it come from each one's longest render, rmse² · t / target²; the photon "
             "integrator is biased: log-log interpolation on the lower envelope of its configurations, "
             "'extrapolated' along its last slope for at most 3x its longest render.")
    L.append("")
    L.append("| scene | target RMSE | reference: renderer, spp (noise) | murk path | murk photon | Mitsuba llvm | Mitsuba scalar | murk path / llvm (CPU-time ratio) | murk photon / llvm (target ≤ 0.2) |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in R["scenes"].items():
        tt = r["time_to_target"]
        tl = B
        rat = lambda k: f"**{tt[k]['seconds'] / tl:.2f}**" if tt[k]["seconds"] and tl else "–"
        L.append(f"| {name} | {r['target_rmse']:.4g} | {r['reference']['renderer']} {r['reference']['spp']} "
                 f"({float(r['reference']['noise_rmse']):.2g}) | "
                 f"{fmt_t(tt['murk-path'])} | {fmt_t(tt['murk-photon'])} | {B:g} s (by definition) | {fmt_t(tt['scalar'])} | "
                 f"{rat('murk-path')} ({r['path_over_llvm_cpu']:.2f}) | {rat('murk-photon')} |")
    L.append("")
    L.append("### Time to first pixel (murk)")
    L.append("")
    L.append("`load` is everything before rendering starts (VDB read, majorant build, Embree BVH, lights: murk reports "
             "them as one number), `preprocess` the photon maps. Path: at the scene's own spp, at least 16; photon: the ladder's "
             "render with murk's default photon budgets.")
    L.append("")
    L.append("| scene | integrator | spp | load s | preprocess s | render s | (load + preprocess) / total |")
    L.append("|---|---|---:|---:|---:|---:|---:|")
    for name, r in R["scenes"].items():
        for k, v in r["first_pixel"].items():
            L.append(f"| {name} | {k} | {v['spp']} | {v['load']:.2f} | {v['preprocess']:.2f} | {v['render']:.2f} | "
                     f"{100 * v['fraction']:.1f} % |")
    if "vdb" in R:
        v = R["vdb"]
        d = v["vdb_default"]
        L.append("")
        L.append("### vdb_render (single scattering, cloud only)")
        L.append("")
        L.append("`vdb_render` ray-marches one directional light's single scattering through a grid, with no surfaces, "
                 "no environment and no phase function (its light colour stands for E·p). It is compared on "
                 "`cloud-ss`: `scenes/cloud.json` with only the sun, no ground, an isotropic phase (so E/(4π) is exact) "
                 "and `max_depth` 1, against a murk reference of that scene. Converted: camera (vertical fov to "
                 "vdb_render's horizontal), light (direction towards the sun, colour E/(4π)), sigma_s and sigma_a times "
                 "the voxel size (vdb_render's coefficients are per voxel of path), `-gain 0` (its default 0.2 fakes "
                 "multiple scattering by thinning shadow rays), `-cutoff 1e-5` (default 0.005 drops densities and ends "
                 "rays early). It samples one ray per pixel centre at fixed steps (no jitter); murk averages over the "
                 "pixel, so 'xN' rows render N² rays per pixel and box-filter them down.")
        L.append("")
        L.append("| renderer | setting | time s | RMSE | mean / reference mean |")
        L.append("|---|---|---:|---:|---:|")
        for p in v["curves"]["vdb_render"]:
            L.append(f"| vdb_render | step {p['step']:g} / shadow {p['shadow_step']:g} voxels, x{p['supersample']} | "
                     f"{p['time']:.2f} | {p['rmse']:.4g} | {p['mean_ratio']:.4f} |")
        for p in v["curves"]["murk-path"]:
            L.append(f"| murk path, max_depth 1 | {p['spp']} spp | {p['time']:.2f} | {p['rmse']:.4g} | {p['mean_ratio']:.4f} |")
        for p in v["curves"].get("murk-march", []):
            L.append(f"| murk photon integrator, no photons (adaptive marcher + shadow rays) | {p['spp']} spp | "
                     f"{p['time']:.2f} | {p['rmse']:.4g} | {p['mean_ratio']:.4f} |")
        L.append("")
        L.append(f"Time to reach vdb_render's error at its default steps ({d['rmse']:.4g}, {d['time']:.2f} s) and its "
                 f"best error here ({v['vdb_best_rmse']:.4g}): murk path {fmt_t(v['murk-path_to_vdb_default'])} and "
                 f"{fmt_t(v['murk-path_to_vdb_best'])}; murk's marcher {fmt_t(v['murk-march_to_vdb_default'])} and "
                 f"{fmt_t(v['murk-march_to_vdb_best'])}.")
    L.append("")
    L.append("![RMSE against render time, log-log](images/peers-error-vs-time.png)")
    return "\n".join(L)


def chart(R, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = [(n + (" (scalar_rgb: Python Schlick plugin)" if n == "cloud" else ""), r) for n, r in R["scenes"].items()]
    if "vdb" in R:
        panels.append(("cloud-ss: single scattering, vdb_render's model", R["vdb"]))
    cols = 2 if len(panels) > 2 else len(panels)
    rows = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows), squeeze=False)
    style = {"murk-path": ("C0", "o", "-"), "murk-photon": ("C1", "s", "-"), "murk-march": ("C1", "s", "-"),
             "llvm": ("C2", "^", "--"), "scalar": ("C3", "v", "--"), "vdb_render": ("C4", "D", ":")}
    fmt = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")
    for ax, (name, r) in zip(axes.flat, panels):
        for k, pts in r["curves"].items():
            if not pts:
                continue
            c, mk, ls = style[k]
            lab = NAMES[k] + (" (max_depth 1)" if k == "murk-path" and "vdb_default" in r else "")
            line = sorted((p for p in pts if p.get("supersample", 1) == 1), key=lambda p: p["time"])
            ax.plot([p["time"] for p in line], [p["rmse"] for p in line], color=c, marker=mk, ls=ls, ms=5, label=lab)
            extra = [p for p in pts if p.get("supersample", 1) > 1]
            if extra:
                ax.plot([p["time"] for p in extra], [p["rmse"] for p in extra], color=c, marker=mk, ls="none",
                        mfc="none", ms=7, label=NAMES[k] + ", 2x2 rays per pixel")
        if r.get("target_rmse"):
            B = R["meta"]["budget"]
            ax.axhline(r["target_rmse"], color="grey", lw=0.8, ls=":")
            ax.axvline(B, color="grey", lw=0.8, ls=":")
            ax.annotate(f"llvm's error at {B:g} s", (B, r["target_rmse"]), fontsize=8, color="grey",
                        xytext=(-4, -11), textcoords="offset points", ha="right")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_minor_locator(matplotlib.ticker.LogLocator(subs=(2, 5)))
            axis.set_major_formatter(fmt)
            axis.set_minor_formatter(fmt)
        ax.tick_params(labelsize=8, which="both")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("render time [s] (2 threads)")
        ax.set_ylabel("RMSE against the reference")
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_docs(R):
    doc = ROOT / "docs" / "performance.md"
    img = ROOT / "docs" / "images" / "peers-error-vs-time.png"
    img.parent.mkdir(exist_ok=True)
    chart(R, img)
    write_section(doc, "peers", "## Against the peers: Mitsuba 3 and vdb_render\n\n" + report(R))
    print(f"wrote {doc} and {img} ({img.stat().st_size // 1024} KB)")


def git_commit():
    """The source tree's commit (with '+changes' if it has uncommitted edits), or '?'."""
    try:
        h = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                           check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return h + ("+changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"), help="murk binary (default build/tools/murk)")
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated subset of " + ",".join(SCENES))
    ap.add_argument("--budget", type=float, default=60.0, help="Mitsuba llvm time whose error is the target [s]")
    ap.add_argument("--runs", type=int, default=3, help="repetitions for samples/s")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="budget 8 s, 1 run, small references: a smoke test")
    ap.add_argument("--no-vdb", action="store_true", help="skip vdb_render")
    ap.add_argument("--write", action="store_true", help="update docs/performance.md and docs/images/")
    ap.add_argument("--report", action="store_true", help="only rebuild the docs from out/results.json")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other scenes (and vdb_render) of out/results.json; re-run only --scenes")
    args = ap.parse_args()
    results_path = OUT / ("results-quick.json" if args.quick else "results.json")
    if args.report:
        R = json.load(open(results_path))
        analyse(R)
        print(report(R))
        if args.write:
            write_docs(R)
        return
    args.refs, args.sps_spp, args.sps_seconds = dict(REFS), SPS_SPP, SPS_SECONDS
    if args.quick:
        args.budget, args.runs, args.sps_spp, args.sps_seconds = 8.0, 1, 4, 2
        args.refs = {k: (w, n // 8) for k, (w, n) in REFS.items()}
    mi = setup_mitsuba()
    OUT.mkdir(parents=True, exist_ok=True)
    murk = Murk(args.murk, args.threads)
    if not (ROOT / "scenes" / "generated" / "cloud.vdb").exists():
        murk.run(["gen-cloud", str(ROOT / "scenes" / "generated" / "cloud.vdb")])
    peers = {"llvm": Mitsuba("llvm_ad_rgb", args.threads), "scalar": Mitsuba("scalar_rgb", args.threads)}
    logf = open(OUT / "log.txt", "a")

    def log(msg):
        line = f"{datetime.datetime.now():%H:%M:%S} [load {loadavg()}] {msg}"
        print(line, flush=True)
        logf.write(line + "\n")
        logf.flush()

    R = {"meta": {"machine": machine(), "date": f"{datetime.date.today()}", "murk": os.path.relpath(args.murk, ROOT),
                  "murk_version": murk.version, "murk_commit": git_commit(), "mitsuba": mi.__version__,
                  "threads": args.threads,
                  "budget": args.budget, "quick": args.quick, "loadavg_start": list(os.getloadavg())},
         "scenes": {}}
    if args.merge and results_path.exists():
        R = json.load(open(results_path))
        R["meta"].setdefault("reruns", []).append({"scenes": args.scenes, "date": f"{datetime.date.today()}",
                                                    "murk_commit": git_commit(), "loadavg_start": list(os.getloadavg())})
    t0 = time.time()
    for name in [n for n in args.scenes.split(",") if n]:
        if name not in SCENES:
            die(f"unknown scene {name!r}; choose from {', '.join(SCENES)}")
        R["scenes"][name] = bench_scene(name, ROOT / SCENES[name], args, murk, peers, log)
        json.dump(R, open(results_path, "w"), indent=1)
        if name == "cloud":
            hg = hg_variant(ROOT / SCENES[name], OUT / "cloud-hg.json")
            R["timing_only"] = {"cloud-hg": bench_scene("cloud-hg", hg, args, murk, peers, log, sps_only=True)}
    if not args.no_vdb:
        R["vdb"] = bench_vdb_render(args, murk, log)
    if args.merge and R["meta"].get("reruns"):
        R["meta"]["reruns"][-1]["loadavg_end"] = list(os.getloadavg())
    else:
        R["meta"]["loadavg_end"] = list(os.getloadavg())
        R["meta"]["seconds"] = time.time() - t0
    analyse(R)
    json.dump(R, open(results_path, "w"), indent=1)
    log(f"done in {(time.time() - t0) / 60:.1f} min; results in {results_path}")
    print(report(R))
    if args.write:
        write_docs(R)


if __name__ == "__main__":
    main()
