"""USD stages as murk scenes, through Pixar's usd-core (`pxr`).

    murk convert shot.usda -o scene.json [--time T] [--camera /path]
    murk render shot.usda -o out.exr [--frames 1-24] [murk render options]
    murk.Scene.load("shot.usda")

The mapping (docs/pipeline.md, "USD" has the full table):
- UsdVolVolume whose fields are UsdVolOpenVDBAsset prims: a `vdb` medium.
  The field bound as `density` is the grid; `flame`/`heat` (emission),
  `temperature` (its blackbody) and `velocity`/`vel` become the medium's
  format-1.1 `emission` and `velocity` keys where this build's scene parser has
  them (checked at run time); all fields must name the same file. The volume's
  xform becomes the medium's transform. Medium coefficients come from custom
  attributes on the Volume prim (USD has no standard for them): `murk:sigma_s`,
  `murk:sigma_a` (float or color3f), `murk:density_scale`, `murk:phase:g`
  (Henyey-Greenstein), `murk:emission:scale`, `murk:velocity:scale`.
- UsdGeomCamera: vertical fov = 2 atan(verticalAperture / (2 focalLength));
  position, view direction (-Z) and up (+Y) from its local-to-world xform;
  clipping range ignored; resolution from a UsdRenderSettings prim if any, else
  640 wide with the apertures' aspect.
- UsdLux: the radiance L = intensity * 2^exposure * color, then
  DistantLight -> directional, irradiance L * pi * sin^2(angle / 2), or L when
  normalize is on or angle is 0 (the illuminance of a surface facing it);
  RectLight -> quad light emitting along -Z, radiance L, or L / area (world
  space) with normalize; SphereLight of radius 0 -> point light of intensity
  L / 4 (the limit of a normalized sphere, whose intensity is
  L / (4 pi r^2) * pi r^2); with treatAsPoint and radius r > 0: L pi r^2, or L / 4
  with normalize; DomeLight without a texture -> environment of radiance L.
- UsdGeomMesh (triangulated as fans, written as OBJ), Sphere (uniform scale
  only), Cube (a box when its xform has no rotation, else a mesh); materials
  from bound UsdPreviewSurface shaders: opacity < 1 -> glass (ior),
  metallic >= 0.5 -> mirror (reflectance = diffuseColor), else diffuse
  (albedo = diffuseColor); every authored input that the mapping does not use
  is named in a warning.
- Time: every attribute is read at the frame's time code (time-sampled
  filePath for VDB sequences, animated cameras and lights).
Anything else that would change the image fails with the prim path and the
attribute (UsdError).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import murk

USD_EXTENSIONS = (".usd", ".usda", ".usdc", ".usdz")


class UsdError(murk.SceneError):
    """A stage murk cannot represent: the message names the prim and attribute."""


def is_usd_path(path: Any) -> bool:
    return str(path).lower().endswith(USD_EXTENSIONS)


def _pxr():
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, UsdVol  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise murk.Error(f"USD input needs Pixar's usd-core in this Python (pip install usd-core): {e}") from None
    import pxr
    return pxr


def _vec(v) -> List[float]:
    return [float(x) for x in v]


def _colour(v) -> Any:
    c = [float(x) for x in v]
    return c[0] if c[0] == c[1] == c[2] else c


def _mul(a, s: float) -> Any:
    return a * s if isinstance(a, float) else [x * s for x in a]


class _Converter:
    def __init__(self, stage, time, mesh_dir: str, camera_path: Optional[str], warn: Callable[[str], None],
                 source: str):
        self.px = _pxr()
        self.stage = stage
        self.source = source
        self.time = time
        self.mesh_dir = mesh_dir
        self.camera_path = camera_path
        self.warn = warn
        self.materials: Dict[str, Dict[str, Any]] = {}
        self.mesh_count = 0
        self.xcache = self.px.UsdGeom.XformCache(time)

    # -- helpers ---------------------------------------------------------
    def fail(self, prim, attr: str, what: str):
        raise UsdError(f"{self.source}: {prim.GetPath()}: {attr}: {what}")

    def get(self, attr):
        return attr.Get(self.time)

    def world(self, prim):
        return self.xcache.GetLocalToWorldTransform(prim)

    def authored(self, prim, name: str) -> bool:
        a = prim.GetAttribute(name)
        return bool(a) and a.HasAuthoredValue()

    def custom(self, prim, name: str, default):
        a = prim.GetAttribute(name)
        if not a or not a.HasAuthoredValue():
            return default
        v = a.Get(self.time)
        if v is None:
            return default
        if hasattr(v, "__len__"):
            return _colour(v)
        return float(v)

    # -- camera ----------------------------------------------------------
    def camera(self) -> Dict[str, Any]:
        UsdGeom = self.px.UsdGeom
        cams = [p for p in self.prims if p.IsA(UsdGeom.Camera)]
        settings = [p for p in self.prims if p.IsA(self.px.UsdRender.Settings)]
        prim = None
        if self.camera_path:
            prim = self.stage.GetPrimAtPath(self.camera_path)
            if not prim or not prim.IsA(UsdGeom.Camera):
                raise UsdError(f"{self.source}: {self.camera_path}: no UsdGeomCamera at this path "
                               f"(cameras: {', '.join(str(c.GetPath()) for c in cams) or 'none'})")
        elif settings:
            targets = self.px.UsdRender.Settings(settings[0]).GetCameraRel().GetTargets()
            if targets:
                prim = self.stage.GetPrimAtPath(targets[0])
        if prim is None:
            if not cams:
                raise UsdError(f"{self.source}: the stage has no UsdGeomCamera (murk needs one)")
            prim = cams[0]
            if len(cams) > 1:
                self.warn(f"{len(cams)} cameras; using {prim.GetPath()} (choose with --camera)")
        cam = UsdGeom.Camera(prim)
        if self.get(cam.GetProjectionAttr()) != "perspective":
            self.fail(prim, "projection", "only perspective cameras are supported")
        focal = float(self.get(cam.GetFocalLengthAttr()))
        vap = float(self.get(cam.GetVerticalApertureAttr()))
        hap = float(self.get(cam.GetHorizontalApertureAttr()))
        if not (focal > 0 and vap > 0 and hap > 0):
            self.fail(prim, "focalLength", "focal length and apertures must be > 0")
        for name in ("horizontalApertureOffset", "verticalApertureOffset"):
            if float(self.get(prim.GetAttribute(name)) or 0) != 0:
                self.warn(f"{prim.GetPath()}: {name} dropped (murk's camera has no lens shift)")
        if float(self.get(cam.GetFStopAttr()) or 0) > 0:
            self.warn(f"{prim.GetPath()}: fStop/focusDistance dropped (murk's camera is a pinhole)")
        m = self.world(prim)
        Gf = self.px.Gf
        pos = m.Transform(Gf.Vec3d(0, 0, 0))
        fwd = m.TransformDir(Gf.Vec3d(0, 0, -1))
        up = m.TransformDir(Gf.Vec3d(0, 1, 0))
        if fwd.GetLength() == 0 or up.GetLength() == 0:
            self.fail(prim, "xformOp", "the camera's transform is singular")
        fwd = fwd.GetNormalized()
        res = None
        if settings:
            rs = self.px.UsdRender.Settings(settings[0])
            r = rs.GetResolutionAttr().Get(self.time)
            if r is not None:
                res = [int(r[0]), int(r[1])]
                vap = self.conform_aperture(settings[0], rs, hap, vap, res[0] / res[1])
        if res is None:
            res = [640, max(1, int(round(640 * vap / hap)))]
        fov = math.degrees(2.0 * math.atan(vap / (2.0 * focal)))
        d = {"position": _vec(pos), "look_at": _vec(pos + fwd), "up": _vec(up.GetNormalized()),
             "fov": fov, "resolution": res}
        so, sc = float(self.get(cam.GetShutterOpenAttr()) or 0), float(self.get(cam.GetShutterCloseAttr()) or 0)
        if sc > so:
            tps = self.stage.GetTimeCodesPerSecond() or 24.0
            shutter = [so / tps, sc / tps]
            if _parser_accepts(camera={"shutter": shutter}):
                d["shutter"] = shutter
            else:
                self.warn(f"{prim.GetPath()}: shutter:open/close dropped (this build has no motion blur)")
        return d

    def conform_aperture(self, prim, rs, hap: float, vap: float, image_aspect: float) -> float:
        """The vertical aperture after UsdRenderSettings' aspectRatioConformPolicy
        fits the apertures (aspect hap / vap) to the image's aspect."""
        policy = rs.GetAspectRatioConformPolicyAttr().Get(self.time) or "expandAperture"
        par = rs.GetPixelAspectRatioAttr().Get(self.time)
        if par is not None and float(par) != 1.0:
            self.fail(prim, "pixelAspectRatio", f"{par:g}: murk renders square pixels only")
        ap_aspect = hap / vap
        if policy == "expandAperture":
            return vap if image_aspect >= ap_aspect else hap / image_aspect
        if policy == "cropAperture":
            return hap / image_aspect if image_aspect > ap_aspect else vap
        if policy == "adjustApertureWidth":
            return vap
        if policy == "adjustApertureHeight":
            return hap / image_aspect
        self.fail(prim, "aspectRatioConformPolicy", f"\"{policy}\" is not supported with square pixels")

    # -- lights ----------------------------------------------------------
    def light_radiance(self, prim) -> Any:
        api = self.px.UsdLux.LightAPI(prim)
        L = float(self.get(api.GetIntensityAttr())) * 2.0 ** float(self.get(api.GetExposureAttr()))
        col = _colour(self.get(api.GetColorAttr()))
        if self.get(api.GetEnableColorTemperatureAttr()):
            self.fail(prim, "inputs:enableColorTemperature", "colour temperature is not supported; author "
                      "inputs:color instead")
        for name in ("inputs:diffuse", "inputs:specular"):
            a = prim.GetAttribute(name)
            if a and a.HasAuthoredValue() and float(a.Get(self.time)) != 1.0:
                self.warn(f"{prim.GetPath()}: {name} dropped (murk lights have no per-lobe multipliers)")
        for api_name in prim.GetAppliedSchemas():
            if api_name in ("ShapingAPI", "ShadowAPI"):
                self.warn(f"{prim.GetPath()}: {api_name} dropped")
        return _mul(col, L)

    def light(self, prim) -> Dict[str, Any]:
        UsdLux, Gf = self.px.UsdLux, self.px.Gf
        api = UsdLux.LightAPI(prim)
        normalize = bool(self.get(api.GetNormalizeAttr()))
        L = self.light_radiance(prim)
        m = self.world(prim)
        if prim.IsA(UsdLux.DistantLight):
            angle = float(self.get(UsdLux.DistantLight(prim).GetAngleAttr()))
            d = m.TransformDir(Gf.Vec3d(0, 0, -1)).GetNormalized()
            f = 1.0 if (normalize or angle == 0) else math.pi * math.sin(math.radians(angle) / 2) ** 2
            return {"type": "directional", "direction": _vec(d), "irradiance": _mul(L, f)}
        if prim.IsA(UsdLux.RectLight):
            rl = UsdLux.RectLight(prim)
            if self.authored(prim, "inputs:texture:file") and self.get(rl.GetTextureFileAttr()):
                self.fail(prim, "inputs:texture:file", "textured rect lights are not supported")
            w, h = float(self.get(rl.GetWidthAttr())), float(self.get(rl.GetHeightAttr()))
            corner = m.Transform(Gf.Vec3d(-w / 2, -h / 2, 0))
            # cross(u, v) must point along the light's -Z, the side it emits to.
            u = m.TransformDir(Gf.Vec3d(0, h, 0))
            v = m.TransformDir(Gf.Vec3d(w, 0, 0))
            area = Gf.Cross(u, v).GetLength()
            if not area > 0:
                self.fail(prim, "inputs:width", "the rect light has no area")
            return {"type": "quad", "corner": _vec(corner), "u": _vec(u), "v": _vec(v),
                    "radiance": _mul(L, 1.0 / area) if normalize else L}
        if prim.IsA(UsdLux.SphereLight):
            sl = UsdLux.SphereLight(prim)
            r = float(self.get(sl.GetRadiusAttr()))
            point = bool(self.get(sl.GetTreatAsPointAttr()))
            if r != 0 and not point:
                self.fail(prim, "inputs:radius", f"sphere lights are supported as point lights only: radius 0 "
                          f"or treatAsPoint (radius here {r:g})")
            rw = r * m.TransformDir(Gf.Vec3d(1, 0, 0)).GetLength()  # world-space radius
            f = 0.25 if (r == 0 or normalize) else math.pi * rw * rw
            return {"type": "point", "position": _vec(m.Transform(Gf.Vec3d(0, 0, 0))), "intensity": _mul(L, f)}
        if prim.IsA(UsdLux.DomeLight):
            dl = UsdLux.DomeLight(prim)
            tex = self.get(dl.GetTextureFileAttr())
            if tex is not None and tex.path:
                self.fail(prim, "inputs:texture:file", "textured dome lights are not supported (only a constant "
                          "environment)")
            return {"type": "environment", "radiance": L}
        self.fail(prim, "typeName", f"{prim.GetTypeName()} is not supported (murk has DistantLight, RectLight, "
                  "SphereLight of radius 0, DomeLight without texture)")

    # -- materials -------------------------------------------------------
    def material(self, prim) -> Optional[str]:
        UsdShade = self.px.UsdShade
        mat, _rel = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if not mat:
            return None
        key = str(mat.GetPath())
        if key in self.materials:
            return key
        shader, _, _ = mat.ComputeSurfaceSource()
        if not shader:
            self.warn(f"{key}: no surface shader; diffuse 0.5")
            self.materials[key] = {"type": "diffuse", "albedo": 0.5}
            return key
        sid = shader.GetIdAttr().Get()
        if sid != "UsdPreviewSurface":
            self.fail(shader.GetPrim(), "info:id", f"shader \"{sid}\" is not supported (only UsdPreviewSurface)")
        vals: Dict[str, Any] = {}
        for inp in shader.GetInputs():
            name = inp.GetBaseName()
            if inp.HasConnectedSource():
                src = inp.GetConnectedSources()[0][0].source.GetPrim() if inp.GetConnectedSources()[0] else None
                self.warn(f"{shader.GetPath()}: inputs:{name} dropped: connected to "
                          f"{src.GetPath() if src else 'a network'} (textures are not supported; its fallback is used)")
                continue
            v = inp.Get(self.time)
            if v is not None:
                vals[name] = v
        diffuse = _colour(vals.get("diffuseColor", (0.18, 0.18, 0.18)))
        opacity = float(vals.get("opacity", 1.0))
        metallic = float(vals.get("metallic", 0.0))
        if opacity < 1.0:
            d = {"type": "glass", "ior": float(vals.get("ior", 1.5))}
            used = {"opacity", "ior"}
        elif metallic >= 0.5:
            d = {"type": "mirror", "reflectance": diffuse}
            used = {"metallic", "diffuseColor"}
        else:
            d = {"type": "diffuse", "albedo": diffuse}
            used = {"diffuseColor", "metallic"}
        why = {"glass": "murk's glass is smooth and clear", "mirror": "murk's mirror is perfectly smooth",
               "diffuse": "murk's diffuse is Lambertian"}[d["type"]]
        for name in sorted(set(vals) - used):
            self.warn(f"{shader.GetPath()}: inputs:{name} = {vals[name]} dropped ({why})")
        self.materials[key] = d
        return key

    # -- geometry --------------------------------------------------------
    def write_obj(self, prim, points, faces: List[List[int]]) -> str:
        os.makedirs(self.mesh_dir, exist_ok=True)
        name = str(prim.GetPath()).strip("/").replace("/", "_") or "root"
        self.mesh_count += 1
        path = os.path.join(self.mesh_dir, f"{self.mesh_count:03d}_{name}.obj")
        with open(path, "w") as f:
            f.write(f"# {prim.GetPath()} from {self.source}, world space\n")
            for p in points:
                f.write(f"v {float(p[0])!r} {float(p[1])!r} {float(p[2])!r}\n")
            for tri in faces:
                f.write("f " + " ".join(str(i + 1) for i in tri) + "\n")
        return path

    def mesh(self, prim) -> Dict[str, Any]:
        UsdGeom = self.px.UsdGeom
        mesh = UsdGeom.Mesh(prim)
        pts = self.get(mesh.GetPointsAttr())
        counts = self.get(mesh.GetFaceVertexCountsAttr())
        idx = self.get(mesh.GetFaceVertexIndicesAttr())
        if pts is None or counts is None or idx is None:
            self.fail(prim, "points", "a mesh needs points, faceVertexCounts and faceVertexIndices")
        if sum(counts) != len(idx):
            self.fail(prim, "faceVertexIndices", f"{len(idx)} indices for faceVertexCounts summing to {sum(counts)}")
        if any(i < 0 or i >= len(pts) for i in idx):
            self.fail(prim, "faceVertexIndices", f"an index is outside the {len(pts)} points")
        left = self.get(mesh.GetOrientationAttr()) == "leftHanded"
        holes = set(self.get(mesh.GetHoleIndicesAttr()) or [])
        if holes:
            self.warn(f"{prim.GetPath()}: holeIndices dropped (the faces are rendered)")
        # Only an authored scheme warns: the fallback (catmullClark) is on every
        # mesh whose author never thought of subdivision.
        sattr = mesh.GetSubdivisionSchemeAttr()
        scheme = self.get(sattr) if sattr.HasAuthoredValue() else None
        if scheme and scheme != "none":
            self.warn(f"{prim.GetPath()}: subdivisionScheme \"{scheme}\" dropped (the control cage is rendered)")
        if self.authored(prim, "normals") or self.authored(prim, "primvars:normals"):
            self.warn(f"{prim.GetPath()}: normals dropped (flat shading)")
        m = self.world(prim)
        world = [m.Transform(self.px.Gf.Vec3d(*map(float, p))) for p in pts]
        # A transform that mirrors flips the winding; keep the outside outside.
        flip = left != (m.GetDeterminant3() < 0)
        faces, k = [], 0
        for n in counts:
            poly = list(idx[k:k + n])
            k += n
            if n < 3:
                self.fail(prim, "faceVertexCounts", f"a face with {n} vertices")
            for j in range(1, n - 1):
                tri = [poly[0], poly[j], poly[j + 1]]
                faces.append(tri[::-1] if flip else tri)
        return {"type": "mesh", "file": self.write_obj(prim, world, faces), "transform": {}}

    def sphere(self, prim) -> Dict[str, Any]:
        Gf = self.px.Gf
        r = float(self.get(self.px.UsdGeom.Sphere(prim).GetRadiusAttr()))
        m = self.world(prim)
        axes = [m.TransformDir(Gf.Vec3d(*e)) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
        lens = [a.GetLength() for a in axes]
        ortho = max(abs(Gf.Dot(axes[i], axes[j])) for i, j in ((0, 1), (0, 2), (1, 2)))
        if max(lens) - min(lens) > 1e-9 * max(lens) or ortho > 1e-9 * max(lens) ** 2:
            self.fail(prim, "xformOp", "a sphere under non-uniform scale or shear is an ellipsoid, which murk "
                      "cannot represent")
        return {"type": "sphere", "center": _vec(m.Transform(Gf.Vec3d(0, 0, 0))), "radius": r * lens[0]}

    def cube(self, prim) -> Dict[str, Any]:
        Gf = self.px.Gf
        s = float(self.get(self.px.UsdGeom.Cube(prim).GetSizeAttr())) / 2
        m = self.world(prim)
        rot = any(m[i][j] != 0 for i in range(3) for j in range(3) if i != j)
        corners = [(x, y, z) for x in (-s, s) for y in (-s, s) for z in (-s, s)]
        if not rot:
            w = [m.Transform(Gf.Vec3d(*c)) for c in corners]
            return {"type": "box", "min": [min(p[i] for p in w) for i in range(3)],
                    "max": [max(p[i] for p in w) for i in range(3)]}
        world = [m.Transform(Gf.Vec3d(*c)) for c in corners]
        # Corner index = 4x + 2y + z (0 = -s, 1 = +s); counter-clockwise seen from outside.
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        flip = m.GetDeterminant3() < 0
        faces = []
        for a, b, c, d in quads:
            for tri in ((a, b, c), (a, c, d)):
                faces.append(list(tri[::-1]) if flip else list(tri))
        return {"type": "mesh", "file": self.write_obj(prim, world, faces), "transform": {}}

    # -- volumes ---------------------------------------------------------
    def field_file(self, fprim) -> Tuple[str, str]:
        UsdVol, Sdf = self.px.UsdVol, self.px.Sdf
        if not fprim.IsA(UsdVol.OpenVDBAsset):
            self.fail(fprim, "typeName", f"{fprim.GetTypeName()} fields are not supported (OpenVDBAsset only)")
        asset = UsdVol.OpenVDBAsset(fprim)
        attr = asset.GetFilePathAttr()
        ap = attr.Get(self.time)
        if ap is None or not ap.path:
            self.fail(fprim, "filePath", "no file")
        path = ap.resolvedPath
        if not path:
            stack = attr.GetPropertyStack(self.time)
            layer = stack[0].layer if stack else self.stage.GetRootLayer()
            path = Sdf.ComputeAssetPathRelativeToLayer(layer, ap.path) if not os.path.isabs(ap.path) else ap.path
        name = asset.GetFieldNameAttr().Get(self.time)
        if self.authored(fprim, "fieldIndex"):
            self.warn(f"{fprim.GetPath()}: fieldIndex dropped (grids are found by fieldName)")
        return os.path.abspath(path), str(name) if name else fprim.GetName()

    def volume(self, prim) -> Dict[str, Any]:
        UsdVol = self.px.UsdVol
        fields = UsdVol.Volume(prim).GetFieldPaths()
        grids: Dict[str, Tuple[str, str, Any]] = {}
        for rel_name, path in fields.items():
            fprim = self.stage.GetPrimAtPath(path)
            if not fprim:
                self.fail(prim, f"field:{rel_name}", f"targets {path}, which does not exist")
            f, g = self.field_file(fprim)
            grids[str(rel_name)] = (f, g, fprim)
        if "density" not in grids:
            self.fail(prim, "field:density", f"a volume needs a density field (it has: {', '.join(grids) or 'none'})")
        file = grids["density"][0]
        for rel_name, (f, _g, fprim) in grids.items():
            if f != file:
                self.fail(fprim, "filePath", f"field \"{rel_name}\" is in {f}, density in {file}: murk reads every "
                          "grid of a medium from one file")
        d: Dict[str, Any] = {"type": "vdb", "file": file, "grid": grids["density"][1],
                             "sigma_a": self.custom(prim, "murk:sigma_a", 0.0),
                             "sigma_s": self.custom(prim, "murk:sigma_s", 1.0),
                             "density_scale": self.custom(prim, "murk:density_scale", 1.0)}
        g = self.custom(prim, "murk:phase:g", None)
        if g is not None:
            d["phase"] = {"type": "hg", "g": g}
        flame = grids.get("flame") or grids.get("heat")
        temp = grids.get("temperature")
        vel = grids.get("velocity") or grids.get("vel")
        if flame or temp:
            emission: Dict[str, Any] = {"grid": (flame or temp)[1], "scale": self.custom(prim, "murk:emission:scale", 1.0)}
            if flame and temp:
                emission["blackbody"] = {"grid": temp[1], "scale": self.custom(prim, "murk:blackbody:scale", 1.0),
                                         "offset": self.custom(prim, "murk:blackbody:offset", 0.0)}
            if _parser_accepts({"emission": emission}):
                d["emission"] = emission
            else:
                # TODO(#13): emission is the format-1.1 work of another branch;
                # once its parser is merged this key is used automatically.
                self.warn(f"{prim.GetPath()}: field:{'flame' if flame else 'temperature'} dropped (this build's "
                          "scene format has no emission)")
        if vel:
            v = {"grid": vel[1], "scale": self.custom(prim, "murk:velocity:scale", 1.0)}
            if _parser_accepts({"velocity": v}):
                d["velocity"] = v
            else:
                self.warn(f"{prim.GetPath()}: field:velocity dropped (this build's scene format has no velocity)")
        for rel_name in grids:
            if rel_name not in ("density", "flame", "heat", "temperature", "velocity", "vel"):
                self.warn(f"{prim.GetPath()}: field:{rel_name} dropped (murk uses density, flame/heat, "
                          "temperature, velocity/vel)")
        m = self.world(prim)
        if m != self.px.Gf.Matrix4d(1):
            # USD multiplies row vectors (p' = p M); murk's matrix is row-major for column vectors.
            d["transform"] = {"matrix": [float(m[j][i]) for i in range(4) for j in range(4)]}
        return d

    # -- the stage -------------------------------------------------------
    def convert(self) -> Dict[str, Any]:
        Usd, UsdGeom, UsdLux, UsdVol = self.px.Usd, self.px.UsdGeom, self.px.UsdLux, self.px.UsdVol
        self.prims = []
        it = iter(Usd.PrimRange.Stage(self.stage, Usd.TraverseInstanceProxies()))
        for prim in it:
            img = UsdGeom.Imageable(prim)
            if img and (img.ComputeVisibility(self.time) == UsdGeom.Tokens.invisible
                        or img.ComputePurpose() in (UsdGeom.Tokens.guide, UsdGeom.Tokens.proxy)):
                it.PruneChildren()
                continue
            self.prims.append(prim)
        scene: Dict[str, Any] = {"camera": self.camera(), "lights": [], "shapes": [], "media": []}
        for prim in self.prims:
            if prim.HasAPI(UsdLux.LightAPI) or prim.IsA(UsdLux.BoundableLightBase) or \
                    prim.IsA(UsdLux.NonboundableLightBase):
                if prim.IsA(UsdGeom.Gprim):
                    self.fail(prim, "apiSchemas", "mesh lights (LightAPI on geometry) are not supported")
                scene["lights"].append(self.light(prim))
            elif prim.IsA(UsdVol.Volume):
                scene["media"].append(self.volume(prim))
            elif prim.IsA(UsdGeom.Mesh):
                scene["shapes"].append(self.mesh(prim))
            elif prim.IsA(UsdGeom.Sphere):
                scene["shapes"].append(self.sphere(prim))
            elif prim.IsA(UsdGeom.Cube):
                scene["shapes"].append(self.cube(prim))
            elif prim.IsA(UsdGeom.Gprim):
                self.fail(prim, "typeName", f"{prim.GetTypeName()} is not supported (Mesh, Sphere, Cube)")
            else:
                continue
            if prim.IsA(UsdGeom.Gprim):
                key = self.material(prim)
                if key is not None:
                    scene["shapes"][-1]["material"] = key
        if self.materials:
            scene["materials"] = self.materials
        for k in ("lights", "shapes", "media"):
            if not scene[k]:
                del scene[k]
        return scene


def _parser_accepts(medium: Optional[Dict[str, Any]] = None, camera: Optional[Dict[str, Any]] = None) -> bool:
    from .preview import parser_accepts
    return parser_accepts(medium or {}, camera)


def open_stage(path: str):
    px = _pxr()
    if not os.path.exists(path):
        raise UsdError(f"{path}: no such file")
    stage = px.Usd.Stage.Open(path)
    if stage is None:
        raise UsdError(f"{path}: cannot open as a USD stage")
    return stage


def default_time(stage):
    px = _pxr()
    if stage.HasAuthoredTimeCodeRange():
        return px.Usd.TimeCode(stage.GetStartTimeCode())
    return px.Usd.TimeCode.Default()


def stage_to_dict(stage_or_path: Any, time: Optional[float] = None, mesh_dir: Optional[str] = None,
                  camera: Optional[str] = None, warn: Optional[Callable[[str], None]] = None) -> Dict[str, Any]:
    """Convert a stage (a pxr Usd.Stage or a path) at `time` (a time code;
    default the stage's start time code, or the default time when it has no
    time range) into a scene dict. Meshes are written as OBJ files into
    mesh_dir (default: a temporary folder removed at exit); the dict holds
    absolute paths. warn(msg) receives one message per dropped attribute
    (default: printed to stderr)."""
    px = _pxr()
    if isinstance(stage_or_path, (str, os.PathLike)):
        source = os.fspath(stage_or_path)
        stage = open_stage(source)
    else:
        stage = stage_or_path
        source = stage.GetRootLayer().identifier
    tc = default_time(stage) if time is None else px.Usd.TimeCode(float(time))
    if mesh_dir is None:
        mesh_dir = tempfile.mkdtemp(prefix="murk-usd-", dir=murk._managed_temp_dir())
    warn = warn or (lambda msg: print(f"murk: warning: {source}: {msg}", file=sys.stderr))
    return _Converter(stage, tc, mesh_dir, camera, warn, source).convert()


def scene_from_usd(path: Any, overrides: Any = None, time: Optional[float] = None, camera: Optional[str] = None,
                   warn: Optional[Callable[[str], None]] = None) -> "murk.Scene":
    """murk.Scene.load on a USD file: the converted stage as a validated Scene."""
    p = os.path.abspath(os.fspath(path))
    d = stage_to_dict(p, time=time, camera=camera, warn=warn)
    scene = murk.Scene.from_dict(d, base_dir=os.path.dirname(p), name=os.fspath(path))
    if isinstance(overrides, dict):
        for k, v in overrides.items():
            scene.set(k, v)
    elif overrides:
        for ov in overrides:
            k, _, v = str(ov).partition("=")
            try:
                val = json.loads(v)
            except ValueError:
                val = v
            scene.set(k, val)
    return scene


def _relativise(d: Dict[str, Any], folder: str) -> Dict[str, Any]:
    out = json.loads(json.dumps(d))
    for lst in ("media", "shapes"):
        for item in out.get(lst, []):
            if "file" in item:
                item["file"] = os.path.relpath(item["file"], folder)
    return out


def _frame_list(spec: str) -> List[int]:
    return murk.parse_frames(spec)


def cmd_convert(argv: Sequence[str]) -> int:
    ap = argparse.ArgumentParser(prog="murk convert", description="Convert a USD stage into a murk JSON scene "
                                 "(meshes are written as OBJ files in SCENE.meshes/ beside it).")
    ap.add_argument("stage")
    ap.add_argument("-o", "--output", required=True, help="scene .json to write")
    ap.add_argument("--time", type=float, help="time code (default: the stage's start time code)")
    ap.add_argument("--camera", help="camera prim path (default: the render settings' camera, else the first)")
    a = ap.parse_args(argv)
    out = os.path.abspath(a.output)
    folder = os.path.dirname(out)
    if not os.path.isdir(folder):
        print(f"murk convert: error: {a.output}: output folder does not exist", file=sys.stderr)
        return 1
    mesh_dir = os.path.splitext(out)[0] + ".meshes"
    try:
        d = stage_to_dict(a.stage, time=a.time, mesh_dir=mesh_dir, camera=a.camera)
        d = _relativise(d, folder)
        murk.Scene.from_dict(d, base_dir=folder, name=a.output)  # validate before writing
    except (murk.Error, ValueError, RuntimeError, OSError) as e:
        print(f"murk convert: error: {e}", file=sys.stderr)
        return 1
    with open(out, "w") as f:
        json.dump(d, f, indent=2)
        f.write("\n")
    print(f"murk convert: wrote {a.output}", file=sys.stderr)
    return 0


def cmd_render(argv: Sequence[str]) -> int:
    """murk render SHOT.usd ...: converts each frame's stage into a scene in a
    temporary folder and runs the murk binary on it with the other options."""
    args = list(argv)
    stage_path = None
    out = preview = frames = camera = stats_json = None
    skip = False
    rest: List[str] = []
    i = 0
    while i < len(args):
        a = args[i]
        nxt = args[i + 1] if i + 1 < len(args) else None
        if a in ("-o", "--output", "--preview", "--frames", "--camera", "--stats-json") and nxt is None:
            print(f"murk: option {a} needs a value", file=sys.stderr)
            return 2
        if a in ("-o", "--output"):
            out, i = nxt, i + 2
        elif a == "--preview":
            preview, i = nxt, i + 2
        elif a == "--frames":
            frames, i = nxt, i + 2
        elif a == "--camera":
            camera, i = nxt, i + 2
        elif a == "--stats-json":
            stats_json, i = nxt, i + 2
        elif a == "--skip-existing":
            skip, i = True, i + 1
        elif a in ("--spp", "--seed", "--threads", "--set", "--display", "--time", "--tile") and nxt is not None:
            rest += [a, nxt]
            i += 2
        elif not a.startswith("-") and stage_path is None and is_usd_path(a):
            stage_path, i = a, i + 1
        else:
            rest.append(a)
            i += 1
    if stage_path is None or out is None:
        print("murk render: a USD stage and -o OUT.exr are needed", file=sys.stderr)
        return 2
    murk_bin = os.environ.get("MURK_BIN") or shutil.which("murk") or "murk"
    quiet = "-q" in rest or "--quiet" in rest
    try:
        stage = open_stage(stage_path)
    except murk.Error as e:
        print(f"murk: error: {e}", file=sys.stderr)
        return 1
    if frames == "stage":
        if not stage.HasAuthoredTimeCodeRange():
            print(f"murk: --frames stage: {stage_path} has no startTimeCode/endTimeCode", file=sys.stderr)
            return 2
        frames = f"{int(math.floor(stage.GetStartTimeCode()))}-{int(math.ceil(stage.GetEndTimeCode()))}"
    if frames:
        try:
            flist: List[Optional[int]] = list(_frame_list(frames))
        except (ValueError, murk.Error) as e:
            print(f"murk: {e}", file=sys.stderr)
            return 2
        if len(flist) > 1 and not murk.has_frame_pattern(out):
            print(f"murk: --frames with more than one frame needs a frame pattern (#### or %04d) in -o, got "
                  f"\"{out}\"", file=sys.stderr)
            return 2
    else:
        flist = [None]
    failed: List[str] = []
    rendered = skipped = 0
    with tempfile.TemporaryDirectory(prefix="murk-usd-render-") as tmp:
        for f in flist:
            o = murk.substitute_frame(out, f) if f is not None else out
            p = murk.substitute_frame(preview, f) if (preview and f is not None) else preview
            sj = murk.substitute_frame(stats_json, f) if (stats_json and f is not None) else stats_json
            if skip and os.path.exists(o):
                skipped += 1
                continue
            try:
                d = stage_to_dict(stage, time=f, mesh_dir=os.path.join(tmp, f"meshes.{f}"), camera=camera,
                                  warn=(lambda msg: None) if quiet else None)
            except (murk.Error, ValueError, RuntimeError, OSError) as e:
                print(f"murk: error: {'frame %d: ' % f if f is not None else ''}{e}", file=sys.stderr)
                failed.append(str(f))
                continue
            sp = os.path.join(tmp, f"scene.{f}.json")
            with open(sp, "w") as fh:
                json.dump(d, fh)
            cmd = [murk_bin, "render", sp, "-o", o] + (["--preview", p] if p else []) + (["--stats-json", sj] if sj else []) + rest
            try:
                rc = subprocess.call(cmd)
            except OSError as e:
                print(f"murk: error: cannot run the murk binary {murk_bin} ({e}); set MURK_BIN", file=sys.stderr)
                return 1
            if rc == 0:
                rendered += 1
            elif f is None:
                return rc
            else:
                failed.append(str(f))
    if frames and (not quiet or failed):
        print(f"murk: {rendered} frame{'' if rendered == 1 else 's'} rendered, {skipped} skipped, {len(failed)} "
              f"failed{': ' + ', '.join(failed) if failed else ''}", file=sys.stderr)
    return 1 if failed else 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("convert", "render"):
        print("usage: python -m murk.usd convert|render ...", file=sys.stderr)
        return 2
    try:
        _pxr()
    except murk.Error as e:
        print(f"murk: error: {e}", file=sys.stderr)
        return 1
    return cmd_convert(argv[1:]) if argv[0] == "convert" else cmd_render(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
