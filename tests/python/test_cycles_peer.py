"""bench/cycles/murk2cycles.py against a closed form, with Blender's Cycles (bpy).

Skipped unless a Python with `bpy` is found: $MURK_BPY_PYTHON, else
bench/peers/.venv-cycles/bin/python (bench/peers/install.sh makes it), else
this interpreter if it imports bpy. CI has none of them (bpy is a 373 MB
wheel and is not in python/requirements-dev.txt).

The emitting-absorbing slab of bench/cycles/check.py (20 voxels, optical
depth 1, eps / sigma_t = 2): L = eps / sigma_t (1 - exp(-tau / cos theta))
per pixel. The converter's Cycles image must match it to 0.3 % inside the
slab (Cycles' noise there is ~1e-5), and the same render without the
converter's padding of the grids must read low (Cycles clips murk's
trilinear ramp at the slab's faces: -0.48 %), so the check can tell.
"""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

SCRIPT = r"""
import json, math, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import check as ck, murk2cycles as mc
out = __import__("pathlib").Path(sys.argv[2])
h, n = 0.05, (40, 40, 20)
vdb = out / "slab.vdb"
ck.write_slab(vdb, h, n, x0=-20)
sc = ck.slab_scene(vdb, 1.0, 0.0, 2.0, depth=1, res=(32, 24), fov=10.0)
sc["camera"]["position"], sc["camera"]["look_at"] = [0.0, 1.0, 6.0], [0.0, 1.0, 0.0]
p = out / "slab.json"
json.dump(sc, open(p, "w"))
cf = ck.slab_closed_form(sc, h, n[2], 1.0, np.array([1.0, 0.6, 0.3]) * 2.0)
res = {}
for pad in (True, False):
    mc.build(p, pad_grids=pad, cache_dir=out / "grids")
    mc.render(str(out / "c.exr"), 8, 1)
    img = mc.read_exr(out / "c.exr")
    res[str(pad)] = (img.reshape(-1, 3).mean(0) / cf.reshape(-1, 3).mean(0)).tolist()
print("RATIOS " + json.dumps(res))
"""


def bpy_python():
    cands = [os.environ.get("MURK_BPY_PYTHON"), str(ROOT / "bench" / "peers" / ".venv-cycles" / "bin" / "python")]
    for c in cands:
        if c and os.access(c, os.X_OK):
            return c
    try:
        import bpy  # noqa: F401
        return sys.executable
    except ImportError:
        return None


def test_cycles_emitting_slab_matches_closed_form(tmp_path):
    py = bpy_python()
    if py is None:
        pytest.skip("no Python with bpy (Blender as a module): run bench/peers/install.sh or set MURK_BPY_PYTHON; "
                    "CI does not install it")
    r = subprocess.run([py, "-c", SCRIPT, str(ROOT / "bench" / "cycles"), str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    line = [x for x in r.stdout.splitlines() if x.startswith("RATIOS ")]
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    import json
    ratios = json.loads(line[0][len("RATIOS "):])
    for c in ratios["True"]:
        assert abs(c - 1) < 3e-3, ratios
    for c in ratios["False"]:
        assert c < 0.997, ratios      # without the padding Cycles loses part of the ramps
