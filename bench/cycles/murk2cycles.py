#!/usr/bin/env python3
"""Convert a murk scene (JSON, format 1.1) to a Blender Cycles scene (bpy) and render it.

Runs under bench/peers/.venv-cycles/bin/python (bpy 4.5, installed by
bench/peers/install.sh). Supported subset: camera (fov, resolution,
shutter); point / quad / directional / environment lights; diffuse /
mirror / glass materials; sphere / quad / box shapes; homogeneous media
(bounded box or all of space) and vdb media with isotropic or hg phase
(schlick only with schlick_as_hg: HG of the same mean cosine), emission
(colour or blackbody) and velocity motion blur; render.max_depth. Anything
else raises Unsupported rather than rendering something with another
meaning. Conventions and their checks: docs/checking-against-cycles.md.

  * camera: sensor_fit VERTICAL, angle_y = fov; box pixel filter of width 1
    (murk's box over the pixel square).
  * max_depth M -> every Cycles bounce limit M - 1 (Cycles counts bounces
    after the first hit; its 0 is direct light only). M = 0 cannot be
    expressed (Cycles always does direct light): refused.
  * quad light -> an emissive mesh quad (Emission shader, strength 1,
    colour = radiance) that is black on its back face (Backfacing), so it
    is opaque and one-sided like murk's. directional -> sun with angle 0,
    strength = irradiance. point -> point light of radius 0 with power
    4 pi I [W] (Cycles' point light of power P has intensity P / (4 pi)
    W/sr). environment -> world Background, strength 1.
  * diffuse -> Diffuse BSDF (roughness 0); mirror -> Glossy BSDF roughness
    0; glass -> Glass BSDF roughness 0. sphere -> a smooth-shaded UV
    sphere (SPHERE_SEGMENTS) with its vertices pushed out so that its
    faces' mean radius matches.
  * media: sigma_s -> Volume Scatter (colour sigma_s / max sigma_s, density
    max sigma_s * rho); sigma_a -> Volume Absorption (colour
    1 - sigma_a / max sigma_a, density max sigma_a * rho); rho = density
    grid * density_scale (trilinear, 'linear' interpolation). Emission ->
    Emission shader in the volume output, strength G * scale: Cycles'
    volume emission is per unit length and not multiplied by density, as
    murk's eps. Blackbody: murk's b(T) (Planck x CIE 1931 -> Rec.709,
    luminance 1), rebuilt here in Python from src/media/cie1931_cmf.inc
    and put into a 32-stop colour ramp over the scene's temperature range
    ('murk'), or Cycles' own Blackbody node ('cycles', see the docs for
    how they differ).
  * velocity: the volume's velocity grid (unit SECOND, scale), render fps
    1 so one frame is one second, shutter = close - open frames centred
    (CENTER), starting (START, open = 0) or ending (END, close = 0) on the
    frame; other shutters are refused.
  * settings: no denoising, no adaptive sampling, no clamping, light
    threshold 0, filter glossy 0, caustics on, Standard view transform,
    linear float EXR, light tree on (Cycles' default).

As a module: build(scene_path, ...) sets up the current bpy scene and
returns info; render(out, spp, seed) renders it. As a script:
  murk2cycles.py SCENE.json OUT.exr [--spp 16,64] [--seed 0] [--threads 2] [--set KEY=VALUE ...]
prints one JSON line per render with its times (the first render of a
process includes scene sync; later ones reuse it: persistent data).
"""
import argparse
import importlib.util
import json
import math
import os
import pathlib
import resource
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]

import bpy  # noqa: E402

# bpy ships openvdb and OpenImageIO Python modules of its own.
_BPY_SITE = pathlib.Path(importlib.util.find_spec("bpy").origin).parent / \
    f"{bpy.app.version[0]}.{bpy.app.version[1]}" / "python" / "lib" / "python3.11" / "site-packages"
if str(_BPY_SITE) not in sys.path:
    sys.path.append(str(_BPY_SITE))

SPHERE_SEGMENTS = (256, 128)
RAMP_STOPS = 32          # Blender's colour ramps hold at most 32 stops
# Half-voxel shift of VDB objects (see build()); 0 only for the experiment that measures it.
GRID_SHIFT = float(os.environ.get("MURK2CYCLES_GRID_SHIFT", "1"))
FACE_NUDGE = 1e-4        # as bench/mitsuba/murk2mitsuba.py


class Unsupported(Exception):
    pass


# ---------------------------------------------------------------- small helpers

def vec3(x, name="value"):
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, (int, float)):
        return [float(x)] * 3
    if isinstance(x, list) and len(x) == 3:
        return [float(v) for v in x]
    raise Unsupported(f"{name}: expected a number or [r,g,b], got {x!r}")


def normalize(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def murk_transform(t, name="transform"):
    """4x4 matrix (column vectors) of a murk transform object (M = T R S)."""
    if t is None:
        return np.eye(4)
    if "matrix" in t:
        if set(t) - {"matrix"}:
            raise Unsupported(f"{name}: 'matrix' cannot be combined with other keys")
        return np.array(t["matrix"], float).reshape(4, 4)
    if set(t) - {"translate", "scale", "rotate"}:
        raise Unsupported(f"{name}: unknown keys {sorted(set(t) - {'translate', 'scale', 'rotate'})}")
    S = np.diag(vec3(t.get("scale", 1.0), name + ".scale") + [1.0])
    R = np.eye(4)
    if "rotate" in t:
        ax, ay, az, deg = [float(v) for v in t["rotate"]]
        a = normalize([ax, ay, az])
        th = math.radians(deg)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        R[:3, :3] = np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K
    T = np.eye(4)
    T[:3, 3] = vec3(t.get("translate", 0.0), name + ".translate")
    return T @ R @ S


def schlick_mean_cosine(k):
    c = np.linspace(-1, 1, 200001)
    p = (1 - k * k) / (2 * (1 - k * c) ** 2)
    return float(np.trapz(c * p, c))


# ---------------------------------------------------------------- murk's blackbody, in Python

_CMF = None
_XYZ_TO_RGB = np.array([[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]])
_LUM = np.array([0.2126, 0.7152, 0.0722])


def _cmf():
    global _CMF
    if _CMF is None:
        rows = []
        for line in open(ROOT / "src" / "media" / "cie1931_cmf.inc"):
            line = line.strip()
            if line.startswith("{"):
                rows.append([float(v) for v in line[1:line.index("}")].split(",")])
        _CMF = np.array(rows)
        if _CMF.shape != (471, 3):
            raise RuntimeError(f"src/media/cie1931_cmf.inc: expected 471 rows, read {_CMF.shape[0]}")
    return _CMF


def blackbody_murk(T, physical=False):
    """b(T) as src/media/blackbody.cpp computes it (docs/scene-format.md)."""
    if not T > 0:
        return np.zeros(3)
    lam = np.arange(360, 831, dtype=float)
    x = 1.438776877e-2 / (lam * 1e-9 * max(T, 30.0))
    with np.errstate(over="ignore"):
        B = np.where(x > 700, 0.0, 1.0 / ((lam * 1e-3) ** 5 * np.expm1(np.minimum(x, 700))))
    rgb = np.maximum(0.0, _XYZ_TO_RGB @ (B @ _cmf()))
    rgb = rgb / float(_LUM @ rgb)
    return rgb * (T / 6500.0) ** 4 if physical else rgb


# ---------------------------------------------------------------- bpy scene building

def _link(nt, a, b):
    nt.links.new(a, b)


def _value(nt, v):
    n = nt.nodes.new("ShaderNodeValue")
    n.outputs[0].default_value = float(v)
    return n.outputs[0]


def _math(nt, op, a, b=None):
    n = nt.nodes.new("ShaderNodeMath")
    n.operation = op
    for i, x in enumerate((a, b)):
        if x is None:
            continue
        if isinstance(x, (int, float)):
            n.inputs[i].default_value = float(x)
        else:
            _link(nt, x, n.inputs[i])
    return n.outputs[0]


def _new_material(name):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    out.target = "CYCLES"
    return m, nt, out


def _surface_material(name, d):
    m, nt, out = _new_material(name)
    t = d.get("type", "diffuse")
    if t == "diffuse":
        b = nt.nodes.new("ShaderNodeBsdfDiffuse")
        b.inputs["Color"].default_value = vec3(d.get("albedo", 0.5), name) + [1]
        b.inputs["Roughness"].default_value = 0.0
    elif t == "mirror":
        b = nt.nodes.new("ShaderNodeBsdfGlossy")
        b.distribution = "GGX"
        b.inputs["Color"].default_value = vec3(d.get("reflectance", 1.0), name) + [1]
        b.inputs["Roughness"].default_value = 0.0
    elif t == "glass":
        b = nt.nodes.new("ShaderNodeBsdfGlass")
        b.distribution = "GGX"
        b.inputs["Color"].default_value = (1, 1, 1, 1)
        b.inputs["Roughness"].default_value = 0.0
        b.inputs["IOR"].default_value = float(d.get("ior", 1.5))
    else:
        raise Unsupported(f"materials.{name}: type {t!r}")
    _link(nt, b.outputs[0], out.inputs["Surface"])
    return m


def _mesh_object(name, verts, faces, material, smooth=False):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(map(float, v)) for v in verts], [], faces)
    me.update()
    if smooth:
        me.shade_smooth()
    me.materials.append(material)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def _quad_geom(c, u, v):
    c, u, v = (np.array(vec3(x)) for x in (c, u, v))
    return [c, c + u, c + u + v, c + v], [(0, 1, 2, 3)]   # normal cross(u, v)


def _sphere_geom(center, radius):
    nu, nv = SPHERE_SEGMENTS
    r = radius   # vertices on the sphere; the faces lie inside by at most r (1 - cos(pi / nu)) ~ 1e-4 r
    verts = [(0, 0, r), (0, 0, -r)]
    for j in range(1, nv):
        th = math.pi * j / nv
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            verts.append((r * math.sin(th) * math.cos(ph), r * math.sin(th) * math.sin(ph), r * math.cos(th)))
    idx = lambda j, i: 2 + (j - 1) * nu + (i % nu)
    faces = []
    for i in range(nu):
        faces.append((0, idx(1, i), idx(1, i + 1)))
        faces.append((1, idx(nv - 1, i + 1), idx(nv - 1, i)))
    for j in range(1, nv - 1):
        for i in range(nu):
            faces.append((idx(j, i), idx(j + 1, i), idx(j + 1, i + 1), idx(j, i + 1)))
    return [np.array(v) + np.array(vec3(center)) for v in verts], faces


def _box_geom(lo, hi):
    lo, hi = np.array(vec3(lo)), np.array(vec3(hi))
    verts = [np.array([(hi if (k >> a) & 1 else lo)[a] for a in range(3)]) for k in range(8)]
    # outward faces (counter-clockwise seen from outside)
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return verts, faces


def _look_at_matrix(pos, target, up):
    f = normalize(np.array(target, float) - np.array(pos, float))
    r = normalize(np.cross(f, up))
    u = np.cross(r, f)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = r, u, -f, pos
    return M


def _frame_z(zaxis):
    """A rotation whose local +Z is zaxis."""
    z = normalize(zaxis)
    a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = normalize(np.cross(a, z))
    y = np.cross(z, x)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2] = x, y, z
    return M


def _to_blender_matrix(M):
    import mathutils
    return mathutils.Matrix([list(map(float, row)) for row in M])


def _clear_faces(scene, bmin, bmax, name):
    """A bounded homogeneous medium's box with an opaque quad on one of its
    faces (fog-glass: the floor at the fog's min.y) is extended by FACE_NUDGE
    behind the quad, as for Mitsuba: Cycles' volume stack would otherwise have
    two coincident surfaces to order (see docs/checking-against-cycles.md)."""
    bmin, bmax = bmin.copy(), bmax.copy()
    eps = FACE_NUDGE * float(np.max(bmax - bmin))
    tol = 1e-9 * max(1.0, float(np.abs(np.concatenate([bmin, bmax])).max()))
    mats = scene.get("materials", {})
    for i, sh in enumerate(scene.get("shapes", [])):
        if sh.get("type") != "quad":
            continue
        c, u, v = (np.array(vec3(sh[k], k)) for k in ("corner", "u", "v"))
        n = np.cross(u, v)
        a = int(np.argmax(np.abs(n)))
        if np.count_nonzero(np.abs(n) > tol * np.abs(n).max()) != 1:
            continue
        o = [b for b in range(3) if b != a]
        pts = np.array([c, c + u, c + v, c + u + v])
        qmin, qmax = pts.min(0), pts.max(0)
        for side, face in ((0, bmin[a]), (1, bmax[a])):
            if abs(c[a] - face) >= tol or not all(qmin[b] < bmax[b] and bmin[b] < qmax[b] for b in o):
                continue
            covers = all(qmin[b] <= bmin[b] + tol and qmax[b] >= bmax[b] - tol for b in o)
            opaque = mats.get(sh.get("material"), {"type": "diffuse"}).get("type") != "glass"
            if not (covers and opaque):
                raise Unsupported(f"shapes[{i}] lies on a face of {name}'s box without covering it opaquely")
            if side == 0:
                bmin[a] -= eps
            else:
                bmax[a] += eps
    return bmin, bmax


def _half_voxel(path, grid):
    """Index-to-world image of the index vector (1/2, 1/2, 1/2), as a 3-vector (linear part only)."""
    import openvdb
    g = openvdb.read(str(path), grid)
    o = np.array(g.transform.indexToWorld((0.0, 0.0, 0.0)))
    return 0.5 * (np.array(g.transform.indexToWorld((1.0, 1.0, 1.0))) - o)


# Value given to the voxels added around the active ones (_padded_vdb): 0 for every purpose of the
# image (a density of 1e-30 per unit length), but not the background, so they stay active.
PAD_VALUE = 1e-30


def _index_to_world(g):
    """The grid's index-to-world map as a 4x4 matrix (column vectors); refuses non-affine maps."""
    o = np.array(g.transform.indexToWorld((0.0, 0.0, 0.0)))
    A = np.eye(4)
    for k in range(3):
        e = [0.0, 0.0, 0.0]
        e[k] = 1.0
        A[:3, k] = np.array(g.transform.indexToWorld(tuple(e))) - o
    A[:3, 3] = o
    p = (3.0, 5.0, 7.0)
    if np.abs(np.array(g.transform.indexToWorld(p)) - (A @ np.array([*p, 1.0]))[:3]).max() > 1e-6 * (1 + np.abs(A).max()):
        raise Unsupported(f"grid {g.name}: non-affine index-to-world transform")
    return A


def _padded_vdb(path, scalar_grids, other_grids, cache_dir, xform=None):
    """A copy of the VDB file for Cycles, whose scalar grids have one more layer of active voxels
    (value PAD_VALUE) around their active voxels, 26-connected.

    Cycles renders a volume only inside a mesh it builds around the active voxels, about the
    cells [i - 1/2, i + 1/2] of index space; the trilinear ramp between the last active voxel
    and the background, which murk renders, lies partly outside. Measured on emit-slab (a slab
    20 voxels thick): without the padding Cycles reads 0.5 % low against the closed form, with it
    1.0000 (docs/checking-against-cycles.md).

    xform (4x4, column vectors): murk's medium transform, baked into every grid's own transform
    together with the half-voxel shift (Cycles puts a voxel's value at the centre of the index
    cell [i, i + 1]; OpenVDB and murk at the index point i), so that Cycles' object is the
    identity; vec3 (velocity) values are mapped by its linear part, as murk does. Measured: with
    the Cornell room's transform (scale 0.55) on the Cycles object instead, Cycles read 2.5 %
    low against murk; baked into the grid, 0.4 % (docs/checking-against-cycles.md)."""
    import hashlib
    import openvdb
    st = os.stat(path)
    X = np.eye(4) if xform is None else np.asarray(xform, float)
    key = hashlib.sha256(f"{os.path.abspath(path)} {st.st_size} {st.st_mtime_ns} {sorted(scalar_grids)} "
                         f"{sorted(other_grids)} {PAD_VALUE} {GRID_SHIFT} {X.tolist()}".encode()).hexdigest()[:16]
    half = np.eye(4)
    half[:3, 3] = -0.5 * GRID_SHIFT

    def baked(g):
        return openvdb.createLinearTransform((X @ _index_to_world(g) @ half).T.tolist())
    out = pathlib.Path(cache_dir) / f"{pathlib.Path(path).stem}-padded-{key}.vdb"
    if out.exists():
        return out
    grids = []
    for name in sorted(scalar_grids):
        g = openvdb.read(str(path), name)
        if g.background != 0:
            raise Unsupported(f"{path}:{name}: background {g.background} != 0")
        lo, hi = g.evalActiveVoxelBoundingBox()
        lo = np.array(lo, int) - 1
        hi = np.array(hi, int) + 1
        a = np.zeros(tuple(hi - lo + 1), np.float32)
        g.copyToArray(a, ijk=tuple(int(v) for v in lo))
        act = a != 0
        grow = act.copy()
        for ax in range(3):                       # separable 3x3x3 dilation = 26-connected
            g2 = grow.copy()
            sl = [slice(None)] * 3
            sl[ax] = slice(1, None)
            sr = [slice(None)] * 3
            sr[ax] = slice(None, -1)
            g2[tuple(sl)] |= grow[tuple(sr)]
            g2[tuple(sr)] |= grow[tuple(sl)]
            grow = g2
        a[grow & ~act] = PAD_VALUE
        ng = openvdb.FloatGrid()
        ng.name = name
        ng.transform = baked(g)
        ng.copyFromArray(a, ijk=tuple(int(v) for v in lo), tolerance=0.0)
        grids.append(ng)
    for name in sorted(other_grids):
        g = openvdb.read(str(path), name)
        lo, hi = g.evalActiveVoxelBoundingBox()
        lo = np.array(lo, int)
        hi = np.array(hi, int)
        a = np.zeros((*(hi - lo + 1), 3), np.float32)
        g.copyToArray(a, ijk=tuple(int(v) for v in lo))
        a = (a.reshape(-1, 3) @ X[:3, :3].T).reshape(a.shape).astype(np.float32)
        ng = openvdb.Vec3SGrid()
        ng.name = name
        ng.transform = baked(g)
        # a vec3 tolerance: bpy 4.5's openvdb refuses a plain number for a Vec3SGrid
        ng.copyFromArray(a, ijk=tuple(int(v) for v in lo), tolerance=(0.0, 0.0, 0.0))
        grids.append(ng)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.vdb")
    openvdb.write(str(tmp), grids=grids)
    os.replace(tmp, out)
    return out


def _grid_range(path, grid):
    import openvdb
    g = openvdb.read(str(path), grid)
    lo, hi = g.evalMinMax()
    return float(min(lo, g.background)), float(max(hi, g.background))


def _volume_shader(nt, out, med, name, density=None, schlick_as_hg=False, emission=None):
    """Volume Scatter + Volume Absorption (+ Emission) into out's Volume input.
    density: socket of rho(x) (None: homogeneous 1)."""
    sa = np.array(vec3(med.get("sigma_a", 0.0), name + ".sigma_a"))
    ss = np.array(vec3(med.get("sigma_s", 1.0), name + ".sigma_s"))
    ph = med.get("phase") or {"type": "isotropic"}
    if ph["type"] == "isotropic":
        g = 0.0
    elif ph["type"] == "hg":
        g = float(ph["g"])
    elif ph["type"] == "schlick" and schlick_as_hg:
        g = schlick_mean_cosine(float(ph["k"]))
    else:
        raise Unsupported(f"{name}.phase: {ph['type']!r} has no Cycles equivalent (schlick_as_hg: HG of the same mean cosine)")
    shaders = []

    def dens(k):
        return _math(nt, "MULTIPLY", density, k) if density is not None else _value(nt, k)

    if ss.max() > 0:
        s = nt.nodes.new("ShaderNodeVolumeScatter")
        if "Phase" in s.inputs or hasattr(s, "phase"):
            s.phase = "HENYEY_GREENSTEIN"
        s.inputs["Color"].default_value = list(ss / ss.max()) + [1]
        _link(nt, dens(ss.max()), s.inputs["Density"])
        s.inputs["Anisotropy"].default_value = g
        shaders.append(s.outputs[0])
    if sa.max() > 0:
        a = nt.nodes.new("ShaderNodeVolumeAbsorption")
        a.inputs["Color"].default_value = list(1 - sa / sa.max()) + [1]
        _link(nt, dens(sa.max()), a.inputs["Density"])
        shaders.append(a.outputs[0])
    if emission is not None:
        shaders.append(emission)
    if not shaders:
        return
    acc = shaders[0]
    for s in shaders[1:]:
        add = nt.nodes.new("ShaderNodeAddShader")
        _link(nt, acc, add.inputs[0])
        _link(nt, s, add.inputs[1])
        acc = add.outputs[0]
    _link(nt, acc, out.inputs["Volume"])


def _attribute(nt, grid):
    a = nt.nodes.new("ShaderNodeAttribute")
    a.attribute_type = "GEOMETRY"
    a.attribute_name = grid
    return a.outputs["Fac"]


def _emission(nt, med, name, path, blackbody_mode):
    em = med.get("emission")
    if em is None:
        return None, None
    e = nt.nodes.new("ShaderNodeEmission")
    _link(nt, _math(nt, "MULTIPLY", _attribute(nt, em["grid"]), float(em.get("scale", 1.0))), e.inputs["Strength"])
    info = {"grid": em["grid"], "scale": float(em.get("scale", 1.0))}
    if "blackbody" in em:
        bb = em["blackbody"]
        bs, bo, phys = float(bb.get("scale", 1.0)), float(bb.get("offset", 0.0)), bool(bb.get("physical", False))
        T = _math(nt, "MULTIPLY_ADD", _attribute(nt, bb["grid"]), bs)
        T.node.inputs[2].default_value = bo
        if blackbody_mode == "cycles":
            b = nt.nodes.new("ShaderNodeBlackbody")
            _link(nt, T, b.inputs["Temperature"])
            col = b.outputs[0]
            if phys:
                raise Unsupported(f"{name}.emission.blackbody.physical with Cycles' own Blackbody node")
            info["blackbody"] = "Cycles Blackbody node"
        else:
            glo, ghi = _grid_range(path, bb["grid"])
            t0, t1 = sorted((glo * bs + bo, ghi * bs + bo))
            if t1 <= t0:
                t1 = t0 + 1.0
            ramp = nt.nodes.new("ShaderNodeValToRGB")
            ramp.color_ramp.interpolation = "LINEAR"
            ramp.color_ramp.color_mode = "RGB"
            els = ramp.color_ramp.elements
            ts = np.linspace(t0, t1, RAMP_STOPS)
            cols = [blackbody_murk(t, phys) for t in ts]
            cmax = max(1e-30, max(float(c.max()) for c in cols))
            while len(els) < RAMP_STOPS:
                els.new(0.5)
            for k, c in enumerate(cols):
                els[k].position = k / (RAMP_STOPS - 1)
                els[k].color = list(c / cmax) + [1.0]
            # (T - t0) / (t1 - t0) into the ramp; colours stored / cmax and multiplied back
            _link(nt, _math(nt, "MULTIPLY_ADD", T, 1.0 / (t1 - t0)), ramp.inputs["Fac"])
            ramp.inputs["Fac"].links[0].from_node.inputs[2].default_value = -t0 / (t1 - t0)
            mul = nt.nodes.new("ShaderNodeMix")
            mul.data_type = "RGBA"
            mul.blend_type = "MULTIPLY"
            mul.inputs["Factor"].default_value = 1.0
            _link(nt, ramp.outputs["Color"], mul.inputs[6])
            mul.inputs[7].default_value = (cmax, cmax, cmax, 1.0)
            col = mul.outputs[2]
            info["blackbody"] = f"murk b(T), {RAMP_STOPS}-stop ramp over {t0:.0f}..{t1:.0f} K"
        _link(nt, col, e.inputs["Color"])
    else:
        e.inputs["Color"].default_value = vec3(em.get("color", 1.0), name + ".emission.color") + [1]
    return e.outputs[0], info


def build(scene_path, overrides=None, threads=2, blackbody="murk", schlick_as_hg=False, step_rate=1.0,
          max_steps=1024, light_tree=True, pad_grids=True, cache_dir=None):
    """Set up bpy's scene from a murk scene. Returns an info dict."""
    scene_path = pathlib.Path(scene_path)
    S = json.load(open(scene_path))
    _apply_overrides(S, overrides or {})
    base = scene_path.parent
    cache_dir = pathlib.Path(cache_dir) if cache_dir else HERE / "out" / "grids"
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    info = {"scene": str(scene_path), "blender": bpy.app.version_string, "notes": []}
    M = _render_settings(sc, S, threads, light_tree, step_rate, max_steps, info)
    _camera(sc, S, info)
    wt, wout = _world(sc, S)
    _lights(sc, S)
    _shapes(S, info)
    _media(sc, S, base, wt, wout, info, blackbody=blackbody, schlick_as_hg=schlick_as_hg,
           pad_grids=pad_grids, cache_dir=cache_dir)
    info["settings"] = {"light_tree": light_tree, "volume_step_rate": step_rate, "volume_max_steps": max_steps,
                        "bounces": M - 1, "filter": "box 1 px", "clamp": 0, "denoise": False, "adaptive": False}
    return info


def _apply_overrides(S, overrides):
    """--set style overrides, "a.b.0.c": value, into the scene dict."""
    for k, v in overrides.items():
        d = S
        parts = k.split(".")
        for p in parts[:-1]:
            d = d[int(p)] if isinstance(d, list) else d.setdefault(p, {})
        d[int(parts[-1]) if isinstance(d, list) else parts[-1]] = v


def _render_settings(sc, S, threads, light_tree, step_rate, max_steps, info):
    """Cycles on the CPU, unbiased (no clamping, denoising, adaptive
    sampling), box filter, linear EXR; bounces from render.max_depth.
    Returns max_depth."""
    sc.render.engine = "CYCLES"
    cy = sc.cycles
    cy.device = "CPU"
    sc.render.threads_mode = "FIXED"
    sc.render.threads = threads
    cy.use_adaptive_sampling = False
    cy.use_denoising = False
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.light_sampling_threshold = 0.0
    cy.blur_glossy = 0.0
    cy.caustics_reflective = True
    cy.caustics_refractive = True
    cy.use_light_tree = light_tree
    cy.pixel_filter_type = "BOX"
    cy.filter_width = 1.0
    cy.volume_step_rate = step_rate
    cy.volume_max_steps = max_steps
    cy.time_limit = 0.0
    sc.render.film_transparent = False
    sc.view_settings.view_transform = "Standard"
    sc.view_settings.look = "None"
    sc.view_settings.exposure = 0.0
    sc.view_settings.gamma = 1.0
    sc.render.image_settings.file_format = "OPEN_EXR"
    sc.render.image_settings.color_depth = "32"
    sc.render.image_settings.exr_codec = "ZIP"
    sc.render.use_persistent_data = True
    R = S.get("render", {})
    M = int(R.get("max_depth", 64))
    if M < 1:
        raise Unsupported("render.max_depth 0: Cycles always adds direct light")
    for k in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces", "volume_bounces"):
        setattr(cy, k, M - 1)
    cy.transparent_max_bounces = 1024
    info["bounces"] = M - 1
    return M


def _camera(sc, S, info):
    """The perspective camera (vertical fov) and the shutter for velocity blur."""
    C = S["camera"]
    W, H = C.get("resolution", [640, 480])
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = int(W), int(H), 100
    sc.render.pixel_aspect_x = sc.render.pixel_aspect_y = 1.0
    cam = bpy.data.cameras.new("camera")
    cam.type = "PERSP"
    cam.sensor_fit = "VERTICAL"
    cam.angle_y = math.radians(float(C.get("fov", 40)))
    cam.clip_start, cam.clip_end = 1e-4, 1e7
    co = bpy.data.objects.new("camera", cam)
    co.matrix_world = _to_blender_matrix(_look_at_matrix(C["position"], C["look_at"], C.get("up", [0, 1, 0])))
    sc.collection.objects.link(co)
    sc.camera = co
    shutter = C.get("shutter", [0, 0])
    moving = any("velocity" in m for m in S.get("media", []))
    if moving and shutter[1] > shutter[0]:
        o, c = float(shutter[0]), float(shutter[1])
        sc.render.fps, sc.render.fps_base = 1, 1.0
        sc.render.use_motion_blur = True
        sc.render.motion_blur_shutter = c - o
        if abs(o + c) <= 1e-9 * (c - o):
            sc.render.motion_blur_position = "CENTER"
        elif o == 0:
            sc.render.motion_blur_position = "START"
        elif c == 0:
            sc.render.motion_blur_position = "END"
        else:
            raise Unsupported(f"camera.shutter {shutter}: Cycles' shutter is centred on, starts or ends at the frame")
        info["motion_blur"] = {"shutter_frames": c - o, "position": sc.render.motion_blur_position}
    else:
        sc.render.use_motion_blur = False


def _world(sc, S):
    """The world shader: environment lights summed into one background.
    Returns the world's node tree and output (unbounded media attach there)."""
    world = bpy.data.worlds.new("world")
    sc.world = world
    world.use_nodes = True
    wt = world.node_tree
    for n in list(wt.nodes):
        wt.nodes.remove(n)
    wout = wt.nodes.new("ShaderNodeOutputWorld")
    env = np.zeros(3)
    for l in S.get("lights", []):
        if l["type"] == "environment":
            env += np.array(vec3(l["radiance"], "radiance"))
    bg = wt.nodes.new("ShaderNodeBackground")
    bg.inputs["Color"].default_value = list(env) + [1]
    bg.inputs["Strength"].default_value = 1.0
    _link(wt, bg.outputs[0], wout.inputs["Surface"])
    world.cycles.sampling_method = "AUTOMATIC" if env.max() > 0 else "NONE"
    return wt, wout


def _lights(sc, S):
    for i, l in enumerate(S.get("lights", [])):
        t = l["type"]
        if t == "environment":
            continue
        if t == "quad":
            m, nt, out = _new_material(f"light{i}")
            e = nt.nodes.new("ShaderNodeEmission")
            e.inputs["Color"].default_value = vec3(l["radiance"], f"lights[{i}].radiance") + [1]
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            _link(nt, _math(nt, "SUBTRACT", 1.0, geo.outputs["Backfacing"]), e.inputs["Strength"])
            _link(nt, e.outputs[0], out.inputs["Surface"])
            m.cycles.emission_sampling = "FRONT"     # next-event estimation towards the emitting side only
            v, f = _quad_geom(l["corner"], l["u"], l["v"])
            _mesh_object(f"light{i}", v, f, m)
        elif t == "directional":
            E = np.array(vec3(l["irradiance"], f"lights[{i}].irradiance"))
            ld = bpy.data.lights.new(f"sun{i}", "SUN")
            ld.energy = float(E.max())
            ld.color = list(E / max(E.max(), 1e-30))
            ld.angle = 0.0
            lo = bpy.data.objects.new(f"sun{i}", ld)
            lo.matrix_world = _to_blender_matrix(_frame_z(-np.array(vec3(l["direction"]))))   # emits along -Z
            sc.collection.objects.link(lo)
        elif t == "point":
            I = np.array(vec3(l["intensity"], f"lights[{i}].intensity"))
            ld = bpy.data.lights.new(f"point{i}", "POINT")
            ld.energy = float(4 * math.pi * I.max())
            ld.color = list(I / max(I.max(), 1e-30))
            ld.shadow_soft_size = 0.0
            if hasattr(ld, "use_soft_falloff"):
                ld.use_soft_falloff = False
            lo = bpy.data.objects.new(f"point{i}", ld)
            lo.location = vec3(l["position"])
            sc.collection.objects.link(lo)
        else:
            raise Unsupported(f"lights[{i}]: type {t!r}")


def _shapes(S, info):
    mats = {}
    for name, d in S.get("materials", {}).items():
        mats[name] = _surface_material(name, d)
    for i, sh in enumerate(S.get("shapes", [])):
        mn = sh.get("material")
        if mn is None:
            mats.setdefault("__default", _surface_material("__default", {"type": "diffuse", "albedo": 0.5}))
            mn = "__default"
        t = sh["type"]
        if t == "quad":
            v, f = _quad_geom(sh["corner"], sh["u"], sh["v"])
            _mesh_object(f"shape{i}", v, f, mats[mn])
        elif t == "box":
            v, f = _box_geom(sh["min"], sh["max"])
            _mesh_object(f"shape{i}", v, f, mats[mn])
        elif t == "sphere":
            v, f = _sphere_geom(sh["center"], float(sh["radius"]))
            _mesh_object(f"shape{i}", v, f, mats[mn], smooth=True)
            info["notes"].append(f"shapes[{i}]: sphere as a smooth {SPHERE_SEGMENTS[0]}x{SPHERE_SEGMENTS[1]} UV mesh")
        else:
            raise Unsupported(f"shapes[{i}]: type {t!r}")


def _media(sc, S, base, wt, wout, info, blackbody, schlick_as_hg, pad_grids, cache_dir):
    """Homogeneous boxes as meshes, unbounded homogeneous media on the world,
    VDB media as volume objects (grids padded, emission and velocity)."""
    info["media"] = []
    for i, med in enumerate(S.get("media", [])):
        name = f"media[{i}]"
        t = med["type"]
        if t == "homogeneous":
            if "emission" in med or "velocity" in med:
                raise Unsupported(f"{name}: emission/velocity on a homogeneous medium")
            if "min" in med:
                lo, hi = _clear_faces(S, np.array(vec3(med["min"])), np.array(vec3(med["max"])), name)
                m, nt, out = _new_material(f"medium{i}")
                _volume_shader(nt, out, med, name, schlick_as_hg=schlick_as_hg)
                m.cycles.homogeneous_volume = True
                m.cycles.volume_sampling = "MULTIPLE_IMPORTANCE"
                v, f = _box_geom(lo, hi)
                _mesh_object(f"medium{i}", v, f, m)
                info["media"].append({"type": "homogeneous box", "min": list(lo), "max": list(hi)})
            else:
                _volume_shader(wt, wout, med, name, schlick_as_hg=schlick_as_hg)
                info["media"].append({"type": "homogeneous world volume"})
        elif t == "vdb":
            path = pathlib.Path(med["file"])
            if not path.is_absolute():
                path = base / path
            scalars = {med.get("grid", "density")}
            if "emission" in med:
                scalars.add(med["emission"]["grid"])
                if "blackbody" in med["emission"]:
                    scalars.add(med["emission"]["blackbody"]["grid"])
            others = {med["velocity"]["grid"]} if "velocity" in med else set()
            X = murk_transform(med.get("transform"), name + ".transform")
            if pad_grids:
                cpath, obj_matrix = _padded_vdb(path, scalars, others, cache_dir, X), np.eye(4)
            else:                                   # for the experiment only: the file as it is
                shift = np.eye(4)
                shift[:3, 3] = -GRID_SHIFT * _half_voxel(path, med.get("grid", "density"))
                cpath, obj_matrix = path, X @ shift
            vol = bpy.data.volumes.new(f"vdb{i}")
            vol.filepath = str(cpath)
            vol.render.clipping = 0.0           # Cycles' default 0.001 drops thin voxels from its bounds
            vol.render.precision = "FULL"
            vol.render.space = "OBJECT"
            vol.render.step_size = 0.0          # automatic: from the voxel size
            vol.display.density = 1.0
            m, nt, out = _new_material(f"medium{i}")
            rho = _math(nt, "MULTIPLY", _attribute(nt, med.get("grid", "density")), float(med.get("density_scale", 1.0)))
            em, einfo = _emission(nt, med, name, path, blackbody)
            _volume_shader(nt, out, med, name, density=rho, schlick_as_hg=schlick_as_hg, emission=em)
            m.cycles.volume_interpolation = "LINEAR"
            m.cycles.volume_sampling = "MULTIPLE_IMPORTANCE"
            m.cycles.homogeneous_volume = False
            vol.materials.append(m)
            vol.velocity_grid = ""                  # Blender guesses one from the file's grid names otherwise
            if "velocity" in med:
                vol.velocity_grid = med["velocity"]["grid"]
                vol.velocity_unit = "SECOND"
                vol.velocity_scale = float(med["velocity"].get("scale", 1.0))
            ob = bpy.data.objects.new(f"vdb{i}", vol)
            ob.matrix_world = _to_blender_matrix(obj_matrix)
            sc.collection.objects.link(ob)
            info["media"].append({"type": "vdb", "file": str(path), "emission": einfo,
                                  "velocity": med.get("velocity")})
        else:
            raise Unsupported(f"{name}: type {t!r}")

def parse_sets(sets):
    """--set KEY=VALUE strings -> overrides for build(): VALUE as JSON, else as a string."""
    ov = {}
    for s in sets:
        k, v = s.split("=", 1)
        try:
            ov[k] = json.loads(v)
        except json.JSONDecodeError:
            ov[k] = v
    return ov


def read_exr(path):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    a = buf.get_pixels(oiio.FLOAT)
    return np.asarray(a, dtype=np.float64)[..., :3]


def render(out, spp, seed=0):
    sc = bpy.context.scene
    sc.cycles.samples = int(spp)
    sc.cycles.seed = int(seed)
    sc.render.filepath = str(out)
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    t = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    return {"spp": int(spp), "seed": int(seed), "time": t,
            "cpu": r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime, "loadavg": os.getloadavg()[0],
            "out": str(out)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("out", help="OUT.exr, or a pattern with {i} for several renders")
    ap.add_argument("--spp", default="16", help="comma-separated: several renders in one process")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], help="KEY=JSON override, as murk --set")
    ap.add_argument("--blackbody", choices=("murk", "cycles"), default="murk")
    ap.add_argument("--schlick-as-hg", action="store_true")
    ap.add_argument("--step-rate", type=float, default=1.0)
    ap.add_argument("--max-steps", type=int, default=1024)
    ap.add_argument("--no-light-tree", action="store_true")
    ap.add_argument("--warmup", action="store_true", help="a 1-spp render first (syncs the scene), not reported")
    ap.add_argument("--npy", action="store_true", help="also write OUT.npy (RGB, float64, row 0 at the top)")
    a = ap.parse_args()
    ov = parse_sets(a.set)
    t0 = time.perf_counter()
    info = build(a.scene, ov, a.threads, a.blackbody, a.schlick_as_hg, a.step_rate, a.max_steps, not a.no_light_tree)
    info["build_s"] = time.perf_counter() - t0
    print(json.dumps({"info": info}), flush=True)
    if a.warmup:
        w = render(pathlib.Path(a.out.replace("{i}", "warmup")).with_suffix(".exr"), 1, a.seed + 999)
        print(json.dumps({"warmup": w}), flush=True)
    for i, spp in enumerate(int(x) for x in a.spp.split(",")):
        out = a.out.replace("{i}", str(i))
        r = render(out, spp, a.seed + i)
        if a.npy:
            np.save(out[:-4] + ".npy" if out.endswith(".exr") else out + ".npy", read_exr(out))
        print(json.dumps({"render": r}), flush=True)


if __name__ == "__main__":
    try:
        main()
    except Unsupported as e:
        sys.exit(f"murk2cycles: unsupported: {e}")
