#!/usr/bin/env python3
"""Check murk's `path` integrator against Mitsuba 3 (volpath, scalar_rgb).

For each check scene: two murk renders and two Mitsuba renders with
different seeds, at the same spp.  Reports per-channel image means with
standard errors, the z-score of the mean difference, and the RMSE between the
two averaged images against the RMSE that noise alone would give.

Standard errors come from the per-pixel difference of the two renders of the
same renderer: pixels are independent, so var(image mean of one render) =
var_pixels(A - B) / (2 N).  Exit status 1 if any scene/channel has
|murk - mitsuba| > 4 * SE + 1% of the Mitsuba mean.

Usage:  .venv-mi/bin/python check.py [--spp N] [--scale F] [SCENE ...]
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import murk2mitsuba  # noqa: E402

MURK = os.environ.get("MURK", os.path.join(HERE, "..", "..", "build", "tools", "murk"))
DEFAULT_SCENES = ["fog", "glass", "inside", "cloud", "cloud_xf", "blocks", "furnace", "schlick", "fogfloor"]


def ensure_inputs():
    os.makedirs(os.path.join(HERE, "out"), exist_ok=True)
    vdb = os.path.join(HERE, "out", "cloud48.vdb")
    if not os.path.exists(vdb):
        subprocess.run([MURK, "gen-cloud", vdb, "--resolution", "48"], check=True)
    blocks = os.path.join(HERE, "out", "blocks.vdb")
    if not os.path.exists(blocks):
        subprocess.run([sys.executable, os.path.join(HERE, "make_blocks_vdb.py"), blocks], check=True)


def render_murk(scene, out, spp, seed):
    sys.path.insert(0, os.path.join(HERE, "..", "peers"))
    from murkpkg import runs_for  # murk.runs, measuring MURK

    runs = runs_for(MURK)
    runs.render(scene, out, runs.set_args({"render.spp": spp, "render.seed": seed, "render.integrator": "path"}),
                threads=2)
    import mitsuba as mi
    return np.array(mi.Bitmap(out), dtype=np.float64)[..., :3]


def stats(a, b):
    """Mean image of two renders, per-channel mean, SE of that mean, pixel var of one render."""
    n = a.shape[0] * a.shape[1]
    d = (a - b).reshape(-1, 3)
    var_pix = d.var(axis=0) / 2.0             # per-pixel variance of one render
    mean = ((a + b) / 2).reshape(-1, 3).mean(axis=0)
    se = np.sqrt(var_pix / (2 * n))           # SE of the mean of the 2-render average
    return (a + b) / 2, mean, se, var_pix


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="*", default=DEFAULT_SCENES)
    ap.add_argument("--spp", type=int, default=None, help="override the scenes' spp")
    ap.add_argument("--json", default=os.path.join(HERE, "out", "results.json"))
    a = ap.parse_args()

    if not os.access(MURK, os.X_OK):
        sys.exit(f"check.py: murk binary not found at {MURK} (build it, or set MURK=/path/to/murk)")
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    print("murk:", subprocess.run([MURK, "--version"], capture_output=True, text=True).stdout.strip(),
          "| mitsuba:", mi.__version__, "scalar_rgb")
    ensure_inputs()
    results = []
    failed = False
    hdr = f"{'scene':10s} ch {'murk':>10s} {'±se':>8s} {'mitsuba':>10s} {'±se':>8s} {'diff%':>7s} {'z':>6s}  {'rmse':>8s} {'noise':>8s} ok"
    print(hdr)
    print("-" * len(hdr))
    for name in a.scenes:
        path = name if name.endswith(".json") else os.path.join(HERE, "scenes", name + ".json")
        tag = os.path.splitext(os.path.basename(path))[0]
        with open(path) as f:
            spp = a.spp or int(json.load(f).get("render", {}).get("spp", 16))
        t0 = time.time()
        try:
            mi1 = murk2mitsuba.render(path, spp=spp, seed=1)
            mi2 = murk2mitsuba.render(path, spp=spp, seed=2)
        except murk2mitsuba.Unsupported as e:
            print(f"{tag:10s} unsupported: {e}")
            failed = True
            continue
        t1 = time.time()
        try:
            mk1 = render_murk(path, os.path.join(HERE, "out", f"{tag}.murk1.exr"), spp, 1)
            mk2 = render_murk(path, os.path.join(HERE, "out", f"{tag}.murk2.exr"), spp, 2)
        except (OSError, subprocess.CalledProcessError) as e:
            print(f"{tag:10s} murk render failed: {e}")
            failed = True
            continue
        t2 = time.time()
        mi.Bitmap(((mi1 + mi2) / 2).astype(np.float32)).write(os.path.join(HERE, "out", f"{tag}.mitsuba.exr"))
        img_k, mean_k, se_k, vk = stats(mk1, mk2)
        img_m, mean_m, se_m, vm = stats(mi1, mi2)
        diff = mean_k - mean_m
        se = np.sqrt(se_k ** 2 + se_m ** 2)
        z = diff / np.where(se > 0, se, 1e-30)
        rmse = np.sqrt(((img_k - img_m) ** 2).reshape(-1, 3).mean(axis=0))
        # expected RMSE between two 2-render averages from noise alone
        noise = np.sqrt(vk / 2 + vm / 2)
        ok = np.abs(diff) <= 4 * se + 0.01 * np.abs(mean_m)
        for c in range(3):
            rel = 100 * diff[c] / mean_m[c] if mean_m[c] != 0 else float("nan")
            print(f"{tag:10s} {'rgb'[c]}  {mean_k[c]:10.5f} {se_k[c]:8.5f} {mean_m[c]:10.5f} {se_m[c]:8.5f} "
                  f"{rel:+7.2f} {z[c]:+6.2f}  {rmse[c]:8.5f} {noise[c]:8.5f} {'yes' if ok[c] else 'NO'}")
        print(f"{'':10s}    (spp {spp}, {mk1.shape[1]}x{mk1.shape[0]}, mitsuba {t1 - t0:.1f} s, murk {t2 - t1:.1f} s)")
        failed |= not ok.all()
        results.append({"scene": tag, "spp": spp, "murk_mean": mean_k.tolist(), "murk_se": se_k.tolist(),
                        "mitsuba_mean": mean_m.tolist(), "mitsuba_se": se_m.tolist(),
                        "z": z.tolist(), "rmse": rmse.tolist(), "noise_rmse": noise.tolist(),
                        "ok": bool(ok.all())})
        sys.stdout.flush()
    with open(a.json, "w") as f:
        json.dump(results, f, indent=1)
    print("FAIL" if failed else "PASS")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
