// Scene parser: defaults, conventions, --set overrides, and that every bad
// input fails with "<source>: <json.path>: ..." naming what was wrong.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "scene/scene_desc.h"

namespace murk {
namespace {

const char* kCamera = R"("camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]})";

// A valid scene with `extra` top-level members after the camera.
std::string scene(const std::string& extra = "") {
  return std::string("{") + kCamera + (extra.empty() ? "" : ", " + extra) + "}";
}

SceneDesc parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return parseSceneText(text, "scene.json", "/scenes/demo", overrides);
}

// Parsing must throw murk::Error whose message starts "<source>: <path>:"
// (just "<source>:" for path "") and contains `phrase`.
::testing::AssertionResult failsWith(const std::string& text, const std::string& path, const std::string& phrase,
                                     const std::vector<std::string>& overrides = {},
                                     const std::string& source = "scene.json") {
  try {
    parse(text, overrides);
  } catch (const Error& e) {
    const std::string msg = e.what();
    const std::string prefix = source + ": " + (path.empty() ? "" : path + ": ");
    if (msg.compare(0, prefix.size(), prefix) != 0)
      return ::testing::AssertionFailure() << "message does not start with \"" << prefix << "\": " << msg;
    if (msg.find(phrase) == std::string::npos)
      return ::testing::AssertionFailure() << "message lacks \"" << phrase << "\": " << msg;
    return ::testing::AssertionSuccess();
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "threw a non-murk exception: " << e.what();
  }
  return ::testing::AssertionFailure() << "no error for: " << text;
}

#define EXPECT_ERROR(text, path, phrase) EXPECT_TRUE(failsWith(text, path, phrase))

// --------------------------------------------------------------------------
// Bad inputs

TEST(SceneParseErrors, InvalidJsonNamesLineAndColumn) {
  EXPECT_ERROR("{\n  \"camera\": {\n    \"fov\": 40,,\n  }\n}", "", "line 3, column 15 (byte offset 30)");
  EXPECT_ERROR("{\"camera\": {}", "", "invalid JSON");
  EXPECT_ERROR("", "", "line 1, column 1");
}

TEST(SceneParseErrors, CommentsAreNotJson) {
  EXPECT_ERROR(scene() + " // trailing comment", "", "invalid JSON at line 1");
}

TEST(SceneParseErrors, DuplicateKeys) {
  EXPECT_ERROR(R"({"camera": {"position": [0,0,1], "fov": 30, "fov": 50, "look_at": [0,0,0]}})", "camera",
               "duplicate key \"fov\"");
  EXPECT_ERROR(scene(R"("shapes": [{}, {"type": "sphere", "type": "box"}])"), "shapes[1]", "duplicate key \"type\"");
}

TEST(SceneParseErrors, TopLevelMustBeObject) { EXPECT_ERROR("[1, 2]", "", "expected a JSON object at the top level"); }

TEST(SceneParseErrors, UnknownTopLevelKey) {
  EXPECT_ERROR(scene(R"("shapse": [])"), "", "unknown top-level key \"shapse\" (did you mean \"shapes\"?");
}

TEST(SceneParseErrors, UnknownKeys) {
  EXPECT_ERROR(R"({"camera": {"position": [0,0,5], "look_at": [0,0,0], "aperture": 2}})", "camera",
               "unknown key \"aperture\"");
  EXPECT_ERROR(scene(R"("lights": [{"type": "point", "position": [0,1,0], "intensity": 1, "power": 3}])"), "lights[0]",
               "unknown key \"power\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1, "radus": 2}])"), "shapes[0]",
               "unknown key \"radus\" (did you mean \"radius\"?");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "sigma_t": 1}])"), "media[0]", "unknown key \"sigma_t\"");
  EXPECT_ERROR(scene(R"("render": {"sample_count": 4})"), "render", "unknown key \"sample_count\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "phase": {"type": "hg", "g": 0.5, "k": 1}}])"),
               "media[0].phase", "unknown key \"k\"");
  EXPECT_ERROR(scene(R"("render": {"march": {"mode": "fixed", "stepsize": 1}})"), "render.march",
               "unknown key \"stepsize\"");
  EXPECT_ERROR(scene(R"("render": {"photons": {"surface": 10}})"), "render.photons", "unknown key \"surface\"");
  EXPECT_ERROR(scene(R"("materials": {"red": {"type": "diffuse", "albedo": 0.5, "ior": 1.5}})"), "materials.red",
               "unknown key \"ior\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1,)"
                     R"( "transform": {}}])"),
               "shapes[0]", "unknown key \"transform\"");
}

TEST(SceneParseErrors, UnknownKeyListsAllowedKeys) {
  EXPECT_ERROR(scene(R"("render": {"gather": {"radius": 1}})"), "render.gather", "allowed: \"k\", \"max_radius\"");
}

TEST(SceneParseErrors, WrongTypes) {
  EXPECT_ERROR(R"({"camera": {"position": [0,0,5], "look_at": [0,0,0], "fov": "wide"}})", "camera.fov",
               "expected a number in (0, 180), got \"wide\"");
  EXPECT_ERROR(scene(R"("lights": {"type": "point"})"), "lights", "expected an array, got {");
  EXPECT_ERROR(R"({"camera": {"position": [0,0], "look_at": [0,0,0]}})", "camera.position",
               "expected an array of 3 numbers, got [0,0]");
  EXPECT_ERROR(R"({"camera": {"position": [0,"1",5], "look_at": [0,0,0]}})", "camera.position[1]",
               "expected a number, got \"1\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "mesh", "file": "a.obj", "transform": {}, "smooth": 1}])"),
               "shapes[0].smooth", "expected true or false, got 1");
  EXPECT_ERROR(scene(R"("materials": ["red"])"), "materials", "expected an object");
  EXPECT_ERROR(scene(R"("lights": [{"type": "environment", "radiance": "white"}])"), "lights[0].radiance",
               "expected a colour: a number or an array of 3 numbers");
  EXPECT_ERROR(scene(R"("lights": [{"type": "environment", "radiance": [1, 1]}])"), "lights[0].radiance",
               "array of 3 numbers");
  EXPECT_ERROR(scene(R"("render": {"resample": "yes"})"), "render.resample", "true or false");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1, "material": 3}])"),
               "shapes[0].material", "expected a string, got 3");
}

TEST(SceneParseErrors, MissingRequiredKeys) {
  EXPECT_ERROR("{}", "", "missing required top-level key \"camera\"");
  EXPECT_ERROR(R"({"camera": {"look_at": [0,0,0]}})", "camera", "missing required key \"position\"");
  EXPECT_ERROR(R"({"camera": {"position": [0,0,5], "lookat": [0,0,0]}})", "camera",
               "missing required key \"look_at\" (present: \"position\", \"lookat\")");
  EXPECT_ERROR(scene(R"("lights": [{"type": "point", "position": [0,1,0]}])"), "lights[0]",
               "missing required key \"intensity\"");
  EXPECT_ERROR(scene(R"("lights": [{"type": "quad", "corner": [0,1,0], "u": [1,0,0], "radiance": 1}])"), "lights[0]",
               "missing required key \"v\"");
  EXPECT_ERROR(scene(R"("lights": [{"position": [0,1,0], "intensity": 1}])"), "lights[0]",
               "missing required key \"type\" (expected one of \"point\", \"quad\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "phase": {"type": "hg"}}])"), "media[0].phase",
               "missing required key \"g\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "phase": {"type": "schlick"}}])"), "media[0].phase",
               "missing required key \"k\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "vdb", "grid": "density"}])"), "media[0]", "missing required key \"file\"");
  EXPECT_ERROR(scene(R"("materials": {"red": {"albedo": [0.8, 0.1, 0.1]}})"), "materials.red",
               "missing required key \"type\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "sphere", "radius": 1}])"), "shapes[0]", "missing required key \"center\"");
}

TEST(SceneParseErrors, MeshRequiresTransformAndKnownExtension) {
  EXPECT_ERROR(scene(R"("shapes": [{"type": "mesh", "file": "bunny.obj"}])"), "shapes[0]",
               "missing required key \"transform\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "mesh", "file": "bunny.stl", "transform": {}}])"), "shapes[0].file",
               "expected a path ending in .obj or .ply, got \"bunny.stl\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "vdb", "file": ""}])"), "media[0].file", "expected a file path");
}

TEST(SceneParseErrors, UnknownTypesListKnownOnes) {
  EXPECT_ERROR(scene(R"("lights": [{"type": "spot"}])"), "lights[0].type",
               "expected one of \"point\", \"quad\", \"directional\", \"environment\", got \"spot\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "cylinder"}])"), "shapes[0].type", "\"mesh\", \"sphere\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "grid"}])"), "media[0].type", "\"vdb\", \"homogeneous\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "vdb", "file": "a.vdb", "phase": {"type": "rayleigh"}}])"),
               "media[0].phase.type", "\"isotropic\", \"hg\", \"schlick\"");
  EXPECT_ERROR(scene(R"("materials": {"m": {"type": "plastic"}})"), "materials.m.type",
               "\"diffuse\", \"mirror\", \"glass\"");
  EXPECT_ERROR(scene(R"("render": {"integrator": "bdpt"})"), "render.integrator",
               "expected one of \"photon\", \"path\", got \"bdpt\"");
  EXPECT_ERROR(scene(R"("render": {"march": {"mode": "exact"}})"), "render.march.mode", "\"adaptive\", \"fixed\"");
  EXPECT_ERROR(scene(R"("render": {"volume_direct": "shadow"})"), "render.volume_direct", "\"explicit\", \"photons\"");
}

TEST(SceneParseErrors, CameraRanges) {
  const std::string head = R"({"camera": {"position": [0,0,5], "look_at": [0,0,0], )";
  EXPECT_ERROR(head + R"("fov": 0}})", "camera.fov", "expected a number in (0, 180), got 0");
  EXPECT_ERROR(head + R"("fov": 180}})", "camera.fov", "in (0, 180), got 180");
  EXPECT_ERROR(head + R"("resolution": [-640, 480]}})", "camera.resolution[0]", "expected an integer >= 1, got -640");
  EXPECT_ERROR(head + R"("resolution": [640, 0]}})", "camera.resolution[1]", "integer >= 1");
  EXPECT_ERROR(head + R"("resolution": [640.5, 480]}})", "camera.resolution[0]", "integer");
  EXPECT_ERROR(head + R"("resolution": 640}})", "camera.resolution", "[width, height]");
  EXPECT_ERROR(head + R"("up": [0,0,2]}})", "camera.up", "not parallel to the view direction");
  EXPECT_ERROR(head + R"("up": [0,0,0]}})", "camera.up", "not parallel");
  EXPECT_ERROR(R"({"camera": {"position": [0,5,0], "look_at": [0,0,0]}})", "camera.up", "(the default)");
  EXPECT_ERROR(R"({"camera": {"position": [1,2,3], "look_at": [1,2,3]}})", "camera.look_at",
               "expected a point different from camera.position");
}

TEST(SceneParseErrors, RenderRanges) {
  EXPECT_ERROR(scene(R"("render": {"spp": 0})"), "render.spp", "expected an integer >= 1, got 0");
  EXPECT_ERROR(scene(R"("render": {"spp": 1.5})"), "render.spp", "expected an integer >= 1, got 1.5");
  EXPECT_ERROR(scene(R"("render": {"spp": 1e10})"), "render.spp", "integer <= 2147483647");
  EXPECT_ERROR(scene(R"("render": {"max_depth": -1})"), "render.max_depth", "integer >= 0");
  EXPECT_ERROR(scene(R"("render": {"seed": -3})"), "render.seed", "integer >= 0, got -3");
  EXPECT_ERROR(scene(R"("render": {"photons": {"caustic": -5}})"), "render.photons.caustic", "integer >= 0");
  EXPECT_ERROR(scene(R"("render": {"photons": {"volume": 1e300}})"), "render.photons.volume",
               "integer <= 9223372036854775807");
  EXPECT_ERROR(scene(R"("render": {"photons": {"volume": 9223372036854775808}})"), "render.photons.volume",
               "integer <= 9223372036854775807");
  EXPECT_ERROR(scene(R"("render": {"gather": {"k": 0}})"), "render.gather.k", "integer >= 1");
  EXPECT_ERROR(scene(R"("render": {"gather": {"max_radius": 0}})"), "render.gather.max_radius", "number > 0");
  EXPECT_ERROR(scene(R"("render": {"gather": {"cache": 1}})"), "render.gather.cache", "true or false");
  EXPECT_ERROR(scene(R"("render": {"final_gather": {"rays": -1}})"), "render.final_gather.rays", "integer >= 0");
  EXPECT_ERROR(scene(R"("render": {"march": {"step": 0}})"), "render.march.step", "> 0");
  EXPECT_ERROR(scene(R"("render": {"march": {"shadow_rays": -1}})"), "render.march.shadow_rays", "integer >= 0");
  EXPECT_ERROR(scene(R"("render": {"march": {"tolerance": -1}})"), "render.march.tolerance", "> 0");
  EXPECT_ERROR(scene(R"("render": {"adaptive": {"max_spp": 0}})"), "render.adaptive.max_spp", "integer >= 1");
  EXPECT_ERROR(scene(R"("render": {"adaptive": {"threshold": 0}})"), "render.adaptive.threshold", "> 0");
  EXPECT_ERROR(scene(R"("render": {"adaptive": {"min_spp": 4}})"), "render.adaptive", "min_spp");
  EXPECT_ERROR(scene(R"("render": {"adaptive": true})"), "render.adaptive", "object");
  EXPECT_ERROR(scene(R"("render": {"march": {"min_step": 0.5, "max_step": 0.1}})"), "render.march",
               "expected min_step <= max_step");
}

TEST(SceneParseErrors, PhaseRanges) {
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "phase": {"type": "hg", "g": 1}}])"), "media[0].phase.g",
               "expected a number in (-1, 1), got 1");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "phase": {"type": "schlick", "k": -1}}])"),
               "media[0].phase.k", "expected a number in (-1, 1), got -1");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "phase": {"type": "schlick", "k": 1.2}}])"),
               "media[0].phase.k", "in (-1, 1), got 1.2");
}

TEST(SceneParseErrors, MediumRanges) {
  EXPECT_ERROR(scene(R"("media": [{"type": "vdb", "file": "a.vdb", "density_scale": -0.5}])"), "media[0].density_scale",
               "expected a number >= 0, got -0.5");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "sigma_s": [1, -0.5, 1]}])"), "media[0].sigma_s[1]",
               "expected a colour component >= 0, got -0.5");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "sigma_a": -1}])"), "media[0].sigma_a",
               "components >= 0, got -1");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "min": [0,0,0]}])"), "media[0]",
               "expected both \"min\" and \"max\" or neither, got only \"min\"");
  EXPECT_ERROR(scene(R"("media": [{"type": "homogeneous", "min": [0,0,0], "max": [1,0,1]}])"), "media[0]",
               "min strictly less than max");
}

TEST(SceneParseErrors, MaterialRanges) {
  EXPECT_ERROR(scene(R"("materials": {"hot": {"type": "diffuse", "albedo": [0.5, 1.2, 0.5]}})"),
               "materials.hot.albedo[1]", "in [0, 1], got 1.2");
  EXPECT_ERROR(scene(R"("materials": {"m": {"type": "mirror", "reflectance": 2}})"), "materials.m.reflectance",
               "in [0, 1], got 2");
  EXPECT_ERROR(scene(R"("materials": {"g": {"type": "glass", "ior": 0}})"), "materials.g.ior",
               "expected a number > 0, got 0");
  EXPECT_ERROR(scene(R"("materials": {"my glass": {"type": "glass", "ior": -1}})"), "materials[\"my glass\"].ior",
               "> 0");
}

TEST(SceneParseErrors, LightRanges) {
  EXPECT_ERROR(scene(R"("lights": [{"type": "point", "position": [0,1,0], "intensity": [1, -1, 1]}])"),
               "lights[0].intensity[1]", ">= 0, got -1");
  EXPECT_ERROR(scene(R"("lights": [{"type": "directional", "direction": [0,0,0], "irradiance": 1}])"),
               "lights[0].direction", "expected a non-zero vector, got [0,0,0]");
  EXPECT_ERROR(scene(R"("lights": [{"type": "quad", "corner": [0,1,0], "u": [1,0,0], "v": [-2,0,0],)"
                     R"( "radiance": 1}])"),
               "lights[0].v", "not parallel to u");
}

TEST(SceneParseErrors, ShapeRanges) {
  EXPECT_ERROR(scene(R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 0}])"), "shapes[0].radius",
               "expected a number > 0, got 0");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "box", "min": [0,0,0], "max": [1,0,1]}])"), "shapes[0]",
               "expected min strictly less than max on every axis");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "box", "min": [0,0,0], "max": [1,1,-1]}])"), "shapes[0]", "(axis z)");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "quad", "corner": [0,0,0], "u": [1,0,0], "v": [0,0,0]}])"), "shapes[0].v",
               "not parallel to u");
}

TEST(SceneParseErrors, UnknownMaterialReference) {
  EXPECT_ERROR(scene(R"("materials": {"red": {"type": "diffuse"}, "glass": {"type": "glass"}},)"
                     R"( "shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1},)"
                     R"( {"type": "sphere", "center": [0,0,0], "radius": 1, "material": "gold"}])"),
               "shapes[1].material", "(\"red\", \"glass\"), got \"gold\"");
  EXPECT_ERROR(scene(R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1, "material": "x"}])"),
               "shapes[0].material", "none are defined");
}

TEST(SceneParseErrors, BadTransforms) {
  auto mesh = [](const std::string& transform) {
    return scene(R"("shapes": [{"type": "mesh", "file": "a.obj", "transform": )" + transform + "}]");
  };
  EXPECT_ERROR(mesh(R"({"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0]})"), "shapes[0].transform.matrix",
               "expected an array of 16 numbers");
  EXPECT_ERROR(mesh(R"({"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]})"), "shapes[0].transform.matrix",
               "expected the last row [0, 0, 0, 1] (an affine map), got [0, 0, 1, 1]");
  EXPECT_ERROR(mesh(R"({"matrix": [1,0,0,0, 2,0,0,0, 0,0,1,0, 0,0,0,1]})"), "shapes[0].transform.matrix", "invertible");
  EXPECT_ERROR(mesh(R"({"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "translate": [1,0,0]})"), "shapes[0].transform",
               "expected \"matrix\" alone, got it together with \"translate\"");
  EXPECT_ERROR(mesh(R"({"scale": [1, 0, 1]})"), "shapes[0].transform.scale[1]", "non-zero");
  EXPECT_ERROR(mesh(R"({"scale": 0})"), "shapes[0].transform.scale", "non-zero");
  EXPECT_ERROR(mesh(R"({"rotate": [0, 0, 0, 90]})"), "shapes[0].transform.rotate", "non-zero rotation axis");
  EXPECT_ERROR(mesh(R"({"rotate": [0, 0, 1]})"), "shapes[0].transform.rotate", "degrees");
  EXPECT_ERROR(mesh(R"({"translation": [0, 0, 1]})"), "shapes[0].transform",
               "unknown key \"translation\" (did you mean \"translate\"?");
  EXPECT_ERROR(mesh(R"([1, 0, 0])"), "shapes[0].transform", "expected an object");
}

TEST(SceneParseErrors, BadOverrides) {
  const std::string text = scene(R"("lights": [{"type": "environment", "radiance": 1}])");
  EXPECT_TRUE(failsWith(text, "render.spp", "got no \"=\"", {"render.spp"}, "--set"));
  EXPECT_TRUE(failsWith(text, "=4", "empty key", {"=4"}, "--set"));
  EXPECT_TRUE(failsWith(text, "render..spp=4", "non-empty parts", {"render..spp=4"}, "--set"));
  EXPECT_TRUE(failsWith(text, "lights.1.radiance=2", "expected an index below 1", {"lights.1.radiance=2"}, "--set"));
  EXPECT_TRUE(failsWith(text, "lights.first.radiance=2", "expected an array index into lights",
                        {"lights.first.radiance=2"}, "--set"));
  EXPECT_TRUE(failsWith(text, "camera.fov.x=1", "expected camera.fov to be an object or an array",
                        {"camera.fov=30", "camera.fov.x=1"}, "--set"));
}

TEST(SceneParseErrors, OverriddenValuesAreValidated) {
  EXPECT_TRUE(failsWith(scene(), "render.spp", "set by --set \"render.spp=0\"", {"render.spp=0"}));
  EXPECT_TRUE(failsWith(scene(), "render", "unknown key \"sppp\"", {"render.sppp=4"}));
  EXPECT_TRUE(failsWith(scene(), "render.integrator", "got \"bdpt\"", {"render.integrator=bdpt"}));
  // Not JSON, so a string, which then is no vector.
  EXPECT_TRUE(
      failsWith(scene(), "camera.position", "expected an array of 3 numbers, got \"[0,0\"", {"camera.position=[0,0"}));
  EXPECT_TRUE(failsWith(scene(), "render.spp", "got \"1e400\"", {"render.spp=1e400"}));
}

TEST(SceneParseErrors, LoadMissingFile) {
  try {
    loadSceneFile("/nonexistent/murk/scene.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/nonexistent/murk/scene.json: cannot open scene file: ", 0), 0u) << e.what();
  }
}

// --------------------------------------------------------------------------
// Valid inputs

TEST(SceneParse, Defaults) {
  const SceneDesc s = parse(scene(R"("shapes": [{"type": "sphere", "center": [1,2,3], "radius": 0.5}],)"
                                  R"( "media": [{"type": "homogeneous"}])"));
  EXPECT_EQ(s.sourceName, "scene.json");
  EXPECT_EQ(s.baseDir, "/scenes/demo");
  EXPECT_DOUBLE_EQ(s.camera.fov, 40);
  EXPECT_EQ(s.camera.width, 640);
  EXPECT_EQ(s.camera.height, 480);
  EXPECT_DOUBLE_EQ(s.camera.up.y, 1);
  EXPECT_DOUBLE_EQ(s.camera.up.x, 0);
  EXPECT_DOUBLE_EQ(s.camera.position.z, 5);
  EXPECT_TRUE(s.lights.empty());
  EXPECT_TRUE(s.materials.empty());

  ASSERT_EQ(s.shapes.size(), 1u);
  EXPECT_EQ(s.shapes[0].type, ShapeDesc::Type::Sphere);
  EXPECT_EQ(s.shapes[0].material, -1);  // default diffuse 0.5
  EXPECT_EQ(s.shapes[0].jsonPath, "shapes[0]");
  EXPECT_DOUBLE_EQ(s.shapes[0].radius, 0.5);
  EXPECT_DOUBLE_EQ(s.shapes[0].center.z, 3);

  ASSERT_EQ(s.media.size(), 1u);
  const MediumDesc& m = s.media[0];
  EXPECT_EQ(m.type, MediumDesc::Type::Homogeneous);
  EXPECT_FALSE(m.bounded);
  EXPECT_TRUE(m.sigmaA.isBlack());
  EXPECT_DOUBLE_EQ(m.sigmaS.r, 1);
  EXPECT_DOUBLE_EQ(m.sigmaS.b, 1);
  EXPECT_EQ(m.phase.type, PhaseDesc::Type::Isotropic);
  EXPECT_EQ(m.jsonPath, "media[0]");

  const RenderDesc& r = s.render;
  EXPECT_EQ(r.integrator, "photon");
  EXPECT_EQ(r.spp, 16);
  EXPECT_EQ(r.maxDepth, 64);
  EXPECT_EQ(r.seed, 0u);
  EXPECT_FALSE(r.photonsDirect || r.photonsIndirect || r.photonsCaustic || r.photonsVolume || r.photonsVolumeCaustic);
  EXPECT_EQ(r.gatherK, 64);
  EXPECT_FALSE(r.gatherMaxRadius);
  EXPECT_TRUE(r.gatherCache);
  EXPECT_EQ(r.finalGatherRays, 0);
  EXPECT_FALSE(r.resample);
  EXPECT_EQ(r.marchMode, "adaptive");
  EXPECT_FALSE(r.marchStep || r.marchMinStep || r.marchMaxStep || r.marchTolerance);
  EXPECT_EQ(r.volumeDirect, "explicit");
}

TEST(SceneParse, VdbDefaults) {
  const SceneDesc s = parse(scene(R"("media": [{"type": "vdb", "file": "smoke.vdb"}])"));
  const MediumDesc& m = s.media[0];
  EXPECT_EQ(m.type, MediumDesc::Type::Vdb);
  EXPECT_EQ(m.grid, "density");
  EXPECT_DOUBLE_EQ(m.densityScale, 1);
  EXPECT_DOUBLE_EQ(m.transform.m[0][0], 1);
  EXPECT_DOUBLE_EQ(m.transform.m[0][3], 0);
}

TEST(SceneParse, FullScene) {
  const SceneDesc s = parse(R"({
    "camera": {"position": [0, 1, 6], "look_at": [0, 1, 0], "up": [0, 2, 0], "fov": 35,
               "resolution": [320, 200]},
    "lights": [
      {"type": "point", "position": [0, 4, 0], "intensity": [10, 9, 8]},
      {"type": "quad", "corner": [-1, 3, -1], "u": [2, 0, 0], "v": [0, 0, 2], "radiance": 5},
      {"type": "directional", "direction": [0, -3, 4], "irradiance": 2},
      {"type": "environment", "radiance": 0.1}
    ],
    "materials": {
      "white": {"type": "diffuse", "albedo": 0.8},
      "chrome": {"type": "mirror"},
      "glass": {"type": "glass", "ior": 1.33}
    },
    "shapes": [
      {"type": "quad", "corner": [-5, 0, -5], "u": [10, 0, 0], "v": [0, 0, 10], "material": "white"},
      {"type": "box", "min": [-1, 0, -1], "max": [1, 2, 1], "material": "glass"},
      {"type": "mesh", "file": "models/Bunny.PLY", "transform": {"scale": 2}, "smooth": true,
       "material": "chrome"}
    ],
    "media": [
      {"type": "homogeneous", "min": [-1, 0, -1], "max": [1, 2, 1], "sigma_a": [0.1, 0.2, 0.3],
       "sigma_s": 0.5, "phase": {"type": "hg", "g": 0.7}},
      {"type": "vdb", "file": "/data/cloud.vdb", "grid": "smoke", "density_scale": 3,
       "phase": {"type": "schlick", "k": -0.3}, "transform": {"translate": [0, 2, 0]}}
    ],
    "render": {"integrator": "path", "spp": 4.0, "max_depth": 0, "seed": 18446744073709551615,
               "photons": {"direct": 0, "indirect": 100000, "caustic": 5000000000, "volume": 7,
                           "volume_caustic": 8},
               "gather": {"k": 100, "max_radius": 0.25, "cache": false}, "final_gather": {"rays": 32},
               "resample": true,
               "march": {"mode": "fixed", "step": 0.1, "min_step": 0.01, "max_step": 0.01,
                         "tolerance": 0.001},
               "volume_direct": "photons"}
  })");
  EXPECT_DOUBLE_EQ(s.camera.fov, 35);
  EXPECT_EQ(s.camera.width, 320);
  EXPECT_EQ(s.camera.height, 200);
  EXPECT_DOUBLE_EQ(s.camera.up.y, 2);  // stored as given

  ASSERT_EQ(s.lights.size(), 4u);
  EXPECT_EQ(s.lights[0].type, LightDesc::Type::Point);
  EXPECT_DOUBLE_EQ(s.lights[0].intensity.g, 9);
  EXPECT_EQ(s.lights[1].type, LightDesc::Type::Quad);
  EXPECT_DOUBLE_EQ(s.lights[1].v.z, 2);
  EXPECT_DOUBLE_EQ(s.lights[1].radiance.b, 5);
  EXPECT_EQ(s.lights[2].type, LightDesc::Type::Directional);
  EXPECT_NEAR(s.lights[2].direction.y, -0.6, 1e-15);  // normalised
  EXPECT_NEAR(s.lights[2].direction.z, 0.8, 1e-15);
  EXPECT_DOUBLE_EQ(s.lights[2].irradiance.r, 2);
  EXPECT_EQ(s.lights[3].type, LightDesc::Type::Environment);
  EXPECT_EQ(s.lights[3].jsonPath, "lights[3]");

  ASSERT_EQ(s.materials.size(), 3u);  // in file order
  EXPECT_EQ(s.materials[0].name, "white");
  EXPECT_DOUBLE_EQ(s.materials[0].albedo.g, 0.8);
  EXPECT_EQ(s.materials[1].type, MaterialDesc::Type::Mirror);
  EXPECT_DOUBLE_EQ(s.materials[1].reflectance.r, 1);
  EXPECT_EQ(s.materials[2].type, MaterialDesc::Type::Glass);
  EXPECT_DOUBLE_EQ(s.materials[2].ior, 1.33);

  ASSERT_EQ(s.shapes.size(), 3u);
  EXPECT_EQ(s.shapes[0].material, 0);
  EXPECT_EQ(s.shapes[1].type, ShapeDesc::Type::Box);
  EXPECT_EQ(s.shapes[1].material, 2);
  EXPECT_DOUBLE_EQ(s.shapes[1].max.y, 2);
  EXPECT_EQ(s.shapes[2].type, ShapeDesc::Type::Mesh);
  EXPECT_EQ(s.shapes[2].material, 1);
  EXPECT_TRUE(s.shapes[2].smooth);
  EXPECT_EQ(s.shapes[2].file, "/scenes/demo/models/Bunny.PLY");
  EXPECT_DOUBLE_EQ(s.shapes[2].transform.m[1][1], 2);

  ASSERT_EQ(s.media.size(), 2u);
  EXPECT_TRUE(s.media[0].bounded);
  EXPECT_DOUBLE_EQ(s.media[0].max.y, 2);
  EXPECT_DOUBLE_EQ(s.media[0].sigmaA.b, 0.3);
  EXPECT_DOUBLE_EQ(s.media[0].sigmaS.g, 0.5);
  EXPECT_EQ(s.media[0].phase.type, PhaseDesc::Type::HenyeyGreenstein);
  EXPECT_DOUBLE_EQ(s.media[0].phase.param, 0.7);
  EXPECT_EQ(s.media[1].file, "/data/cloud.vdb");
  EXPECT_EQ(s.media[1].grid, "smoke");
  EXPECT_DOUBLE_EQ(s.media[1].densityScale, 3);
  EXPECT_EQ(s.media[1].phase.type, PhaseDesc::Type::Schlick);
  EXPECT_DOUBLE_EQ(s.media[1].phase.param, -0.3);
  EXPECT_DOUBLE_EQ(s.media[1].transform.m[1][3], 2);

  const RenderDesc& r = s.render;
  EXPECT_EQ(r.integrator, "path");
  EXPECT_EQ(r.spp, 4);  // 4.0 is an integer
  EXPECT_EQ(r.maxDepth, 0);
  EXPECT_EQ(r.seed, 18446744073709551615ull);
  EXPECT_EQ(*r.photonsDirect, 0);
  EXPECT_EQ(*r.photonsIndirect, 100000);
  EXPECT_EQ(*r.photonsCaustic, 5000000000ll);
  EXPECT_EQ(*r.photonsVolume, 7);
  EXPECT_EQ(*r.photonsVolumeCaustic, 8);
  EXPECT_EQ(r.gatherK, 100);
  EXPECT_DOUBLE_EQ(*r.gatherMaxRadius, 0.25);
  EXPECT_FALSE(r.gatherCache);
  EXPECT_EQ(r.finalGatherRays, 32);
  EXPECT_TRUE(r.resample);
  EXPECT_EQ(r.marchMode, "fixed");
  EXPECT_DOUBLE_EQ(*r.marchStep, 0.1);
  EXPECT_DOUBLE_EQ(*r.marchMinStep, 0.01);
  EXPECT_DOUBLE_EQ(*r.marchMaxStep, 0.01);
  EXPECT_DOUBLE_EQ(*r.marchTolerance, 0.001);
  EXPECT_EQ(r.volumeDirect, "photons");
}

TEST(SceneParse, GreyColoursExpand) {
  const SceneDesc s = parse(scene(R"("lights": [{"type": "environment", "radiance": 0.25}],)"
                                  R"( "materials": {"m": {"type": "diffuse", "albedo": 0.3}},)"
                                  R"( "media": [{"type": "homogeneous", "sigma_a": 2, "sigma_s": 0}])"));
  const RGB env = s.lights[0].radiance;
  EXPECT_EQ(env.r, 0.25);
  EXPECT_EQ(env.g, 0.25);
  EXPECT_EQ(env.b, 0.25);
  EXPECT_EQ(s.materials[0].albedo.b, 0.3);
  EXPECT_EQ(s.media[0].sigmaA.g, 2);
  EXPECT_TRUE(s.media[0].sigmaS.isBlack());
}

ShapeDesc meshWith(const std::string& transform) {
  return parse(scene(R"("shapes": [{"type": "mesh", "file": "a.obj", "transform": )" + transform + "}]")).shapes[0];
}

void expectPoint(const Vec3& p, double x, double y, double z) {
  EXPECT_NEAR(p.x, x, 1e-12);
  EXPECT_NEAR(p.y, y, 1e-12);
  EXPECT_NEAR(p.z, z, 1e-12);
}

TEST(SceneParse, RotationIsRightHanded) {
  const Affine rz = meshWith(R"({"rotate": [0, 0, 1, 90]})").transform;
  expectPoint(rz.point({1, 0, 0}), 0, 1, 0);  // +x -> +y about +z
  EXPECT_EQ(rz.point({1, 0, 0}).x, 0);        // quarter turns are exact
  const Affine rx = meshWith(R"({"rotate": [2, 0, 0, 90]})").transform;
  expectPoint(rx.point({0, 1, 0}), 0, 0, 1);  // +y -> +z about +x (axis normalised)
  const Affine ry = meshWith(R"({"rotate": [0, 1, 0, -90]})").transform;
  expectPoint(ry.point({1, 0, 0}), 0, 0, 1);  // +x -> +z about +y, turning backwards
  const Affine diag = meshWith(R"({"rotate": [1, 1, 1, 120]})").transform;
  expectPoint(diag.point({1, 0, 0}), 0, 1, 0);  // cycles the axes
}

TEST(SceneParse, TransformOrderIsScaleRotateTranslate) {
  const Affine t = meshWith(R"({"translate": [1, 0, 0], "rotate": [0, 0, 1, 90], "scale": [2, 3, 4]})").transform;
  // (1,0,0) -> scale (2,0,0) -> rotate (0,2,0) -> translate (1,2,0)
  expectPoint(t.point({1, 0, 0}), 1, 2, 0);
  // (0,1,1) -> (0,3,4) -> (-3,0,4) -> (-2,0,4)
  expectPoint(t.point({0, 1, 1}), -2, 0, 4);
  expectPoint(t.vector({0, 1, 0}), -3, 0, 0);  // vectors ignore translation
  const Affine u = meshWith(R"({"scale": -2})").transform;
  expectPoint(u.point({1, 1, 1}), -2, -2, -2);
  const Affine id = meshWith("{}").transform;
  expectPoint(id.point({1, 2, 3}), 1, 2, 3);
}

TEST(SceneParse, MatrixTransform) {
  const Affine m = meshWith(R"({"matrix": [0, -1, 0, 5,  1, 0, 0, 6,  0, 0, 2, 7,  0, 0, 0, 1]})").transform;
  EXPECT_EQ(m.m[0][1], -1);
  EXPECT_EQ(m.m[1][3], 6);
  expectPoint(m.point({1, 0, 0}), 5, 7, 7);
  expectPoint(m.point({0, 0, 1}), 5, 6, 9);
}

TEST(SceneParse, PathsResolveAgainstBaseDir) {
  const SceneDesc s = parse(scene(R"("shapes": [{"type": "mesh", "file": "meshes/a.obj", "transform": {}},)"
                                  R"( {"type": "mesh", "file": "/abs/b.OBJ", "transform": {}}],)"
                                  R"( "media": [{"type": "vdb", "file": "frames/smoke_####.vdb"},)"
                                  R"( {"type": "vdb", "file": "../cache/fire_%04d.vdb"}])"));
  EXPECT_EQ(s.shapes[0].file, "/scenes/demo/meshes/a.obj");
  EXPECT_EQ(s.shapes[1].file, "/abs/b.OBJ");
  EXPECT_EQ(s.media[0].file, "/scenes/demo/frames/smoke_####.vdb");  // pattern kept verbatim
  EXPECT_EQ(s.media[1].file, "/scenes/demo/../cache/fire_%04d.vdb");
}

TEST(SceneParse, Overrides) {
  const std::string text = scene(R"("lights": [{"type": "environment", "radiance": 1},)"
                                 R"( {"type": "point", "position": [0,1,0], "intensity": 1}],)"
                                 R"( "media": [{"type": "homogeneous"}], "render": {"spp": 4})");
  const SceneDesc s =
      parse(text, {"render.spp=64", "render.integrator=path", "render.final_gather.rays=16", "media.0.sigma_s=[1,2,3]",
                   "lights.1.intensity=5", "render.march.mode=\"fixed\"", "camera.fov=25.5", "render.spp=32"});
  EXPECT_EQ(s.render.spp, 32);  // the last --set wins
  EXPECT_EQ(s.render.integrator, "path");
  EXPECT_EQ(s.render.finalGatherRays, 16);
  EXPECT_EQ(s.render.marchMode, "fixed");
  EXPECT_DOUBLE_EQ(s.media[0].sigmaS.g, 2);
  EXPECT_DOUBLE_EQ(s.lights[1].intensity.b, 5);
  EXPECT_DOUBLE_EQ(s.camera.fov, 25.5);

  EXPECT_NE(s.effectiveJson.find(R"("spp":32)"), std::string::npos) << s.effectiveJson;
  EXPECT_NE(s.effectiveJson.find(R"("integrator":"path")"), std::string::npos) << s.effectiveJson;
  EXPECT_NE(s.effectiveJson.find(R"("final_gather":{"rays":16})"), std::string::npos) << s.effectiveJson;
  EXPECT_NE(s.effectiveJson.find(R"("sigma_s":[1,2,3])"), std::string::npos) << s.effectiveJson;
  EXPECT_EQ(s.effectiveJson.find(' '), std::string::npos) << "not compact: " << s.effectiveJson;
}

TEST(SceneParse, EffectiveJsonWithoutOverridesKeepsKeyOrder) {
  const SceneDesc s = parse(R"({"render": {"spp": 2}, "camera": {"position": [0,0,5], "look_at": [0,0,0]}})");
  EXPECT_EQ(s.effectiveJson, R"({"render":{"spp":2},"camera":{"position":[0,0,5],"look_at":[0,0,0]}})");
}

TEST(SceneParse, OverrideCreatesTopLevelBlock) {
  const SceneDesc s = parse(scene(), {"render.gather.k=8", "render.resample=true"});
  EXPECT_EQ(s.render.gatherK, 8);
  EXPECT_TRUE(s.render.resample);
}

TEST(SceneParse, LoadSceneFileResolvesAgainstItsFolder) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("murk_scene_parse_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "scene.json";
  {
    std::ofstream out(file);
    out << scene(R"("media": [{"type": "vdb", "file": "cloud.vdb"}])");
  }
  const SceneDesc s = loadSceneFile(file.string(), {"render.seed=7"});
  EXPECT_EQ(s.sourceName, file.string());
  EXPECT_EQ(fs::path(s.baseDir), dir);
  EXPECT_EQ(fs::path(s.media[0].file), dir / "cloud.vdb");
  EXPECT_EQ(s.render.seed, 7u);

  std::ofstream(file) << "{\"camera\": 1}";
  try {
    loadSceneFile(file.string());
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(file.string() + ": camera: expected an object", 0), 0u) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace murk
