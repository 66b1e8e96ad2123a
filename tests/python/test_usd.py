"""USD input (murk.usd over Pixar's usd-core): stages built in code with pxr,
converted and rendered, against the equivalent JSON scene written by hand.
Where the conversion is exact the two renders are bit-identical."""
import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

murk = pytest.importorskip("murk")
pxr = pytest.importorskip("pxr", reason="usd-core is not installed (pip install usd-core; bootstrap does)")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, UsdVol  # noqa: E402

from murk import usd as musd  # noqa: E402

# Rows of a USD (row-vector) matrix that turns local -Z into world -Y.
DOWN = [(1, 0, 0, 0), (0, 0, -1, 0), (0, 1, 0, 0)]


def f32(x):
    return float(np.float32(x))


def matrix(rows, t=(0, 0, 0)):
    return Gf.Matrix4d(*[c for r in rows for c in r], t[0], t[1], t[2], 1)


def small_grid(path, seed=0):
    rng = np.random.default_rng(seed)
    n = 12
    x, y, z = np.meshgrid(*[np.linspace(-1, 1, n)] * 3, indexing="ij")
    d = np.clip(1 - (x * x + y * y + z * z), 0, None) * (0.6 + 0.4 * rng.random((n, n, n)))
    murk.write_vdb(path, d.astype(np.float32), 0.1, origin=(-0.55, -0.55, -0.55))


def preview_surface(stage, path, **inputs):
    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, path + "/Surface")
    sh.CreateIdAttr("UsdPreviewSurface")
    types = {"diffuseColor": Sdf.ValueTypeNames.Color3f}
    for k, v in inputs.items():
        sh.CreateInput(k, types.get(k, Sdf.ValueTypeNames.Float)).Set(v)
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat


def bind(prim, mat):
    UsdShade.MaterialBindingAPI.Apply(prim.GetPrim()).Bind(mat)


def build_shot(folder, vdb, time_sampled=None):
    """A stage with every supported kind of prim, and the JSON scene that
    means the same (written by hand from the UsdLux / UsdGeom definitions)."""
    stage = Usd.Stage.CreateNew(str(folder / "shot.usda"))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0.8, 4))
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateVerticalApertureAttr(2 * 35 * math.tan(math.radians(20)))
    cam.CreateHorizontalApertureAttr(2 * 35 * math.tan(math.radians(20)) * 4 / 3)
    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    settings.CreateResolutionAttr(Gf.Vec2i(32, 24))
    settings.CreateCameraRel().SetTargets([cam.GetPath()])

    sun = UsdLux.DistantLight.Define(stage, "/World/Sun")
    sun.AddTransformOp().Set(matrix(DOWN))
    sun.CreateAngleAttr(0.0)
    sun.CreateIntensityAttr(2.0)
    sun.CreateExposureAttr(1.0)
    sun.CreateColorAttr(Gf.Vec3f(1, 0.9, 0.8))
    rect = UsdLux.RectLight.Define(stage, "/World/Key")
    rect.AddTransformOp().Set(matrix(DOWN, (0, 2.5, 0)))
    rect.CreateWidthAttr(1.0)
    rect.CreateHeightAttr(0.5)
    rect.CreateIntensityAttr(6.0)
    rect.CreateNormalizeAttr(True)
    dome = UsdLux.DomeLight.Define(stage, "/World/Sky")
    dome.CreateIntensityAttr(0.05)
    bulb = UsdLux.SphereLight.Define(stage, "/World/Bulb")
    bulb.AddTranslateOp().Set(Gf.Vec3d(1, 2, 1))
    bulb.CreateRadiusAttr(0.0)
    bulb.CreateIntensityAttr(8.0)

    floor = UsdGeom.Mesh.Define(stage, "/World/Floor")
    floor.CreatePointsAttr([(-3, 0, 3), (3, 0, 3), (3, 0, -3), (-3, 0, -3)])
    floor.CreateFaceVertexCountsAttr([4])
    floor.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    bind(floor, preview_surface(stage, "/Looks/Floor", diffuseColor=Gf.Vec3f(0.6, 0.6, 0.6)))
    ball = UsdGeom.Sphere.Define(stage, "/World/Ball")
    ball.AddTranslateOp().Set(Gf.Vec3d(0.8, 0.4, 0))
    ball.CreateRadiusAttr(0.4)
    bind(ball, preview_surface(stage, "/Looks/Chrome", metallic=1.0, diffuseColor=Gf.Vec3f(0.9, 0.9, 0.9),
                               roughness=0.2))
    cube = UsdGeom.Cube.Define(stage, "/World/Block")
    cube.AddTranslateOp().Set(Gf.Vec3d(-0.8, 0.3, 0))
    cube.CreateSizeAttr(0.6)
    bind(cube, preview_surface(stage, "/Looks/Glass", opacity=0.5, ior=1.4, diffuseColor=Gf.Vec3f(1, 1, 1)))

    vol = UsdVol.Volume.Define(stage, "/World/Smoke")
    vol.AddTranslateOp().Set(Gf.Vec3d(0, 0.5, 0))
    field = UsdVol.OpenVDBAsset.Define(stage, "/World/Smoke/density")
    if time_sampled:
        for t, p in time_sampled.items():
            field.CreateFilePathAttr().Set(Sdf.AssetPath(p), t)
    else:
        field.CreateFilePathAttr(Sdf.AssetPath(os.path.relpath(vdb, folder)))
    field.CreateFieldNameAttr("density")
    vol.CreateFieldRelationship("density", field.GetPath())
    vp = vol.GetPrim()
    vp.CreateAttribute("murk:sigma_s", Sdf.ValueTypeNames.Float, custom=True).Set(2.0)
    vp.CreateAttribute("murk:density_scale", Sdf.ValueTypeNames.Float, custom=True).Set(1.5)
    stage.GetRootLayer().Save()

    obj = folder / "floor.obj"
    obj.write_text("v -3.0 0.0 3.0\nv 3.0 0.0 3.0\nv 3.0 0.0 -3.0\nv -3.0 0.0 -3.0\nf 1 2 3\nf 1 3 4\n")
    vap = cam.GetVerticalApertureAttr().Get()
    equivalent = {
        "camera": {"position": [0, 0.8, 4], "look_at": [0, 0.8, 3], "up": [0, 1, 0],
                   "fov": math.degrees(2 * math.atan(vap / (2 * 35.0))), "resolution": [32, 24]},
        "lights": [
            # angle 0: irradiance = intensity * 2^exposure * color
            {"type": "directional", "direction": [0, -1, 0], "irradiance": [4.0, f32(0.9) * 4, f32(0.8) * 4]},
            # normalize: radiance / world area (1 x 0.5), emitting down from the rect's -Z side
            {"type": "quad", "corner": [-0.5, 2.5, 0.25], "u": [0, 0, -0.5], "v": [1, 0, 0], "radiance": 12.0},
            {"type": "environment", "radiance": f32(0.05)},
            {"type": "point", "position": [1, 2, 1], "intensity": 2.0},  # radius 0: intensity / 4
        ],
        "materials": {"/Looks/Floor": {"type": "diffuse", "albedo": f32(0.6)},
                      "/Looks/Chrome": {"type": "mirror", "reflectance": f32(0.9)},
                      "/Looks/Glass": {"type": "glass", "ior": f32(1.4)}},
        "shapes": [
            {"type": "mesh", "file": str(obj), "transform": {}, "material": "/Looks/Floor"},
            {"type": "sphere", "center": [0.8, 0.4, 0], "radius": 0.4, "material": "/Looks/Chrome"},
            # Sphere.radius and Cube.size are doubles; the cube is size / 2 around its translate
            {"type": "box", "min": [-0.8 - 0.3, 0.3 - 0.3, -0.3], "max": [-0.8 + 0.3, 0.3 + 0.3, 0.3],
             "material": "/Looks/Glass"},
        ],
        "media": [{"type": "vdb", "file": str(vdb), "grid": "density", "sigma_a": 0.0, "sigma_s": 2.0,
                   "density_scale": 1.5,
                   "transform": {"matrix": [1, 0, 0, 0, 0, 1, 0, 0.5, 0, 0, 1, 0, 0, 0, 0, 1]}}],
        "render": {"integrator": "path", "spp": 4, "seed": 3, "max_depth": 8},
    }
    return folder / "shot.usda", equivalent


@pytest.fixture()
def shot(tmp_path):
    vdb = tmp_path / "smoke.vdb"
    small_grid(vdb)
    return build_shot(tmp_path, vdb)


def render_dict(d, base):
    return murk.render(murk.Scene.from_dict(d, base_dir=str(base)), threads=2)


def test_usd_render_equals_the_equivalent_json_bit_for_bit(shot, tmp_path):
    usda, equivalent = shot
    warnings = []
    d = musd.stage_to_dict(str(usda), warn=warnings.append)
    d["render"] = equivalent["render"]
    a = render_dict(d, tmp_path)
    b = render_dict(equivalent, tmp_path)
    assert a.beauty.mean() > 0.01
    assert np.array_equal(a.beauty, b.beauty) and np.array_equal(a.alpha, b.alpha)
    # Every dropped attribute is named.
    assert any("/Looks/Chrome/Surface" in w and "inputs:roughness" in w for w in warnings), warnings
    assert any("/Looks/Glass/Surface" in w and "inputs:diffuseColor" in w for w in warnings), warnings


def test_scene_load_and_cli_render_and_convert(shot, tmp_path, murk_bin):
    usda, equivalent = shot
    scene = murk.Scene.load(str(usda), overrides={"render.spp": 4, "render.seed": 3, "render.integrator": "path",
                                                 "render.max_depth": 8})
    assert scene.resolution == (32, 24)
    py = murk.render(scene, threads=2)
    env = dict(os.environ, MURK_PYTHON=sys.executable)
    sets = ["--spp", "4", "--seed", "3", "--set", "render.integrator=path", "--set", "render.max_depth=8", "-q"]
    r = subprocess.run([murk_bin, "render", str(usda), "-o", str(tmp_path / "usd.exr"), *sets],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    rgb, _, meta = murk.read_exr(tmp_path / "usd.exr")
    assert np.array_equal(rgb, py.beauty)
    # murk convert writes a scene (meshes beside it, relative paths) that renders the same.
    out = tmp_path / "conv" / "scene.json"
    out.parent.mkdir()
    r = subprocess.run([murk_bin, "convert", str(usda), "-o", str(out)], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    conv = json.loads(out.read_text())
    assert not os.path.isabs(conv["shapes"][0]["file"]) and (out.parent / conv["shapes"][0]["file"]).exists()
    r = subprocess.run([murk_bin, "render", str(out), "-o", str(tmp_path / "json.exr"), *sets],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rgb2, _, _ = murk.read_exr(tmp_path / "json.exr")
    assert np.array_equal(rgb, rgb2)


def test_time_samples_drive_frames(tmp_path, murk_bin):
    vdbs = {}
    for t in (1, 2):
        vdbs[t] = tmp_path / f"smoke.{t:04d}.vdb"
        small_grid(vdbs[t], seed=t)
    usda, equivalent = build_shot(tmp_path, vdbs[1], time_sampled={1: str(vdbs[1]), 2: str(vdbs[2])})
    stage = Usd.Stage.Open(str(usda))
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(2)
    cam = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Cam"))
    op = cam.GetOrderedXformOps()[0]
    op.GetAttr().Clear()
    op.Set(Gf.Vec3d(0, 0.8, 4), 1)
    op.Set(Gf.Vec3d(0.5, 0.8, 4), 2)
    sun = UsdLux.DistantLight(stage.GetPrimAtPath("/World/Sun"))
    sun.GetIntensityAttr().Set(2.0, 1)
    sun.GetIntensityAttr().Set(3.0, 2)
    stage.GetRootLayer().Save()
    for t in (1, 2):
        d = musd.stage_to_dict(str(usda), time=t, warn=lambda m: None)
        assert d["media"][0]["file"] == str(vdbs[t])
        assert d["camera"]["position"] == [0.5 * (t - 1), 0.8, 4.0]
        assert d["lights"][0]["irradiance"][0] == (2.0 + (t - 1)) * 2
    env = dict(os.environ, MURK_PYTHON=sys.executable)
    r = subprocess.run([murk_bin, "render", str(usda), "--frames", "1-2", "-o", str(tmp_path / "f.####.exr"),
                        "--spp", "2", "--set", "render.integrator=path", "-q"], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    for t in (1, 2):
        eq = json.loads(json.dumps(equivalent))
        eq["media"][0]["file"] = str(vdbs[t])
        eq["camera"]["position"][0] = eq["camera"]["look_at"][0] = 0.5 * (t - 1)
        eq["lights"][0]["irradiance"] = [x * (2.0 + (t - 1)) / 2.0 for x in eq["lights"][0]["irradiance"]]
        eq["render"] = {"integrator": "path", "spp": 2}
        rgb, _, _ = murk.read_exr(tmp_path / f"f.{t:04d}.exr")
        assert np.array_equal(rgb, render_dict(eq, tmp_path).beauty), t


def _stage(tmp_path):
    stage = Usd.Stage.CreateNew(str(tmp_path / "bad.usda"))
    UsdGeom.Camera.Define(stage, "/Cam")
    return stage


@pytest.mark.parametrize("what,prim,attr", [
    ("sphere_radius", "/L", "inputs:radius"),
    ("dome_texture", "/L", "inputs:texture:file"),
    ("cylinder", "/G", "typeName"),
    ("no_density", "/V", "field:density"),
    ("ellipsoid", "/G", "xformOp"),
    ("disk", "/L", "typeName"),
])
def test_unsupported_stage_names_prim_and_attribute(tmp_path, what, prim, attr):
    stage = _stage(tmp_path)
    if what == "sphere_radius":
        UsdLux.SphereLight.Define(stage, "/L").CreateRadiusAttr(0.5)
    elif what == "dome_texture":
        UsdLux.DomeLight.Define(stage, "/L").CreateTextureFileAttr(Sdf.AssetPath("sky.exr"))
    elif what == "cylinder":
        UsdGeom.Cylinder.Define(stage, "/G")
    elif what == "no_density":
        v = UsdVol.Volume.Define(stage, "/V")
        f = UsdVol.OpenVDBAsset.Define(stage, "/V/t")
        f.CreateFilePathAttr(Sdf.AssetPath("x.vdb"))
        v.CreateFieldRelationship("temperature", f.GetPath())
    elif what == "ellipsoid":
        s = UsdGeom.Sphere.Define(stage, "/G")
        s.AddScaleOp().Set(Gf.Vec3f(1, 2, 1))
    elif what == "disk":
        UsdLux.DiskLight.Define(stage, "/L")
    with pytest.raises(musd.UsdError) as e:
        musd.stage_to_dict(stage, warn=lambda m: None)
    msg = str(e.value)
    assert prim + ":" in msg and attr in msg, msg
    assert isinstance(e.value, murk.SceneError)


def test_light_normalisation_follows_usdlux(tmp_path):
    stage = _stage(tmp_path)
    d = UsdLux.DistantLight.Define(stage, "/Sun")
    d.CreateAngleAttr(1.0)
    d.CreateIntensityAttr(1000.0)
    r = UsdLux.RectLight.Define(stage, "/Rect")
    r.AddScaleOp().Set(Gf.Vec3f(2, 3, 1))
    r.CreateNormalizeAttr(True)
    r.CreateIntensityAttr(12.0)
    p = UsdLux.SphereLight.Define(stage, "/Point")
    p.CreateRadiusAttr(0.1)
    p.CreateTreatAsPointAttr(True)
    p.CreateIntensityAttr(5.0)
    lights = musd.stage_to_dict(stage, warn=lambda m: None)["lights"]
    sun, rect, point = lights
    # Un-normalized distant light: L times the projected solid angle of a disc of angular diameter 1 degree.
    assert sun["irradiance"] == pytest.approx(1000.0 * math.pi * math.sin(math.radians(0.5)) ** 2)
    assert rect["radiance"] == pytest.approx(12.0 / (2 * 3))  # world-space area 2 x 3
    assert np.cross(rect["u"], rect["v"])[2] < 0  # emits along -Z
    assert point["intensity"] == pytest.approx(5.0 * math.pi * f32(0.1) ** 2)


def test_fields_in_different_files_fail_naming_the_field(tmp_path):
    stage = _stage(tmp_path)
    v = UsdVol.Volume.Define(stage, "/V")
    for name, path in (("density", "a.vdb"), ("flame", "b.vdb")):
        f = UsdVol.OpenVDBAsset.Define(stage, f"/V/{name}")
        f.CreateFilePathAttr(Sdf.AssetPath(str(tmp_path / path)))
        v.CreateFieldRelationship(name, f.GetPath())
    with pytest.raises(musd.UsdError, match=r"/V/flame: filePath"):
        musd.stage_to_dict(stage, warn=lambda m: None)


@pytest.mark.parametrize("supported", [True, False])
def test_fire_fields_become_emission_and_velocity_where_supported(tmp_path, monkeypatch, supported):
    from murk import preview as pv
    monkeypatch.setattr(pv, "parser_accepts", lambda medium, camera=None: supported)
    stage = _stage(tmp_path)
    v = UsdVol.Volume.Define(stage, "/Fire")
    for rel, grid in (("density", "density"), ("flame", "flame"), ("temperature", "temperature"), ("vel", "v")):
        f = UsdVol.OpenVDBAsset.Define(stage, f"/Fire/{rel}")
        f.CreateFilePathAttr(Sdf.AssetPath(str(tmp_path / "fire.vdb")))
        f.CreateFieldNameAttr(grid)
        v.CreateFieldRelationship(rel, f.GetPath())
    v.GetPrim().CreateAttribute("murk:emission:scale", Sdf.ValueTypeNames.Float, custom=True).Set(4.0)
    warnings = []
    med = musd.stage_to_dict(stage, warn=warnings.append)["media"][0]
    if supported:
        assert med["emission"] == {"grid": "flame", "scale": 4.0,
                                   "blackbody": {"grid": "temperature", "scale": 1.0, "offset": 0.0}}
        assert med["velocity"] == {"grid": "v", "scale": 1.0}
        assert warnings == []
    else:
        assert "emission" not in med and "velocity" not in med
        assert any("/Fire: field:flame dropped" in w for w in warnings), warnings
        assert any("/Fire: field:velocity dropped" in w for w in warnings), warnings


ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "scenes" / "shot.usda"


@pytest.mark.skipif(not (ROOT / "scenes" / "generated" / "cloud.vdb").exists(),
                    reason="scenes/generated/cloud.vdb absent (tools/bootstrap.sh writes it)")
@pytest.mark.slow
def test_example_stage_of_the_docs_renders_its_frames(tmp_path, murk_bin):
    d = musd.stage_to_dict(str(EXAMPLE), time=2, warn=lambda m: None)
    assert d["camera"]["position"] == pytest.approx([0.6, 0.3, 4.2])
    assert d["media"][0]["file"] == str(ROOT / "scenes" / "generated" / "cloud.vdb")
    assert d["media"][0]["phase"]["g"] == pytest.approx(0.4)
    env = dict(os.environ, MURK_PYTHON=sys.executable)
    r = subprocess.run([murk_bin, "render", str(EXAMPLE), "--frames", "1-3", "-o", str(tmp_path / "shot.####.exr"),
                        "--spp", "1", "--set", "camera.resolution=[32,24]", "--set", "render.integrator=path"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "3 frames rendered" in r.stderr
    imgs = [murk.read_exr(tmp_path / f"shot.{t:04d}.exr")[0] for t in (1, 2, 3)]
    assert not np.array_equal(imgs[0], imgs[2])  # the camera moves
    # --frames stage: the stage's time range; the frames exist, so all are skipped.
    r = subprocess.run([murk_bin, "render", str(EXAMPLE), "--frames", "stage", "-o", str(tmp_path / "shot.####.exr"),
                        "--skip-existing"], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0 and "0 frames rendered, 3 skipped" in r.stderr, r.stderr
    r = subprocess.run([murk_bin, "render", str(EXAMPLE), "--frames", "1-3", "-o", str(tmp_path / "x.exr")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 2 and "frame pattern" in r.stderr


def test_invisible_and_guide_prims_are_skipped(tmp_path):
    stage = _stage(tmp_path)
    hidden = UsdGeom.Xform.Define(stage, "/Hidden")
    UsdGeom.Cylinder.Define(stage, "/Hidden/Cyl")  # an error if it were visited
    hidden.MakeInvisible()
    UsdGeom.Cylinder.Define(stage, "/Guide").CreatePurposeAttr("guide")
    UsdLux.DomeLight.Define(stage, "/Sky")
    d = musd.stage_to_dict(stage, warn=lambda m: None)
    assert "shapes" not in d and d["lights"] == [{"type": "environment", "radiance": 1.0}]


def _obj_triangles(path):
    vs, tris = [], []
    for line in open(path):
        p = line.split()
        if p and p[0] == "v":
            vs.append([float(x) for x in p[1:4]])
        elif p and p[0] == "f":
            tris.append([vs[int(i) - 1] for i in p[1:4]])
    return np.array(tris)


@pytest.mark.parametrize("mirror", [False, True])
def test_rotated_cube_and_left_handed_mesh_keep_their_outside(tmp_path, mirror):
    stage = _stage(tmp_path)
    cube = UsdGeom.Cube.Define(stage, "/Box")
    cube.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    cube.AddRotateXYZOp().Set(Gf.Vec3f(30, 45, 10))
    if mirror:
        cube.AddScaleOp().Set(Gf.Vec3f(-1, 1, 1))
    tet = UsdGeom.Mesh.Define(stage, "/Tet")
    tet.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)])
    # Clockwise seen from outside: right for leftHanded orientation.
    tet.CreateFaceVertexCountsAttr([3, 3, 3, 3])
    tet.CreateFaceVertexIndicesAttr([0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2])
    tet.CreateOrientationAttr("leftHanded")
    d = musd.stage_to_dict(stage, mesh_dir=str(tmp_path / "m"), warn=lambda m: None)
    box, mesh = d["shapes"]
    assert box["type"] == "mesh"  # rotated: triangles, not an axis-aligned box
    for shape, centre in ((box, np.array([1.0, 2, 3])), (mesh, np.full(3, 0.25))):
        tris = _obj_triangles(shape["file"])
        n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        out = tris.mean(axis=1) - centre
        assert (np.einsum("ij,ij->i", n, out) > 0).all(), shape["file"]
    assert len(_obj_triangles(box["file"])) == 12


@pytest.mark.parametrize("policy,res,expect_vap", [
    ("expandAperture", (40, 30), 27.0),      # same aspect: unchanged
    ("expandAperture", (60, 30), 27.0),      # wider image: the width grows
    ("expandAperture", (30, 30), 36.0),      # narrower: the height grows to 36 / 1
    ("cropAperture", (60, 30), 18.0),        # wider: the height is cropped to 36 / 2
    ("adjustApertureHeight", (30, 60), 72.0),
    ("adjustApertureWidth", (30, 60), 27.0),
])
def test_render_settings_conform_the_aperture(tmp_path, policy, res, expect_vap):
    stage = Usd.Stage.CreateInMemory()
    cam = UsdGeom.Camera.Define(stage, "/Cam")
    cam.CreateFocalLengthAttr(20.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    rs = UsdRender.Settings.Define(stage, "/Settings")
    rs.CreateResolutionAttr(Gf.Vec2i(*res))
    rs.CreateAspectRatioConformPolicyAttr(policy)
    c = musd.stage_to_dict(stage, warn=lambda m: None)["camera"]
    assert c["resolution"] == list(res)
    assert c["fov"] == pytest.approx(math.degrees(2 * math.atan(expect_vap / 40.0)))
