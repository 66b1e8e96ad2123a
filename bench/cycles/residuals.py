#!/usr/bin/env python3
"""Experiments on the emit-scatter residual between murk and Cycles (issue #13).

    bench/peers/.venv-cycles/bin/python bench/cycles/residuals.py [--only depth,steprate,passes] [--spp 64]

emit-scatter (bench/cycles/check.py) is an emitting, scattering slab (albedo 2/3)
over a floor: nearly all its light is multiply scattered fire. The experiments:
  depth     murk path at max_depth 16 and 64, Cycles at bounces 15 and 63 (the converter's
            M -> M - 1), the same seeds: the depth-16 render is a prefix of the depth-64 one
            (same random numbers until the path is cut), so their paired difference is the
            light of paths with more than 16 scattering events, with little noise.
  steprate  Cycles at volume step rate 0.25 (and max steps 4096) against 1: its ray marching.
  passes    murk photon with render.progressive.passes 1, 4 and 16 at the same total spp: whether
            its excess is kernel bias that shrinks as the radius does.
Results: bench/cycles/out/residuals.json; --report prints them.
"""
import argparse
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import check as ck  # noqa: E402  (imports bpy)

OUT = ck.OUT / "residuals"


def scene_file(name, sc):
    OUT.mkdir(parents=True, exist_ok=True)
    p = OUT / f"{name}.json"
    json.dump(sc, open(p, "w"), indent=1)
    return p


def renders(kind, name, sc, spp, seeds, murk, sets=(), cycles_kw=None):
    """Images of one variant, one per seed."""
    p = scene_file(name, sc)
    imgs, secs = [], []
    for s in seeds:
        out = OUT / f"{name}-{kind}-{s}.exr"
        if kind == "cycles":
            img, t, _ = ck.cycles_render(p, out, spp, s, **(cycles_kw or {}))
        else:
            img, t = murk.render(p, out, spp, s, kind, sets)
        imgs.append(img)
        secs.append(t)
    m, se = ck.stats(*imgs)
    # The spread of the renders' own means: unlike se (from the pixels' spread) it sees noise that is
    # correlated across pixels, as a photon map's is; with few renders it is itself rough.
    per = np.array([i.reshape(-1, 3).mean(0) for i in imgs])
    se_seeds = per.std(0, ddof=1) / np.sqrt(len(imgs)) if len(imgs) > 1 else np.zeros(3)
    print(f"{name} {kind} {' '.join(sets)}: mean {np.array2string(m, precision=5)} +- "
          f"{' '.join(f'{x:.2g}' for x in se)} ({', '.join(f'{x:.0f} s' for x in secs)})", flush=True)
    return imgs, {"mean": m.tolist(), "se": se.tolist(), "se_seeds": se_seeds.tolist(), "per_seed": per.tolist(),
                  "seconds": secs, "spp": spp, "seeds": list(seeds),
                  "sets": list(sets), "cycles_kw": {k: str(v) for k, v in (cycles_kw or {}).items()}}


def paired(a, b):
    """Mean of b - a over paired renders (same seeds) and its standard error."""
    return ck.stats(*[y - x for x, y in zip(a, b)])


def rel(d, ref):
    return (np.array(d) / np.array(ref)).tolist()


def difference(a, b):
    """Mean of result a minus result b, and the standard error of that difference."""
    d = np.array(a["mean"]) - np.array(b["mean"])
    return d, np.sqrt(np.array(a["se"]) ** 2 + np.array(b["se"]) ** 2)


def exp_depth(murk, args, R):
    seeds = args.seed_list
    res = {}
    im = {}
    for D in (16, 64):
        sc = ck.emit_scatter_scene(depth=D)
        for kind in ("murk-path", "cycles", "murk-photon"):
            k = {"murk-path": "path", "cycles": "cycles", "murk-photon": "photon"}[kind]
            spp = args.photon_spp if kind == "murk-photon" else args.spp
            im[(kind, D)], res[f"{kind} depth {D}"] = renders(k, f"emit-scatter-d{D}", sc, spp, seeds, murk)
    for kind in ("murk-path", "cycles", "murk-photon"):
        d, se = paired(im[(kind, 16)], im[(kind, 64)])
        ref = res[f"{kind} depth 64"]["mean"]
        res[f"{kind}: depth 64 - depth 16"] = {"diff": d.tolist(), "se": se.tolist(), "rel": rel(d, ref)}
        print(f"{kind}: depth 64 - 16 = {np.array2string(d, precision=5)} +- {np.array2string(se, precision=2)} "
              f"(rel {np.array2string(np.array(rel(d, ref)), precision=4)})", flush=True)
    for D in (16, 64):
        for kind in ("murk-path", "murk-photon"):
            a, b = res[f"{kind} depth {D}"], res[f"cycles depth {D}"]
            d, se = difference(a, b)
            z = d / se
            res[f"{kind} - cycles, depth {D}"] = {"rel": rel(d, b["mean"]), "z": z.tolist()}
            print(f"depth {D}: {kind} - cycles rel {np.array2string(np.array(rel(d, b['mean'])), precision=4)} "
                  f"z {np.array2string(z, precision=2)}", flush=True)
    R["depth"] = res


def exp_steprate(murk, args, R):
    seeds = args.seed_list
    res = {}
    im = {}
    sc = ck.emit_scatter_scene(depth=args.depth)
    for rate, steps in ((1.0, 1024), (0.25, 4096)):
        im[rate], res[f"cycles step rate {rate}"] = renders("cycles", f"emit-scatter-d{args.depth}", sc, args.spp,
                                                            seeds, murk, cycles_kw=None if rate == 1.0 else
                                                            {"step_rate": rate, "max_steps": steps})
    # Independent random numbers only if Cycles' pattern does not depend on the step: treat as independent.
    a, b = res["cycles step rate 1.0"], res["cycles step rate 0.25"]
    d, se = difference(b, a)
    res["rate 0.25 - rate 1"] = {"diff": d.tolist(), "se": se.tolist(), "rel": rel(d, a["mean"])}
    print(f"cycles step rate 0.25 - 1: rel {np.array2string(np.array(rel(d, a['mean'])), precision=4)} "
          f"z {np.array2string(d / se, precision=2)}", flush=True)
    R["steprate"] = res


def exp_passes(murk, args, R):
    seeds = args.seed_list
    res = {}
    sc = ck.emit_scatter_scene(depth=args.depth)
    for passes in args.passes:
        spp = max(1, args.spp // passes)
        _, res[f"photon passes {passes}"] = renders("photon", f"emit-scatter-d{args.depth}", sc, spp, seeds, murk,
                                                    sets=(f"render.progressive.passes={passes}",))
    R["passes"] = res


def fireball_scene(res):
    sc = json.load(open(ck.ROOT / "scenes" / "fireball.json"))
    sc["media"][0]["file"] = str(ck.ROOT / "scenes" / "generated" / "fireball.vdb")
    del sc["media"][0]["velocity"]
    sc["camera"].pop("shutter", None)  # the static fireball
    sc["camera"]["resolution"] = list(res)
    return sc


def exp_fireball(murk, args, R):
    """scenes/fireball.json (no velocity, as check.py's fireball): a murk path reference of many
    samples at 40 x 30 (the image mean does not depend on the resolution: box pixels), murk photon
    at 40 x 30 with 1 and 4 progressive passes, and Cycles at 160 x 120 (check.py's renders)."""
    seeds = args.seed_list
    res = {}
    sc = fireball_scene((40, 30))
    _, res["murk-path reference"] = renders("path", "fireball-40", sc, args.fireball_path_spp, seeds, murk)
    _, res["murk-photon"] = renders("photon", "fireball-40", sc, 64, seeds, murk)
    _, res["murk-photon passes 4"] = renders("photon", "fireball-40", sc, 16, seeds, murk,
                                             sets=("render.progressive.passes=4",))
    _, res["cycles 160x120"] = renders("cycles", "fireball-160", fireball_scene((160, 120)), 64, (1, 2), murk,
                                       cycles_kw={"blackbody": "murk", "step_rate": 1.0})
    ref = res["murk-path reference"]
    for k in ("murk-photon", "murk-photon passes 4", "cycles 160x120"):
        d = np.array(res[k]["mean"]) - np.array(ref["mean"])
        z = d / np.sqrt(np.array(res[k]["se"]) ** 2 + np.array(ref["se"]) ** 2)
        res[f"{k} - reference"] = {"rel": rel(d, ref["mean"]), "z": z.tolist()}
        print(f"fireball: {k} - path reference rel {np.array2string(np.array(rel(d, ref['mean'])), precision=4)} "
              f"z {np.array2string(z, precision=2)}", flush=True)
    R["fireball"] = res


EXPS = {"depth": exp_depth, "steprate": exp_steprate, "passes": exp_passes, "fireball": exp_fireball}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--murk", default=str(ck.ROOT / "build" / "tools" / "murk"))
    ap.add_argument("--only", default=",".join(EXPS))
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--photon-spp", type=int, default=16, help="murk photon's spp in the depth experiment")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--depth", type=int, default=16, help="max_depth of the steprate and passes experiments")
    ap.add_argument("--passes", default="1,4,16")
    ap.add_argument("--fireball-path-spp", type=int, default=1024)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args()
    rp = ck.OUT / "residuals.json"
    if args.report:
        print(json.dumps(json.load(open(rp)), indent=1))
        return
    args.seed_list = [int(x) for x in args.seeds.split(",")]
    args.passes = [int(x) for x in args.passes.split(",")]
    murk = ck.Murk(args.murk, args.threads)
    R = json.load(open(rp)) if rp.exists() else {}
    for e in args.only.split(","):
        EXPS[e](murk, args, R)
        json.dump(R, open(rp, "w"), indent=1)
    print(f"wrote {rp}")


if __name__ == "__main__":
    main()
