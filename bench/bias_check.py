#!/usr/bin/env python3
"""Photon-mapping bias at default settings, per scene and per image region (issue #11, item 1).

For each scene the photon integrator renders at the scene's own settings with
the integrator switched to "photon" (everything else at murk's defaults: one
progressive pass, photon counts and gather radius from the scene) over
--photon-seeds seeds, and the path tracer renders --ref-seeds independent
references of --ref-spp samples per pixel each (with the pass layers, so the
medium's share of every pixel is known). Both are averaged over their seeds;
the spread over seeds gives each number its standard error (SE).

Regions: the image is cut into a --grid x --grid lattice of blocks; a block
is a "medium block" when the volume layers (volume_direct + volume_indirect
of the reference) carry at least --medium-share of its radiance. For every
scene the table gives

  image  the whole image's mean luminance, photon vs path: relative
         difference and its SE (both renders' SEs combined);
  medium the mean over the medium pixels (volume share >= --medium-share);
  worst  the medium block with the largest |difference| (and its SE);
  >3%    medium blocks whose difference exceeds 3% by more than 2 SE, of all
         medium blocks.

A scene meets the issue's target (a) when |image| and |medium| are within
1% (or within 2 SE of it) and no medium block is off by more than 3% (2 SE).

    .venv/bin/python bench/bias_check.py [--scene NAME ...] [--ref-spp 1024] [--json OUT.json]
        [--photon-set render.photons.volume=800000 ...]

"direct" and "indirect" split the medium row by layer (volume_direct: the
shadow-ray single scattering; volume_indirect: the volume photon map), each
as a fraction of the path tracer's medium radiance; they add up to "medium".

Renders go through the murk Python module in this process (same pixels as
`murk render`); path references are cached in --cache (default
out/bias_check) keyed by scene, overrides, spp and seed. Run it under
`nice -n 19` on a shared machine.
"""
import argparse
import hashlib
import json
import math
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]

try:
    import murk  # the project's .venv (bootstrap links the build's package), or PYTHONPATH=build/python
except ImportError as e:
    sys.exit(f"bias_check.py: cannot import the murk package ({e}); run it with the project's .venv/bin/python")

# name, scene file, overrides (dotted keys, JSON values), what it tests
SIDE_SUN = "lights.0.direction=[-1.0,-0.3,0.05]"
SCENES = [
    ("schlick-forward-095", "scenes/stability/schlick-forward-095.json", [], "Schlick k=0.95, sun from behind the medium"),
    ("schlick-forward-095-side", "scenes/stability/schlick-forward-095.json", [SIDE_SUN],
     "Schlick k=0.95, sun from the side"),
    ("schlick-back-09", "scenes/stability/schlick-back-09.json", [], "Schlick k=-0.9, sun from behind the camera"),
    ("schlick-back-09-side", "scenes/stability/schlick-back-09.json", [SIDE_SUN], "Schlick k=-0.9, sun from the side"),
    ("dense-albedo-099", "scenes/stability/dense-albedo-099.json", [], "dense medium, albedo 0.99"),
    ("thin-wisp", "scenes/stability/thin-wisp.json", [], "thin medium (optical depth ~0.1)"),
    ("volume-caustic", "scenes/stability/volume-caustic.json", [], "volume caustic under a glass sphere"),
    # The same with a 0.6 x 0.6 light of the same power: the path tracer reaches light -> glass -> fog -> glass
    # -> camera only by hitting the light with BSDF samples, so behind the sphere the 0.1 x 0.1 light leaves
    # the references themselves heavy-tailed; the wider light makes those blocks checkable.
    ("volume-caustic-wide", "scenes/stability/volume-caustic.json",
     ['lights=[{"type":"quad","corner":[-0.3,3.0,-0.3],"u":[0.6,0,0],"v":[0,0,0.6],"radiance":100}]'],
     "volume caustic, 36x wider light of the same power"),
    ("cloud", "scenes/cloud.json", ["camera.resolution=[80,60]"], "example cloud at 80x60"),
    ("cornell-smoke", "scenes/cornell-smoke.json", ["camera.resolution=[64,64]"], "example Cornell smoke at 64x64"),
    ("fog-glass", "scenes/fog-glass.json", ["camera.resolution=[80,60]"], "example fog and glass at 80x60"),
    # As volume-caustic-wide: the light's image in the sphere and the caustics seen through it are heavy-tailed
    # for both integrators with the 0.3 x 0.3 light (the path tracer finds them by hitting the light).
    ("fog-glass-wide", "scenes/fog-glass.json",
     ["camera.resolution=[80,60]",
      'lights=[{"type":"quad","corner":[-0.45,3.0,-0.45],"u":[0.9,0,0],"v":[0,0,0.9],"radiance":44.444444}]'],
     "example fog and glass at 80x60, 9x wider light of the same power"),
]

LUMA = np.array([0.2126, 0.7152, 0.0722])


def luminance(rgb):
    return np.asarray(rgb, dtype=np.float64) @ LUMA


def render(scene_file, overrides, threads, passes=False):
    s = murk.Scene.load(str(ROOT / scene_file), list(overrides))
    r = murk.render(s, threads=threads, passes=passes)
    out = {"beauty": np.asarray(r.beauty, dtype=np.float64)}
    if passes:
        for k in ("volume_direct", "volume_indirect"):
            out[k] = np.asarray(r.passes[k], dtype=np.float64)
    out["settings"] = r.settings
    return out


def cached_reference(name, scene_file, overrides, spp, seed, threads, cache):
    """One path render with its volume layers, cached as .npz by scene text, overrides, spp, seed, murk version."""
    key = hashlib.sha256(json.dumps([(ROOT / scene_file).read_text(), list(overrides), spp, seed,
                                     murk.version]).encode()).hexdigest()[:16]
    path = cache / f"{name}-path-{spp}-{seed}-{key}.npz"
    if path.exists():
        z = np.load(path)
        return {k: z[k] for k in z.files}
    ov = list(overrides) + ['render.integrator="path"', f"render.spp={spp}", f"render.seed={seed}"]
    r = render(scene_file, ov, threads, passes=True)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, beauty=r["beauty"], volume_direct=r["volume_direct"],
                        volume_indirect=r["volume_indirect"])
    tmp.replace(path)
    return r


def mean_se(samples):
    """Mean over the first axis and the standard error of that mean."""
    a = np.asarray(samples, dtype=np.float64)
    n = a.shape[0]
    m = a.mean(axis=0)
    se = a.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full_like(m, np.nan)
    return m, se


def blocks(img, grid):
    """Mean of img (H, W) over a grid x grid lattice of blocks: (grid, grid), and pixel counts."""
    h, w = img.shape
    ys = np.linspace(0, h, grid + 1).round().astype(int)
    xs = np.linspace(0, w, grid + 1).round().astype(int)
    out = np.zeros((grid, grid))
    for i in range(grid):
        for j in range(grid):
            out[i, j] = img[ys[i]:ys[i + 1], xs[j]:xs[j + 1]].mean()
    return out


def check_scene(name, scene_file, overrides, args, cache, extra_photon):
    t0 = time.perf_counter()
    refs = [cached_reference(name, scene_file, overrides, args.ref_spp, 9000 + k, args.threads, cache)
            for k in range(args.ref_seeds)]
    ph_ov = list(overrides) + ['render.integrator="photon"'] + list(extra_photon)
    t1 = time.perf_counter()
    phs = [render(scene_file, ph_ov + [f"render.seed={100 + k}"], args.threads, passes=True)
           for k in range(args.photon_seeds)]
    t2 = time.perf_counter()
    settings = phs[0]["settings"]
    ref_l = np.array([luminance(r["beauty"]) for r in refs])
    vol_l = np.array([luminance(r["volume_direct"] + r["volume_indirect"]) for r in refs]).mean(axis=0)
    ph_l = np.array([luminance(p["beauty"]) for p in phs])
    ref_mean_img = ref_l.mean(axis=0)
    share = vol_l / np.maximum(ref_mean_img, 1e-12)
    medium = share >= args.medium_share

    def rel(ph_vals, ref_vals):
        (pm, ps), (rm, rs) = mean_se(ph_vals), mean_se(ref_vals)
        return (pm / rm - 1.0), math.sqrt((ps / rm) ** 2 + (pm * rs / rm ** 2) ** 2), pm, rm

    img = rel(ph_l.mean(axis=(1, 2)), ref_l.mean(axis=(1, 2)))
    rec = {"scene": name, "file": scene_file, "overrides": list(overrides), "photon_settings": settings,
           "photon_seeds": args.photon_seeds, "ref_seeds": args.ref_seeds, "ref_spp": args.ref_spp,
           "image": {"rel": img[0], "se": img[1], "photon": img[2], "path": img[3]},
           "wall_s_references": t1 - t0, "wall_s_photon": t2 - t1,
           "medium_pixels": int(medium.sum()), "pixels": int(medium.size)}
    if medium.any():
        med = rel(ph_l[:, medium].mean(axis=1), ref_l[:, medium].mean(axis=1))
        rec["medium"] = {"rel": med[0], "se": med[1], "photon": med[2], "path": med[3]}
        # Which layer the medium's difference comes from: each layer's photon - path difference over the
        # medium pixels, as a fraction of the path total there (they add up to the medium row).
        for layer in ("volume_direct", "volume_indirect"):
            pl = np.array([luminance(p[layer])[medium].mean() for p in phs])
            rl = np.array([luminance(r[layer])[medium].mean() for r in refs])
            (pm, ps), (rm, rs) = mean_se(pl), mean_se(rl)
            rec["medium"][layer] = {"rel_of_total": (pm - rm) / med[3], "se": math.hypot(ps, rs) / med[3],
                                    "photon": pm, "path": rm}
    else:
        rec["medium"] = None
    # Blocks: medium share of the block's reference radiance.
    bshare = blocks(vol_l, args.grid) / np.maximum(blocks(ref_mean_img, args.grid), 1e-12)
    bph = np.array([blocks(x, args.grid) for x in ph_l])
    bref = np.array([blocks(x, args.grid) for x in ref_l])
    pm, ps = mean_se(bph)
    rm, rs = mean_se(bref)
    brel = pm / np.maximum(rm, 1e-12) - 1.0
    bse = np.sqrt((ps / np.maximum(rm, 1e-12)) ** 2 + (pm * rs / np.maximum(rm, 1e-12) ** 2) ** 2)
    bmed = (bshare >= args.medium_share) & (rm > 1e-6)
    rec["blocks"] = []
    for i in range(args.grid):
        for j in range(args.grid):
            if bmed[i, j]:
                rec["blocks"].append({"row": i, "col": j, "rel": float(brel[i, j]), "se": float(bse[i, j]),
                                      "share": float(bshare[i, j])})
    rec["medium_blocks"] = len(rec["blocks"])
    rec["blocks_over_3pct"] = sum(1 for b in rec["blocks"] if abs(b["rel"]) - 2 * b["se"] > 0.03)
    rec["worst_block"] = max(rec["blocks"], key=lambda b: abs(b["rel"])) if rec["blocks"] else None
    ok_img = abs(img[0]) - 2 * img[1] <= 0.01
    ok_med = rec["medium"] is None or abs(rec["medium"]["rel"]) - 2 * rec["medium"]["se"] <= 0.01
    rec["meets_1pct"] = bool(ok_img and ok_med)
    rec["meets_3pct_regions"] = rec["blocks_over_3pct"] == 0
    return rec


def pct(x, se):
    return f"{100 * x:+6.2f}±{100 * se:4.2f}%"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", action="append", help="scene name (repeatable); default all: "
                    + ", ".join(s[0] for s in SCENES))
    ap.add_argument("--ref-spp", type=int, default=1024, help="spp of each path reference (default 1024)")
    ap.add_argument("--ref-seeds", type=int, default=4, help="independent path references (default 4)")
    ap.add_argument("--photon-seeds", type=int, default=8, help="photon renders at default settings (default 8)")
    ap.add_argument("--grid", type=int, default=8, help="blocks per side (default 8)")
    ap.add_argument("--medium-share", type=float, default=0.5,
                    help="volume share of radiance for a medium pixel or block (default 0.5)")
    ap.add_argument("--photon-set", action="append", default=[], help="extra override for the photon renders")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cache", type=pathlib.Path, default=ROOT / "out" / "bias_check")
    ap.add_argument("--json", type=pathlib.Path, help="also write every number as JSON")
    args = ap.parse_args()
    names = {s[0] for s in SCENES}
    for n in args.scene or []:
        if n not in names:
            sys.exit(f"bias_check.py: unknown scene {n!r} (one of {', '.join(sorted(names))})")
    todo = [s for s in SCENES if not args.scene or s[0] in args.scene]
    recs = []
    print(f"photon at defaults ({args.photon_seeds} seeds) vs path ({args.ref_seeds} x {args.ref_spp} spp); "
          f"{args.grid}x{args.grid} blocks, medium share >= {args.medium_share}"
          + (f"; photon settings {' '.join(args.photon_set)}" if args.photon_set else ""))
    print(f"{'scene':26} {'image':>15} {'medium':>15} {'(direct':>15} {'+ indirect)':>15} {'worst block':>22} "
          f"{'>3%':>6}  target")
    for name, f, ov, _what in todo:
        rec = check_scene(name, f, ov, args, args.cache, args.photon_set)
        recs.append(rec)
        med = pct(rec["medium"]["rel"], rec["medium"]["se"]) if rec["medium"] else "-"
        lay = [pct(rec["medium"][k]["rel_of_total"], rec["medium"][k]["se"]) if rec["medium"] else "-"
               for k in ("volume_direct", "volume_indirect")]
        wb = rec["worst_block"]
        worst = f"({wb['row']},{wb['col']}) {pct(wb['rel'], wb['se'])}" if wb else "-"
        verdict = ("1%: yes" if rec["meets_1pct"] else "1%: NO") + (", 3%: yes" if rec["meets_3pct_regions"]
                                                                     else ", 3%: NO")
        print(f"{name:26} {pct(rec['image']['rel'], rec['image']['se']):>15} {med:>15} {lay[0]:>15} {lay[1]:>15} {worst:>22} "
              f"{rec['blocks_over_3pct']:>2}/{rec['medium_blocks']:<3}  {verdict}", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(recs, indent=1, default=float) + "\n")


if __name__ == "__main__":
    main()
