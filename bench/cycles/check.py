#!/usr/bin/env python3
"""Cycles (bpy 4.5) as an independent check of murk's emission and motion blur (issue #13).

    bench/peers/.venv-cycles/bin/python bench/cycles/check.py [--murk build/tools/murk] [--only a,b] [--scale F]

Check scenes (grids built here in code with bpy's own openvdb module, or
the project's scenes), each rendered twice (two seeds) by Cycles and by
murk's path and photon integrators at the same spp:
  emit-slab      an emitting-absorbing slab of constant density (20 voxels thick): the closed
                 form L = eps / sigma_t (1 - exp(-sigma_t d / cos theta)) per pixel, in the pixels
                 well inside it; and its edge (half the image is empty), which shows a half-voxel
                 misplacement of the grid if there is one
  emit-scatter   the same slab with scattering (albedo 2/3) over a diffuse floor, under a dim sky
  fireball       scenes/fireball.json (blackbody fire, no blur)
  blur-box       a box of density translating at constant velocity over the shutter, against
                 murk and against the mean of static renders at shifted positions (exact:
                 constant velocity everywhere)
  fireball-blur  scenes/fireball-blur.json
Reports per-channel image means with standard errors (from the per-pixel
difference of a renderer's two renders: var(mean) = var_pixels(A - B) / (4 N)
for the average of the two), z-scores of the differences and the RMSE
between renderers against what noise alone gives. Results go to
bench/cycles/out/check.json; --write puts the tables into
docs/checking-against-cycles.md. Every time is from a shared, loaded machine.
"""
import argparse
import datetime
import json
import math
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
import murk2cycles as mc  # noqa: E402  (imports bpy)
import openvdb  # noqa: E402  (bpy's own, on sys.path after murk2cycles)

OUT = HERE / "out"
CACHE_ROOT = ""  # --cache-root (cycles_render)


# ---------------------------------------------------------------- grids in code

def write_slab(path, h=0.05, n=(80, 80, 20), x0=0, with_vel=None, vel_pad=0):
    """density = flame = 1 on voxels [x0, x0 + n) (index space, voxel size h);
    with_vel: a constant vec3 'vel' grid over the box padded by vel_pad voxels."""
    xf = openvdb.createLinearTransform(voxelSize=h)
    grids = []
    for name in ("density", "flame"):
        g = openvdb.FloatGrid()
        g.name = name
        g.transform = xf
        a = np.ones(n, np.float32)
        g.copyFromArray(a, ijk=(x0, 0, 0))
        grids.append(g)
    if with_vel is not None:
        v = openvdb.Vec3SGrid()
        v.name = "vel"
        v.transform = xf
        m = [k + 2 * vel_pad for k in n]
        a = np.broadcast_to(np.array(with_vel, np.float32), (*m, 3)).copy()
        v.copyFromArray(a, ijk=(x0 - vel_pad, -vel_pad, -vel_pad))
        grids.append(v)
    openvdb.write(str(path), grids=grids)


def slab_scene(vdb, sigma_a, sigma_s, eps, res=(96, 72), fov=20.0, floor=False, env=0.0, spp=64, depth=16,
               shutter=None, vel=False, translate=(0.0, 0.0, 0.0)):
    s = {"camera": {"position": [0.0, 2.0, 6.0], "look_at": [0.0, 2.0, 0.0], "fov": fov, "resolution": list(res)},
         "lights": [], "materials": {"floor": {"type": "diffuse", "albedo": 0.5}}, "shapes": [],
         "media": [{"type": "vdb", "file": str(vdb), "sigma_a": sigma_a, "sigma_s": sigma_s,
                    "emission": {"grid": "flame", "scale": eps, "color": [1.0, 0.6, 0.3]},
                    "transform": {"translate": list(translate)}}],
         "render": {"integrator": "path", "spp": spp, "max_depth": depth, "seed": 0}}
    if env > 0:
        s["lights"].append({"type": "environment", "radiance": env})
    if floor:
        s["shapes"].append({"type": "quad", "corner": [-8, -0.2, 8], "u": [16, 0, 0], "v": [0, 0, -16],
                            "material": "floor"})
    if shutter:
        s["camera"]["shutter"] = list(shutter)
    if vel:
        s["media"][0]["velocity"] = {"grid": "vel", "scale": 1.0}
    return s


def slab_closed_form(scene, h, nz, sigma_t, eps_rgb):
    """Per-pixel L = eps / sigma_t (1 - exp(-tau / cos theta)), tau = sigma_t * nz * h: exact for
    trilinear profiles too, since eps / sigma_t is the same everywhere in the slab."""
    W, H = scene["camera"]["resolution"]
    t = math.tan(math.radians(scene["camera"]["fov"]) / 2)
    x = (np.arange(W) + 0.5) / W * 2 - 1
    y = (np.arange(H) + 0.5) / H * 2 - 1
    X, Y = np.meshgrid(x * t * W / H, y * t)
    cos = 1 / np.sqrt(1 + X ** 2 + Y ** 2)
    tau = sigma_t * nz * h
    return (np.array(eps_rgb) / sigma_t)[None, None, :] * (1 - np.exp(-tau / cos))[..., None]


# ---------------------------------------------------------------- renderers

class Murk:
    """murk render through the package's murk.runs (the package built beside the binary:
    bench/peers/murkpkg.py), at nice 19 as before."""

    def __init__(self, binary, threads):
        sys.path.insert(0, str(ROOT / "bench" / "peers"))
        import murkpkg
        self.runs, self.threads = murkpkg.runs_for(binary), threads

    def render(self, scene, out, spp, seed, integrator, sets=()):
        overrides = [f"render.spp={spp}", f"render.seed={seed}", f"render.integrator={integrator}", *sets]
        try:
            rec = self.runs.render(scene, out, overrides, threads=self.threads, nice=19)
        except self.runs.RunError as e:
            raise RuntimeError(str(e)) from e
        return mc.read_exr(out), rec["wall_s"]


def cycles_render(scene_path, out, spp, seed, **kw):
    """Cycles renders are cached (out/cache/, keyed by the scene's text, spp, seed and the build
    options): Cycles does not change between runs, murk does."""
    import hashlib
    # --cache-root: the scene text as a checkout at that path wrote it (its absolute file paths), so
    # another worktree's cache of the same scenes can be reused.
    text = open(scene_path).read()
    if CACHE_ROOT:
        text = text.replace(str(ROOT), CACHE_ROOT)
    key = hashlib.sha1(json.dumps([text, int(spp), int(seed), mc.bpy.app.version_string,
                                   sorted((k, str(v)) for k, v in kw.items())]).encode()).hexdigest()[:16]
    cache = OUT / "cache" / f"{key}.exr"
    meta = cache.with_suffix(".json")
    if cache.exists() and meta.exists():
        t = json.load(open(meta))["time"]
        img = mc.read_exr(cache)
        if out != cache:
            import shutil
            shutil.copyfile(cache, out)
        return img, t, 0.0
    mc.build(scene_path, **kw)
    t0 = time.perf_counter()
    r = mc.render(out, spp, seed)
    cache.parent.mkdir(parents=True, exist_ok=True)
    import shutil
    shutil.copyfile(out, cache)
    json.dump(r, open(meta, "w"))
    return mc.read_exr(out), r["time"], time.perf_counter() - t0


def stats(*imgs):
    """Mean of the average of n independent renders per channel, and its standard error (from the
    per-pixel spread over the renders; for two: var_pixels(A - B) / (4 N))."""
    a = np.stack(imgs)
    n, N = a.shape[0], a.shape[1] * a.shape[2]
    m = a.mean(0).reshape(-1, 3).mean(0)
    s2 = a.var(0, ddof=1).reshape(-1, 3).mean(0)
    return m, np.sqrt(s2 / (n * N))


def pixel_noise(*imgs):
    """RMS per-pixel noise of the average of n independent renders."""
    a = np.stack(imgs)
    return float(np.sqrt(np.mean(a.var(0, ddof=1)) / a.shape[0]))


# ---------------------------------------------------------------- checks

def run_case(name, scene, spp, murk, args, extra=None, cycles_kw=None, photon=True):
    odir = OUT / name
    odir.mkdir(parents=True, exist_ok=True)
    sp = odir / f"{name}.json"
    json.dump(scene, open(sp, "w"), indent=1)
    res = {"scene": str(sp.relative_to(ROOT)) if sp.is_relative_to(ROOT) else str(sp), "spp": spp, "renders": {},
           "seeds": list(args.seeds_for(name))}
    imgs = {}
    kinds = [("cycles", None), ("murk-path", "path")] + ([("murk-photon", "photon")] if photon else [])
    kinds = [(k, i) for k, i in kinds if k in args.kinds]
    for k, integ in kinds:
        pair, times = [], []
        for seed in args.seeds_for(name):
            out = odir / f"{k}-{seed}.exr"
            if integ is None:
                img, t, _ = cycles_render(sp, out, spp, seed, **(cycles_kw or {}))
            else:
                img, t = murk.render(sp, out, spp, seed, integ)
            pair.append(img)
            times.append(t)
        m, se = stats(*pair)
        imgs[k] = sum(pair) / len(pair)
        res["renders"][k] = {"mean": m.tolist(), "se": se.tolist(), "pixel_noise": pixel_noise(*pair),
                             "seconds": times}
        print(f"{name}: {k:12s} mean {np.array2string(m, precision=5)} +- {' '.join(f'{x:.2g}' for x in se)} "
              f"({', '.join(f'{x:.1f} s' for x in times)})", flush=True)
    if "cycles" not in res["renders"]:
        return res
    c = res["renders"]["cycles"]
    for k in [x for x, _ in kinds if x != "cycles"]:
        r = res["renders"][k]
        d = np.array(r["mean"]) - np.array(c["mean"])
        z = d / np.sqrt(np.array(r["se"]) ** 2 + np.array(c["se"]) ** 2)
        rmse = float(np.sqrt(np.mean((imgs[k] - imgs["cycles"]) ** 2)))
        noise = math.sqrt(r["pixel_noise"] ** 2 + c["pixel_noise"] ** 2)
        r["vs_cycles"] = {"rel_diff": (d / np.array(c["mean"])).tolist(), "z": z.tolist(), "rmse": rmse,
                          "rmse_noise_only": noise}
        print(f"{name}: {k} - cycles: rel {np.array2string(d / np.array(c['mean']), precision=4)}, z "
              f"{np.array2string(z, precision=2)}, rmse {rmse:.4g} (noise alone {noise:.4g})", flush=True)
    if extra:
        extra(res, imgs)
    return res


def case_emit_slab(murk, args):
    h, n = 0.05, (80, 80, 20)
    vdb = OUT / "slab.vdb"
    OUT.mkdir(parents=True, exist_ok=True)
    write_slab(vdb, h, n, x0=-40 + 24)          # left edge of the slab at x = -0.8 + ... (in view)
    sa, eps = 1.0, 2.0
    # camera at z = 6 looking at -z; slab voxels z in [0, 19] -> world [0, 0.95] (+ trilinear ramps)
    sc = slab_scene(vdb, sa, 0.0, eps, depth=1)
    sc["media"][0]["transform"] = {"translate": [0.0, 0.0, 0.0]}
    sc["camera"]["position"], sc["camera"]["look_at"] = [0.0, 1.975, 6.0], [0.0, 1.975, 0.0]

    def extra(res, imgs):
        cf = slab_closed_form(sc, h, n[2], sa, np.array([1.0, 0.6, 0.3]) * eps)
        W, H = sc["camera"]["resolution"]
        # world x of each pixel column at the slab (z ~ 0.5): inside is x > -0.8 + 0.05 * 24 - 0.8 + margin
        t = math.tan(math.radians(sc["camera"]["fov"]) / 2)
        xs = ((np.arange(W) + 0.5) / W * 2 - 1) * t * W / H * 5.5
        edge = (-40 + 24) * h            # x of the first voxel centre
        inside = xs > edge + 0.15
        res["closed_form_inside"] = {}
        for k, img in imgs.items():
            ratio = img[:, inside].reshape(-1, 3).mean(0) / cf[:, inside].reshape(-1, 3).mean(0)
            se = np.array(res["renders"][k]["se"]) / cf[:, inside].reshape(-1, 3).mean(0) * math.sqrt(
                inside.size / inside.sum())
            res["closed_form_inside"][k] = {"ratio": ratio.tolist(), "se_approx": se.tolist()}
            print(f"emit-slab: {k:12s} inside / closed form {np.array2string(ratio, precision=5)}", flush=True)
        # edge profile: column means of the green channel around the edge, Cycles against murk path
        cols = np.where(np.abs(xs - edge) < 0.2)[0]
        res["edge_columns"] = {"x": xs[cols].tolist(), **{k: img[:, cols, 1].mean(0).tolist() for k, img in imgs.items()}}
    return run_case("emit-slab", sc, args.spp(64), murk, args, extra, photon=True)


def emit_scatter_scene(depth=16):
    """The emitting, scattering slab (sigma_s 2, sigma_a 1, eps 2) over a floor under a dim sky."""
    h, n = 0.05, (80, 80, 20)
    vdb = OUT / "slab-center.vdb"
    OUT.mkdir(parents=True, exist_ok=True)
    write_slab(vdb, h, n, x0=-40)
    sc = slab_scene(vdb, 1.0, 2.0, 2.0, floor=True, env=0.05, depth=depth, fov=30)
    sc["media"][0]["transform"] = {"translate": [0.0, 0.0, 0.0]}
    sc["camera"]["position"], sc["camera"]["look_at"] = [0.0, 3.0, 6.0], [0.0, 1.5, 0.0]
    return sc


def case_emit_scatter(murk, args):
    return run_case("emit-scatter", emit_scatter_scene(), args.spp(64), murk, args)


def case_fireball(murk, args, blackbody="murk"):
    sc = json.load(open(ROOT / "scenes" / "fireball.json"))
    sc["media"][0]["file"] = str(ROOT / "scenes" / "generated" / "fireball.vdb")
    del sc["media"][0]["velocity"]
    sc["camera"].pop("shutter", None)  # the static fireball
    sc["camera"]["resolution"] = [160, 120]
    name = "fireball" if blackbody == "murk" else "fireball-cyclesbb"
    kw = {"blackbody": blackbody, "step_rate": args.step_rate}
    return run_case(name, sc, args.spp(64), murk, args, cycles_kw=kw, photon=blackbody == "murk")


def case_blur_box(murk, args):
    h, n = 0.05, (16, 16, 16)
    vdb = OUT / "box-vel.vdb"
    v = (1.5, 0.0, 0.0)
    write_slab(vdb, h, n, x0=-8, with_vel=v, vel_pad=12)
    sc = slab_scene(vdb, 1.0, 2.0, 3.0, floor=True, env=0.1, depth=8, fov=24, shutter=(-0.25, 0.25), vel=True,
                    res=(96, 72))
    sc["camera"]["position"], sc["camera"]["look_at"] = [0.0, 1.0, 5.0], [0.0, 0.4, 0.4]
    sc["media"][0]["transform"] = {"translate": [0.0, 0.0, 0.0]}

    def extra(res, imgs):
        # Cycles' static renders at shifted positions (x + t v, t over the shutter), averaged: the blurred
        # image a constant velocity must give (murk's own test of this is tests/; here for Cycles)
        ts = np.linspace(-0.25, 0.25, 9)
        ts = (ts[:-1] + ts[1:]) / 2
        acc = 0
        for i, t in enumerate(ts):
            s2 = json.loads(json.dumps(sc))
            del s2["camera"]["shutter"]
            del s2["media"][0]["velocity"]
            s2["media"][0]["transform"] = {"translate": [t * v[0], 0.0, 0.0]}
            p = OUT / "blur-box" / f"static-{i}.json"
            json.dump(s2, open(p, "w"), indent=1)
            img, _, _ = cycles_render(p, OUT / "blur-box" / f"static-{i}.exr", args.spp(64) // 4, 50 + i)
            acc = acc + img / len(ts)
        m = acc.reshape(-1, 3).mean(0)
        rmse = float(np.sqrt(np.mean((acc - imgs["cycles"]) ** 2)))
        res["cycles_static_mean"] = {"mean": m.tolist(), "rmse_to_blurred_cycles": rmse, "shifts": len(ts)}
        print(f"blur-box: cycles, mean of {len(ts)} static shifted renders {np.array2string(m, precision=5)}; "
              f"rmse to the blurred cycles image {rmse:.4g}", flush=True)
    return run_case("blur-box", sc, args.spp(64), murk, args, extra, photon=False)


def case_fireball_blur(murk, args):
    sc = json.load(open(ROOT / "scenes" / "fireball-blur.json"))
    sc["media"][0]["file"] = str(ROOT / "scenes" / "generated" / "fireball.vdb")
    sc["camera"]["resolution"] = [160, 120]
    return run_case("fireball-blur", sc, args.spp(64), murk, args, cycles_kw={"step_rate": args.step_rate},
                    photon=False)


CASES = {"emit-slab": case_emit_slab, "emit-scatter": case_emit_scatter, "fireball": case_fireball,
         "fireball-cyclesbb": lambda m, a: case_fireball(m, a, "cycles"), "blur-box": case_blur_box,
         "fireball-blur": case_fireball_blur}


def report(R):
    """Markdown tables of check.json."""
    L = [f"Run of {R['meta']['date']} (Cycles {R['meta']['blender']}, {R['meta']['threads']} threads), "
         f"1-minute load average {R['meta']['loadavg_start'][0]:.1f} at the start: the machine was shared, "
         "times are wall times under that load.", ""]
    L.append("| check | spp x renders | renderer | image mean R, G, B | standard error | (renderer - Cycles) / Cycles | z | "
             "RMSE to Cycles (noise alone) | s per render |")
    L.append("|---|---:|---|---|---|---|---|---|---:|")
    for name in CASES:
        r = R.get(name)
        if not r:
            continue
        for k, v in r["renders"].items():
            vc = v.get("vs_cycles")
            f3 = lambda a, f: ", ".join(format(x, f) for x in a)
            L.append(f"| {name} | {r['spp']} x {len(r.get('seeds', [1, 2]))} | {k} | {f3(v['mean'], '.5f')} | {f3(v['se'], '.2g')} | "
                     + (f"{f3(vc['rel_diff'], '+.4f')} | {f3(vc['z'], '.1f')} | {vc['rmse']:.4g} ({vc['rmse_noise_only']:.4g})"
                        if vc else "– | – | –") + f" | {statistics.median(v['seconds']):.0f} |")
    L.append("")
    L.append("Checks run: " + "; ".join(f"{n} {R[n].get('date', '?')} (murk {R[n].get('murk_commit', 'before 4aad91b')})"
                                        for n in CASES if n in R) + ".")
    L.append("")
    if "emit-slab" in R and "closed_form_inside" in R["emit-slab"]:
        c = R["emit-slab"]["closed_form_inside"]
        L.append("emit-slab, pixels well inside the slab, image / closed form: " + "; ".join(
            f"{k} {v['ratio'][1]:.5f}" for k, v in c.items()) + ".")
        L.append("")
    if "blur-box" in R and "cycles_static_mean" in R["blur-box"]:
        b = R["blur-box"]["cycles_static_mean"]
        L.append(f"blur-box: the mean of {b['shifts']} static Cycles renders at the shifted positions x + t V "
                 f"(t at the centres of {b['shifts']} equal parts of the shutter): "
                 f"{', '.join(f'{x:.5f}' for x in b['mean'])}; RMSE to the blurred Cycles image "
                 f"{b['rmse_to_blurred_cycles']:.4g}.")
        L.append("")
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ROOT / "build" / "tools" / "murk"))
    ap.add_argument("--only", default=",".join(CASES))
    ap.add_argument("--scale", type=float, default=1.0, help="multiplies every spp")
    ap.add_argument("--step-rate", type=float, default=1.0, help="Cycles volume step rate (fireball scenes)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--kinds", default="cycles,murk-path,murk-photon",
                    help="renderers to run; without murk-path nothing is stored (e.g. cycles: fill the cache)")
    ap.add_argument("--seeds", action="append", default=[],
                    help="CHECK=1,2,3,4: the seeds of one check (default 1,2 for every check)")
    ap.add_argument("--report", action="store_true", help="print the tables of out/check.json")
    ap.add_argument("--write", action="store_true", help="with --report: into docs/checking-against-cycles.md")
    ap.add_argument("--cache-root", default="",
                    help="key Cycles' cache by the scene text as written from this checkout path (reuse the "
                         "out/cache of another worktree, copied here)")
    args = ap.parse_args()
    global CACHE_ROOT
    CACHE_ROOT = args.cache_root
    if args.report:
        txt = report(json.load(open(OUT / "check.json")))
        print(txt)
        if args.write:
            sys.path.insert(0, str(ROOT / "bench" / "peers"))
            from docsection import write_section
            write_section(ROOT / "docs" / "checking-against-cycles.md", "cycles-check", txt)
        return
    args.spp = lambda n: max(1, int(round(n * args.scale)))
    seeds = {k: [int(x) for x in v.split(",")] for k, v in (a.split("=", 1) for a in args.seeds)}
    args.seeds_for = lambda name: seeds.get(name, [1, 2])
    murk = Murk(args.murk, args.threads)
    OUT.mkdir(parents=True, exist_ok=True)
    rp = OUT / "check.json"
    R = json.load(open(rp)) if rp.exists() else {}
    R.setdefault("meta", {})
    R["meta"].update({"date": f"{datetime.datetime.utcnow():%Y-%m-%d %H:%M} UTC", "blender": mc.bpy.app.version_string,
                      "loadavg_start": list(os.getloadavg()), "threads": args.threads})
    args.kinds = args.kinds.split(",")
    for name in args.only.split(","):
        if "murk-path" not in args.kinds or "cycles" not in args.kinds:
            CASES[name](murk, args)  # cache filling or a look: not stored
            continue
        R[name] = CASES[name](murk, args)
        R[name]["date"] = f"{datetime.datetime.utcnow():%Y-%m-%d %H:%M} UTC"
        R[name]["murk_commit"] = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                                                capture_output=True, text=True).stdout.strip()
        R[name]["loadavg"] = os.getloadavg()[0]
        json.dump(R, open(rp, "w"), indent=1)
    print(f"wrote {rp}")


if __name__ == "__main__":
    main()
