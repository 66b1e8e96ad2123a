#!/usr/bin/env python3
"""Convert a murk scene (JSON, format version 1) to a Mitsuba 3 scene dict.

Supported subset: camera; point / quad / directional / environment lights;
diffuse / mirror / glass materials; sphere / quad / box shapes; homogeneous
media (bounded box, or all of space) and vdb media, with isotropic, hg or
schlick phase (schlick: a Python phase plugin, registered on first use);
render.max_depth / spp / seed.  Anything else raises Unsupported, rather than
silently rendering something with a different meaning.

Conventions (see docs/checking-against-mitsuba.md):
  * fov is vertical -> perspective fov_axis='y'; box reconstruction filter.
  * murk max_depth M -> volpath max_depth M+1.
  * quad light -> rectangle + area emitter + black diffuse BSDF.
  * diffuse -> twosided(diffuse); mirror -> twosided(conductor 'none').
  * vdb -> heterogeneous medium, gridvolume mapped to the index box
    [i_min-0.5, i_max+0.5] (after padding one voxel of zeros), inside a cube
    with a null BSDF.
  * chromatic extinction: convert with channel=c (0,1,2) to get a grey pass
    that uses channel c's coefficients; keep channel c of its image
    (passes() lists the passes a scene needs).
  * an opaque quad lying on a face of a bounded homogeneous medium's box
    (fog-glass: floor at the fog's min.y) makes Mitsuba's medium tracking
    ill-defined; if the quad covers that whole face, the box is extended by
    FACE_NUDGE behind it (a slab reachable only through its edges), else the
    scene is refused.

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


# How far a medium box is extended behind an opaque quad lying on its face,
# relative to the box's largest extent.
FACE_NUDGE = 1e-4


class Unsupported(Exception):
    pass


_SCHLICK_REGISTERED = set()


def _register_schlick():
    """Register the 'schlick' phase plugin for the current variant.

    p(cos t) = (1 - k^2) / (4 pi (1 - k cos t)^2), cos t between the travel
    directions before and after scattering (murk's convention; Mitsuba's wi
    points back along the incoming ray, so cos t = -dot(wi, wo)); sampled by
    the exact inverse CDF, so weight 1 and pdf = value, as in murk.  Under
    scalar_rgb every call goes through Python, which makes it much slower
    than a built-in phase function; under llvm_ad_rgb it is traced into the
    kernel like one."""
    import mitsuba as mi
    import drjit as dr
    if mi.variant() in _SCHLICK_REGISTERED:
        return

    class SchlickPhase(mi.PhaseFunction):
        def __init__(self, props):
            mi.PhaseFunction.__init__(self, props)
            self.k = float(props.get("k", 0.0))
            self.m_flags = int(mi.PhaseFunctionFlags.Anisotropic)

        def _p(self, c):
            d = 1.0 - self.k * c
            return dr.inv_four_pi * (1.0 - self.k * self.k) / (d * d)

        def sample(self, ctx, mei, sample1, sample2, active=True):
            k, u = self.k, sample2.x
            c = dr.clip((2.0 * u + k - 1.0) / (1.0 - k + 2.0 * k * u), -1.0, 1.0)
            s = dr.safe_sqrt(1.0 - c * c)
            sp, cp = dr.sincos(dr.two_pi * sample2.y)
            wo = mi.Frame3f(-mei.wi).to_world(mi.Vector3f(s * cp, s * sp, c))
            return wo, mi.Spectrum(1.0), self._p(c)

        def eval_pdf(self, ctx, mei, wo, active=True):
            p = self._p(-dr.dot(wo, mei.wi))
            return mi.Spectrum(p), p

        def to_string(self):
            return f"SchlickPhase[k={self.k}]"

    mi.register_phase("schlick", lambda props: SchlickPhase(props))
    _SCHLICK_REGISTERED.add(mi.variant())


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
    if p.get("type") == "schlick":
        _register_schlick()
        return {"type": "schlick", "k": float(p["k"])}
    raise Unsupported(f"{name}: phase type {p.get('type')!r} is not supported")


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


def _clear_faces(scene, bmin, bmax, name):
    """Handle opaque quads lying on a face of the medium box [bmin, bmax].

    Mitsuba tracks the current medium by crossing interfaces, so a surface on
    the box face makes it ill-defined whether a ray leaves the medium there.
    murk evaluates media by position and has no such ambiguity.  A quad that
    covers the whole face and is opaque hides the region behind it: the box
    is extended by FACE_NUDGE (relative) into that region.  Anything else
    coincident with a face (partial cover, glass, a box shape) is refused."""
    bmin, bmax = bmin.copy(), bmax.copy()
    eps = FACE_NUDGE * float(np.max(bmax - bmin))
    tol = 1e-9 * max(1.0, float(np.abs(np.concatenate([bmin, bmax])).max()))
    mats = scene.get("materials", {})
    for i, sh in enumerate(scene.get("shapes", [])):
        t = sh.get("type")
        if t == "box":
            smin, smax = np.array(_vec3(sh["min"], "min")), np.array(_vec3(sh["max"], "max"))
            for a in range(3):
                for plane in (smin[a], smax[a]):
                    for face in (bmin[a], bmax[a]):
                        o = [b for b in range(3) if b != a]
                        if abs(plane - face) < tol and all(smin[b] < bmax[b] and bmin[b] < smax[b] for b in o):
                            raise Unsupported(f"shapes[{i}] (box) lies on a face of {name}'s box")
        if t != "quad":
            continue
        c, u, v = (np.array(_vec3(sh[k], k)) for k in ("corner", "u", "v"))
        n = np.cross(u, v)
        a = int(np.argmax(np.abs(n)))
        if np.abs(n).max() - np.abs(n[a]) > 0 or np.count_nonzero(np.abs(n) > tol * np.abs(n).max()) != 1:
            continue                      # not axis-aligned: can only cross a face, not lie on it
        o = [b for b in range(3) if b != a]
        pts = np.array([c, c + u, c + v, c + u + v])
        qmin, qmax = pts.min(0), pts.max(0)
        for side, face in ((0, bmin[a]), (1, bmax[a])):
            if abs(c[a] - face) >= tol or not all(qmin[b] < bmax[b] and bmin[b] < qmax[b] for b in o):
                continue
            aligned = all(np.count_nonzero(np.abs(w) > tol) == 1 for w in (u, v))
            covers = aligned and all(qmin[b] <= bmin[b] + tol and qmax[b] >= bmax[b] - tol for b in o)
            opaque = mats.get(sh.get("material"), {"type": "diffuse"}).get("type") != "glass"
            if not (covers and opaque):
                raise Unsupported(f"shapes[{i}] (quad) lies on a face of {name}'s box without covering it "
                                  "opaquely; Mitsuba's medium tracking is ill-defined there")
            if side == 0:
                bmin[a] -= eps
            else:
                bmax[a] += eps
    return bmin, bmax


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
    for m in scene.get("media", []):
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
    W, H = scene["camera"].get("resolution", [640, 480])
    out = {"type": "scene"}
    if rr_depth is None:
        # Mitsuba's roulette caps survival at 0.95: heavy-tailed near albedo 1
        rr_depth = M_depth + 2 if max_albedo(scene) > 0.9 else 5
    out["integrator"] = {"type": "volpath", "max_depth": M_depth + 1, "rr_depth": int(rr_depth)}
    sensor = _sensor(scene["camera"], spp, seed, T)
    camera_medium = _media(scene, base, channel, tf, out, sensor_position=sensor.pop("_position"))
    if camera_medium is not None:
        sensor["medium"] = camera_medium
    out["sensor"] = sensor
    _shapes(scene, _bsdfs(scene), tf, out)
    _lights(scene, tf, out)
    return out, {"width": W, "height": H, "spp": spp, "max_depth": M_depth, "rr_depth": rr_depth}


def _sensor(cam, spp, seed, T):
    """The perspective sensor (vertical fov, box filter); its position under
    the private key _position for the camera-in-medium test."""
    W, H = cam.get("resolution", [640, 480])
    pos = _vec3(cam["position"], "camera.position")
    return {
        "type": "perspective",
        "fov": float(cam.get("fov", 40)),
        "fov_axis": "y",
        "to_world": T().look_at(origin=pos, target=_vec3(cam["look_at"], "camera.look_at"),
                                up=_vec3(cam.get("up", [0, 1, 0]), "camera.up")),
        "film": {"type": "hdrfilm", "width": int(W), "height": int(H),
                 "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
        "_position": pos,
    }


def _media(scene, base, channel, tf, out, sensor_position):
    """Adds each medium's box to out; returns the medium the camera sits in
    (or None). Refuses what Mitsuba cannot express (overlapping media)."""
    media_boxes = []   # (name, world aabb min, max, medium) for overlap/camera checks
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
            med, box = _homogeneous(scene, m, name, st_c, alb_c, phase)
            if box is None:
                if global_medium is not None:
                    raise Unsupported("two unbounded media")
                global_medium = med
                continue
            bmin, bmax = box
            out[f"{mid}_box"] = {"type": "cube", "to_world": tf(_box_to_world(bmin, bmax)),
                                 "bsdf": {"type": "null"}, "interior": med}
            media_boxes.append((mid, bmin, bmax, med))
        elif m["type"] == "vdb":
            med, world_from_box, (wmin, wmax) = _vdb_medium(m, name, base, st_c, alb_c, phase, tf)
            out[f"{mid}_box"] = {"type": "cube", "to_world": tf(world_from_box),
                                 "bsdf": {"type": "null"}, "interior": med}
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
        return global_medium
    camera_medium = None
    for _mid, bmin, bmax, med in media_boxes:
        if np.all(np.array(sensor_position) > bmin) and np.all(np.array(sensor_position) < bmax):
            # a second instance with the same parameters: equivalent to sharing it
            camera_medium = med
    return camera_medium


def _homogeneous(scene, m, name, st_c, alb_c, phase):
    """(medium dict, (min, max) of its box, or None for all of space)."""
    extra = set(m) - {"type", "min", "max", "sigma_a", "sigma_s", "phase"}
    if extra:
        raise Unsupported(f"{name}: unknown keys {sorted(extra)}")
    med = {"type": "homogeneous", "sigma_t": _rgb(st_c), "albedo": _rgb(alb_c),
           "phase": phase, "sample_emitters": True}
    if ("min" in m) != ("max" in m):
        raise Unsupported(f"{name}: give both min and max, or neither")
    if "min" not in m:
        return med, None
    bmin, bmax = np.array(_vec3(m["min"], "min")), np.array(_vec3(m["max"], "max"))
    return med, _clear_faces(scene, bmin, bmax, name)


def _vdb_medium(m, name, base, st_c, alb_c, phase, tf):
    """(medium dict, world-from-cube matrix of its box, its world AABB)."""
    import mitsuba as mi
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
    return med, world_from_index @ _box_to_world(box_lo, box_hi), _world_aabb(world_from_index, box_lo, box_hi)


def _bsdfs(scene):
    """Material name -> Mitsuba BSDF dict, and the default under None."""
    bsdfs = {None: {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": _rgb(0.5)}}}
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
    return bsdfs


def _shapes(scene, bsdfs, tf, out):
    for i, s in enumerate(scene.get("shapes", [])):
        name = f"shapes[{i}]"
        bsdf = bsdfs[s["material"]] if "material" in s else bsdfs[None]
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


def _lights(scene, tf, out):
    """Point, directional and quad lights one entry each; the environments
    summed into one constant emitter."""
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


def _quad_matrix(c, u, v):
    n = _normalize(np.cross(u, v))
    M = np.eye(4)
    M[:3, 0] = u / 2
    M[:3, 1] = v / 2
    M[:3, 2] = n
    M[:3, 3] = c + (u + v) / 2
    return M


def passes(scene_path, spp=None, seed=0, rr_depth=None):
    """The Mitsuba renders a murk scene needs: a list of (channels, dict).
    One pass keeping all channels, or three grey passes (chromatic
    extinction), pass c keeping channel c of its image."""
    with open(scene_path) as f:
        scene = json.load(f)
    if media_are_chromatic(scene):
        return [([c], to_mitsuba(scene_path, spp=spp, seed=seed, channel=c, rr_depth=rr_depth)[0]) for c in range(3)]
    return [([0, 1, 2], to_mitsuba(scene_path, spp=spp, seed=seed, rr_depth=rr_depth)[0])]


def render(scene_path, spp=None, seed=0, threads=2):
    """Render with Mitsuba; handles chromatic extinction by 3 grey passes.
    Returns an (H, W, 3) float64 array."""
    import mitsuba as mi
    import drjit as dr
    if mi.variant() is None:
        mi.set_variant("scalar_rgb")
    dr.set_thread_count(threads)
    img = None
    for chans, d in passes(scene_path, spp=spp, seed=seed):
        im = np.array(mi.render(mi.load_dict(d), seed=seed), dtype=np.float64)[..., :3]
        if img is None:
            img = np.zeros_like(im)
        img[..., chans] = im[..., chans]
    return img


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
