#!/usr/bin/env python3
"""Convert a murk scene (JSON, format version 1) to a Mitsuba 3 scene dict.

Supported subset: camera; point / quad / directional / environment lights;
diffuse / mirror / glass materials; sphere / quad / box shapes; homogeneous
media (bounded box, or all of space) and vdb media, with isotropic or hg
phase; render.max_depth / spp / seed.  Anything else raises Unsupported,
rather than silently rendering something with a different meaning.

Conventions (see docs/checking-against-mitsuba.md):
  * fov is vertical -> perspective fov_axis='y'; box reconstruction filter.
  * murk max_depth M -> volpath max_depth M+1.
  * quad light -> rectangle + area emitter + black diffuse BSDF.
  * diffuse -> twosided(diffuse); mirror -> twosided(conductor 'none').
  * vdb -> heterogeneous medium, gridvolume mapped to the index box
    [i_min-0.5, i_max+0.5] (after padding one voxel of zeros), inside a cube
    with a null BSDF.
  * chromatic extinction: convert with channel=c (0,1,2) to get a grey pass
    that uses channel c's coefficients; keep channel c of its image.

Usage as a module:  to_mitsuba(scene_path, spp=..., seed=..., channel=None)
Usage as a script:  murk2mitsuba.py SCENE.json OUT.exr [--spp N]
"""
import json
import math
import os
import sys

import numpy as np


# Half-width of the texel margin around the voxel centres; 0.5 is right (texel
# centres on voxel centres).  Only for experiments: 0.0 reproduces the
# half-voxel-off mapping [i_min, i_max].
GRID_MARGIN = 0.5


class Unsupported(Exception):
    pass


def _vec3(x, name):
    if isinstance(x, (int, float)):
        return [float(x)] * 3
    if isinstance(x, list) and len(x) == 3:
        return [float(v) for v in x]
    raise Unsupported(f"{name}: expected a number or [r,g,b], got {x!r}")


def _rgb(x, name="colour"):
    return {"type": "rgb", "value": _vec3(x, name)}


def _normalize(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def murk_transform(t, name="transform"):
    """4x4 matrix (column vectors) of a murk transform object."""
    if t is None:
        return np.eye(4)
    if "matrix" in t:
        extra = set(t) - {"matrix"}
        if extra:
            raise Unsupported(f"{name}: 'matrix' cannot be combined with {sorted(extra)}")
        m = np.array(t["matrix"], float).reshape(4, 4)
        return m
    extra = set(t) - {"translate", "scale", "rotate"}
    if extra:
        raise Unsupported(f"{name}: unknown keys {sorted(extra)}")
    S = np.eye(4)
    S[:3, :3] = np.diag(_vec3(t.get("scale", 1.0), name + ".scale"))
    R = np.eye(4)
    if "rotate" in t:
        ax, ay, az, deg = [float(v) for v in t["rotate"]]
        a = _normalize([ax, ay, az])
        th = math.radians(deg)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        R[:3, :3] = np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K
    T = np.eye(4)
    T[:3, 3] = _vec3(t.get("translate", 0.0), name + ".translate")
    return T @ R @ S


def _phase(p, name):
    if p is None or p.get("type") == "isotropic":
        return {"type": "isotropic"}
    if p.get("type") == "hg":
        return {"type": "hg", "g": float(p["g"])}
    raise Unsupported(f"{name}: phase type {p.get('type')!r} is not supported "
                      "(Mitsuba has no built-in Schlick phase; see the doc)")


def _chan(v3, channel):
    """Whole RGB value, or the grey value of one channel for a grey pass."""
    if channel is None:
        return v3
    return [v3[channel]] * 3


def _load_vdb(path, grid_name):
    try:
        import pyopenvdb as vdb
    except ImportError as e:
        raise Unsupported("vdb media need pyopenvdb (apt-get install python3-openvdb, "
                          "venv created with --system-site-packages)") from e
    g = vdb.read(path, grid_name)
    if g.background != 0:
        raise Unsupported(f"{path}:{grid_name}: background {g.background} != 0")
    lo, hi = g.evalActiveVoxelBoundingBox()
    lo = np.array(lo, int)
    hi = np.array(hi, int)
    shape = tuple(hi - lo + 1)
    a = np.zeros(shape, np.float32)
    g.copyToArray(a, ijk=tuple(int(v) for v in lo))
    # pad one voxel of zeros on every side
    a = np.pad(a, 1)
    lo = lo - 1
    hi = hi + 1
    # index-to-world as an affine 4x4 (from the images of 4 points)
    o = np.array(g.transform.indexToWorld((0, 0, 0)), float)
    M = np.eye(4)
    for k in range(3):
        e = [0, 0, 0]
        e[k] = 1
        M[:3, k] = np.array(g.transform.indexToWorld(tuple(e)), float) - o
    M[:3, 3] = o
    # check the map really is affine
    p = (3.0, 5.0, 7.0)
    if np.abs(np.array(g.transform.indexToWorld(p)) - (M @ np.array([*p, 1]))[:3]).max() > 1e-6:
        raise Unsupported(f"{path}:{grid_name}: non-affine index-to-world transform")
    return a, lo, hi, M


def _box_to_world(bmin, bmax):
    """Matrix mapping Mitsuba's cube [-1,1]^3 onto [bmin,bmax]."""
    bmin = np.asarray(bmin, float)
    bmax = np.asarray(bmax, float)
    M = np.eye(4)
    M[:3, :3] = np.diag((bmax - bmin) / 2)
    M[:3, 3] = (bmin + bmax) / 2
    return M


def _unit_to_box(bmin, bmax):
    """Matrix mapping [0,1]^3 onto [bmin,bmax]."""
    bmin = np.asarray(bmin, float)
    bmax = np.asarray(bmax, float)
    M = np.eye(4)
    M[:3, :3] = np.diag(bmax - bmin)
    M[:3, 3] = bmin
    return M


def _world_aabb(M, bmin, bmax):
    corners = np.array([[x, y, z, 1] for x in (bmin[0], bmax[0])
                        for y in (bmin[1], bmax[1]) for z in (bmin[2], bmax[2])], float)
    w = (M @ corners.T).T[:, :3]
    return w.min(0), w.max(0)


def media_are_chromatic(scene):
    for i, m in enumerate(scene.get("media", [])):
        st = np.array(_vec3(m.get("sigma_a", 0.0), "sigma_a")) + np.array(_vec3(m.get("sigma_s", 1.0), "sigma_s"))
        if np.ptp(st) > 0:
            return True
    return False


def max_albedo(scene):
    best = 0.0
    for m in scene.get("media", []):
        sa = np.array(_vec3(m.get("sigma_a", 0.0), "sigma_a"))
        ss = np.array(_vec3(m.get("sigma_s", 1.0), "sigma_s"))
        st = sa + ss
        alb = np.where(st > 0, ss / np.where(st > 0, st, 1), 0)
        best = max(best, float(alb.max()))
    return best


def to_mitsuba(scene_path, spp=None, seed=0, channel=None, rr_depth=None):
    """Return (mitsuba scene dict, info dict)."""
    import mitsuba as mi
    T = mi.ScalarTransform4f

    def tf(M):
        return T(np.asarray(M, float).tolist())

    with open(scene_path) as f:
        scene = json.load(f)
    base = os.path.dirname(os.path.abspath(scene_path))
    known_top = {"camera", "lights", "materials", "shapes", "media", "render"}
    extra = set(scene) - known_top
    if extra:
        raise Unsupported(f"unknown top-level keys {sorted(extra)}")
    render = scene.get("render", {})
    if render.get("integrator", "photon") != "path":
        print(f"note: {scene_path} uses integrator {render.get('integrator', 'photon')!r}; "
              "Mitsuba renders the unbiased reference", file=sys.stderr)
    M_depth = int(render.get("max_depth", 64))
    if spp is None:
        spp = int(render.get("spp", 16))

    cam = scene["camera"]
    W, H = cam.get("resolution", [640, 480])
    pos = _vec3(cam["position"], "camera.position")
    out = {"type": "scene"}
    if rr_depth is None:
        # Mitsuba's roulette caps survival at 0.95: heavy-tailed near albedo 1
        rr_depth = M_depth + 2 if max_albedo(scene) > 0.9 else 5
    out["integrator"] = {"type": "volpath", "max_depth": M_depth + 1, "rr_depth": int(rr_depth)}

    sensor = {
        "type": "perspective",
        "fov": float(cam.get("fov", 40)),
        "fov_axis": "y",
        "to_world": T().look_at(origin=pos, target=_vec3(cam["look_at"], "camera.look_at"),
                                up=_vec3(cam.get("up", [0, 1, 0]), "camera.up")),
        "film": {"type": "hdrfilm", "width": int(W), "height": int(H),
                 "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
    }

    # ---- media
    media_boxes = []   # (name, world aabb min, max) for overlap/camera checks
    global_medium = None
    for i, m in enumerate(scene.get("media", [])):
        name = f"media[{i}]"
        sa = np.array(_vec3(m.get("sigma_a", 0.0), name + ".sigma_a"))
        ss = np.array(_vec3(m.get("sigma_s", 1.0), name + ".sigma_s"))
        st = sa + ss
        albedo = np.where(st > 0, ss / np.where(st > 0, st, 1), 0.0)
        if np.ptp(st) > 0 and channel is None:
            raise Unsupported(f"{name}: chromatic extinction {st.tolist()}; render three grey "
                              "passes (channel=0,1,2), single-pass volpath is biased here")
        st_c = _chan(st.tolist(), channel)
        alb_c = _chan(albedo.tolist(), channel)
        phase = _phase(m.get("phase"), name + ".phase")
        mid = f"medium{i}"
        if m["type"] == "homogeneous":
            extra = set(m) - {"type", "min", "max", "sigma_a", "sigma_s", "phase"}
            if extra:
                raise Unsupported(f"{name}: unknown keys {sorted(extra)}")
            med = {"type": "homogeneous", "sigma_t": _rgb(st_c), "albedo": _rgb(alb_c),
                   "phase": phase, "sample_emitters": True}
            if ("min" in m) != ("max" in m):
                raise Unsupported(f"{name}: give both min and max, or neither")
            if "min" not in m:
                if global_medium is not None:
                    raise Unsupported("two unbounded media")
                global_medium = (mid, med)
                continue
            bmin, bmax = np.array(_vec3(m["min"], "min")), np.array(_vec3(m["max"], "max"))
            out[f"{mid}_box"] = {"type": "cube", "to_world": tf(_box_to_world(bmin, bmax)),
                                 "bsdf": {"type": "null"}, "interior": med}
            media_boxes.append((mid, bmin, bmax, med))
        elif m["type"] == "vdb":
            extra = set(m) - {"type", "file", "grid", "sigma_a", "sigma_s", "density_scale",
                              "phase", "transform"}
            if extra:
                raise Unsupported(f"{name}: unknown keys {sorted(extra)}")
            path = os.path.join(base, m["file"])
            dens, lo, hi, I2W = _load_vdb(path, m.get("grid", "density"))
            Mscene = murk_transform(m.get("transform"), name + ".transform")
            world_from_index = Mscene @ I2W
            box_lo = lo - GRID_MARGIN
            box_hi = hi + GRID_MARGIN
            ds = float(m.get("density_scale", 1.0))
            # Mitsuba VolumeGrid wants [z, y, x, channels]
            data = np.ascontiguousarray(dens.transpose(2, 1, 0)[..., None] * ds, dtype=np.float32)
            # sigma_t = grid * scale; grey pass or grey extinction -> scalar scale
            grid = {"type": "gridvolume", "data": mi.TensorXf(data), "filter_type": "trilinear",
                    "wrap_mode": "clamp",
                    "to_world": tf(world_from_index @ _unit_to_box(box_lo, box_hi))}
            med = {"type": "heterogeneous", "sigma_t": grid, "scale": float(st_c[0]),
                   "albedo": _rgb(alb_c), "phase": phase, "sample_emitters": True}
            out[f"{mid}_box"] = {"type": "cube",
                                 "to_world": tf(world_from_index @ _box_to_world(box_lo, box_hi)),
                                 "bsdf": {"type": "null"}, "interior": med}
            wmin, wmax = _world_aabb(world_from_index, box_lo, box_hi)
            media_boxes.append((mid, wmin, wmax, med))
        else:
            raise Unsupported(f"{name}: medium type {m.get('type')!r}")
    if global_medium is not None and media_boxes:
        raise Unsupported("an unbounded medium together with bounded media overlaps them "
                          "(coefficients add in murk; Mitsuba cannot add media)")
    for a in range(len(media_boxes)):
        for b in range(a + 1, len(media_boxes)):
            _, amin, amax, _ = media_boxes[a]
            _, bmin, bmax, _ = media_boxes[b]
            if np.all(amin < bmax) and np.all(bmin < amax):
                raise Unsupported(f"media {media_boxes[a][0]} and {media_boxes[b][0]} overlap; "
                                  "Mitsuba cannot add media coefficients")
    if global_medium is not None:
        sensor["medium"] = global_medium[1]
    else:
        for mid, bmin, bmax, med in media_boxes:
            if np.all(np.array(pos) > bmin) and np.all(np.array(pos) < bmax):
                # a second instance with the same parameters: equivalent to sharing it
                sensor["medium"] = med
    out["sensor"] = sensor

    # ---- materials
    bsdfs = {}
    for mname, mat in scene.get("materials", {}).items():
        t = mat.get("type")
        if t == "diffuse":
            bsdfs[mname] = {"type": "twosided", "bsdf": {"type": "diffuse",
                            "reflectance": _rgb(mat.get("albedo", 0.5))}}
        elif t == "mirror":
            bsdfs[mname] = {"type": "twosided", "bsdf": {"type": "conductor", "material": "none",
                            "specular_reflectance": _rgb(mat.get("reflectance", 1.0))}}
        elif t == "glass":
            bsdfs[mname] = {"type": "dielectric", "int_ior": float(mat.get("ior", 1.5)),
                            "ext_ior": 1.0}
        else:
            raise Unsupported(f"materials.{mname}: type {t!r}")
    default_bsdf = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": _rgb(0.5)}}

    # ---- shapes
    for i, s in enumerate(scene.get("shapes", [])):
        name = f"shapes[{i}]"
        bsdf = bsdfs[s["material"]] if "material" in s else default_bsdf
        t = s.get("type")
        if t == "sphere":
            sh = {"type": "sphere", "center": _vec3(s["center"], name), "radius": float(s["radius"])}
        elif t == "quad":
            c, u, v = (np.array(_vec3(s[k], name + "." + k)) for k in ("corner", "u", "v"))
            sh = {"type": "rectangle", "to_world": tf(_quad_matrix(c, u, v))}
        elif t == "box":
            sh = {"type": "cube", "to_world": tf(_box_to_world(_vec3(s["min"], name), _vec3(s["max"], name)))}
        else:
            raise Unsupported(f"{name}: shape type {t!r} is not supported by the converter")
        sh["bsdf"] = bsdf
        out[f"shape{i}"] = sh

    # ---- lights
    env = np.zeros(3)
    have_env = False
    for i, L in enumerate(scene.get("lights", [])):
        name = f"lights[{i}]"
        t = L.get("type")
        if t == "point":
            out[f"light{i}"] = {"type": "point", "position": _vec3(L["position"], name),
                                "intensity": _rgb(L["intensity"])}
        elif t == "directional":
            out[f"light{i}"] = {"type": "directional",
                                "direction": _normalize(_vec3(L["direction"], name)).tolist(),
                                "irradiance": _rgb(L["irradiance"])}
        elif t == "environment":
            env += np.array(_vec3(L["radiance"], name))
            have_env = True
        elif t == "quad":
            c, u, v = (np.array(_vec3(L[k], name + "." + k)) for k in ("corner", "u", "v"))
            out[f"light{i}"] = {"type": "rectangle", "to_world": tf(_quad_matrix(c, u, v)),
                                "emitter": {"type": "area", "radiance": _rgb(L["radiance"])},
                                "bsdf": {"type": "diffuse", "reflectance": _rgb(0.0)}}
        else:
            raise Unsupported(f"{name}: light type {t!r}")
    if have_env:
        out["env"] = {"type": "constant", "radiance": _rgb(env.tolist())}
    return out, {"width": W, "height": H, "spp": spp, "max_depth": M_depth, "rr_depth": rr_depth}


def _quad_matrix(c, u, v):
    n = _normalize(np.cross(u, v))
    M = np.eye(4)
    M[:3, 0] = u / 2
    M[:3, 1] = v / 2
    M[:3, 2] = n
    M[:3, 3] = c + (u + v) / 2
    return M


def render(scene_path, spp=None, seed=0, threads=2):
    """Render with Mitsuba; handles chromatic extinction by 3 grey passes.
    Returns an (H, W, 3) float64 array."""
    import mitsuba as mi
    import drjit as dr
    if mi.variant() is None:
        mi.set_variant("scalar_rgb")
    dr.set_thread_count(threads)
    with open(scene_path) as f:
        scene = json.load(f)
    if media_are_chromatic(scene):
        img = None
        for c in range(3):
            d, _ = to_mitsuba(scene_path, spp=spp, seed=seed, channel=c)
            im = np.array(mi.render(mi.load_dict(d), seed=seed), dtype=np.float64)
            if img is None:
                img = np.zeros_like(im[..., :3])
            img[..., c] = im[..., c]
        return img
    d, _ = to_mitsuba(scene_path, spp=spp, seed=seed)
    return np.array(mi.render(mi.load_dict(d), seed=seed), dtype=np.float64)[..., :3]


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("output")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    try:
        img = render(a.scene, a.spp, a.seed)
    except Unsupported as e:
        sys.exit(f"murk2mitsuba: unsupported: {e}")
    mi.Bitmap(img.astype(np.float32)).write(a.output)
