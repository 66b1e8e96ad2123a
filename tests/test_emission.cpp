// Scene format 1.1: volume emission (colour and blackbody), grids by name,
// camera shutter and velocity motion blur. Known answers with grids built in
// code; blackbody colours against colour-science.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "integrators/integrator.h"
#include "media/blackbody.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

std::string camera(const char* pos, const char* at, int w, int h, double fov, const char* extra = "") {
  return std::string("\"camera\": {\"position\": ") + pos + ", \"look_at\": " + at +
         ", \"fov\": " + std::to_string(fov) + ", \"resolution\": [" + std::to_string(w) + ", " + std::to_string(h) +
         "]" + extra + "}";
}

template <typename GridT>
typename GridT::Ptr named(typename GridT::Ptr g, const char* name) {
  g->setName(name);
  return g;
}

// The error message of loading `json` (built against dir), or "" if none.
std::string loadError(const std::string& json, const std::string& dir) {
  try {
    const SceneDesc desc = parseSceneText(json, "test.json", dir);
    buildScene(desc);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---------------------------------------------------------------------------
// Blackbody colours

// Reference values from colour-science 0.4.7 (PyPI `colour-science`):
// colour.sd_blackbody(T, SpectralShape(360, 830, 1)) -> colour.sd_to_XYZ(
// method="Integration") with the CIE 1931 2-degree observer ->
// colour.XYZ_to_RGB(sRGB, chromatic_adaptation_transform=None), negatives
// set to 0, luminance scaled to 1. Printed by tools/gen_blackbody_reference.py.
TEST(Blackbody, MatchesColourScienceTo1e3) {
  struct Ref {
    double T, r, g, b;
  };
  const Ref refs[] = {
      {800, 4.703669, 0.000000, 0.000000},   {1000, 4.569766, 0.039804, 0.000000},
      {1500, 3.249003, 0.432413, 0.000000},  {2000, 2.519885, 0.647082, 0.020487},
      {3000, 1.770655, 0.844396, 0.272111},  {4000, 1.413766, 0.924104, 0.533443},
      {5000, 1.213304, 0.960583, 0.762367},  {6500, 1.043184, 0.983631, 1.034988},
      {10000, 0.871769, 0.994640, 1.430688}, {20000, 0.748212, 0.989548, 1.844952},
  };
  const Blackbody& bb = Blackbody::instance();
  for (const Ref& ref : refs) {
    const RGB exact = blackbodyExact(ref.T);
    const RGB table = bb.eval(ref.T, false);
    for (int c = 0; c < 3; ++c) {
      const double want = c == 0 ? ref.r : c == 1 ? ref.g : ref.b;
      EXPECT_NEAR(exact[c], want, 1e-3) << "exact, T " << ref.T << " channel " << c;
      EXPECT_NEAR(table[c], want, 1e-3) << "table, T " << ref.T << " channel " << c;
    }
    EXPECT_NEAR(table.luminance(), 1.0, 1e-9);
  }
}

TEST(Blackbody, TableMatchesSpectrumAndPhysicalScaling) {
  const Blackbody& bb = Blackbody::instance();
  for (double T = 150; T < 2e5; T *= 1.37) {
    const RGB e = blackbodyExact(T), t = bb.eval(T, false);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(t[c], e[c], 2e-4 * std::max(1.0, e[c])) << "T " << T;
    const RGB p = bb.eval(T, true);
    const double s = std::pow(T / 6500, 4);
    EXPECT_NEAR(p.g, t.g * s, 1e-9 * std::max(1.0, t.g * s)) << "T " << T;
  }
  EXPECT_TRUE(bb.eval(0, false).isBlack());
  EXPECT_TRUE(bb.eval(-100, true).isBlack());
  EXPECT_TRUE(bb.eval(std::nan(""), false).isBlack());
  // Outside the main table too (tables there: the spectrum per call made a
  // medium with a temperature grid in 0..1 take 85 s to build).
  for (double T = 1; T < 2e9; T *= 1.91) {
    const RGB e = blackbodyExact(T), t = bb.eval(T, false);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(t[c], e[c], 1e-4 * std::max(1.0, e[c])) << "T " << T;
  }
  EXPECT_GT(bb.eval(5, false).r, 4);  // very cold: the deep red limit, still luminance 1
  EXPECT_NEAR(bb.eval(5, false).luminance(), 1.0, 1e-9);
}

TEST(Blackbody, MaxComponentBoundIsAnUpperBound) {
  const Blackbody& bb = Blackbody::instance();
  const double ranges[][2] = {{0, 500}, {900, 1100}, {1000, 7000}, {5000, 5001}, {40000, 3e5},
                              {0, 1e6}, {10, 60},    {35, 90},     {2e5, 3e7},   {1e8, 5e9}};
  for (const auto& rg : ranges)
    for (bool phys : {false, true}) {
      const double bound = bb.maxComponentBound(rg[0], rg[1], phys);
      double seen = 0;
      for (int i = 0; i <= 2000; ++i) {
        const double T = rg[0] + (rg[1] - rg[0]) * i / 2000.0;
        seen = std::max(seen, bb.eval(T, phys).maxComponent());
      }
      EXPECT_GE(bound, seen * (1 - 1e-12)) << rg[0] << " .. " << rg[1] << " physical " << phys;
      if (!phys) {
        EXPECT_LE(bound, seen * 1.05 + 1e-9) << "loose bound " << rg[0] << " .. " << rg[1];
      }
    }
}

// ---------------------------------------------------------------------------
// Parser: the 1.1 keys

namespace {
const char* kCam = R"("camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]})";
std::string parseError(const std::string& medium, const std::string& cameraExtra = "") {
  const std::string cam =
      cameraExtra.empty()
          ? std::string(kCam)
          : std::string(R"("camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], )") + cameraExtra + "}";
  const std::string json = "{" + cam + (medium.empty() ? "" : ", \"media\": [" + medium + "]") + "}";
  try {
    parseSceneText(json, "scene.json", "/s");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(EmissionParse, KeysAndDefaults) {
  const std::string json = std::string("{") + kCam +
                           R"(, "media": [{"type": "vdb", "file": "f.vdb", "emission": {"grid": "flame", "scale": 3,
          "blackbody": {"grid": "temperature", "scale": 1000, "offset": 200, "physical": true}},
          "velocity": {"grid": "vel", "scale": 0.5}},
        {"type": "vdb", "file": "g.vdb", "emission": {"grid": "heat"}}, {"type": "vdb", "file": "h.vdb"}]})";
  const SceneDesc d = parseSceneText(json, "scene.json", "/s");
  const EmissionDesc& e = d.media[0].emission;
  EXPECT_TRUE(e.enabled && e.blackbody && e.physical);
  EXPECT_EQ(e.grid, "flame");
  EXPECT_EQ(e.temperatureGrid, "temperature");
  EXPECT_EQ(e.scale, 3);
  EXPECT_EQ(e.temperatureScale, 1000);
  EXPECT_EQ(e.temperatureOffset, 200);
  EXPECT_TRUE(d.media[0].velocity.enabled);
  EXPECT_EQ(d.media[0].velocity.grid, "vel");
  EXPECT_EQ(d.media[0].velocity.scale, 0.5);
  const EmissionDesc& e1 = d.media[1].emission;
  EXPECT_TRUE(e1.enabled && !e1.blackbody);
  EXPECT_EQ(e1.color.r, 1);  // neither colour nor blackbody: colour 1
  EXPECT_EQ(e1.scale, 1);
  EXPECT_FALSE(d.media[2].emission.enabled);
  EXPECT_FALSE(d.media[2].velocity.enabled);
  EXPECT_EQ(d.camera.shutterOpen, 0);
  EXPECT_EQ(d.camera.shutterClose, 0);
  const SceneDesc d2 = parseSceneText(
      std::string(R"({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "shutter": [-0.25, 0.5]}})"),
      "scene.json", "/s");
  EXPECT_EQ(d2.camera.shutterOpen, -0.25);
  EXPECT_EQ(d2.camera.shutterClose, 0.5);
}

TEST(EmissionParse, BadInputNamesFileAndPath) {
  auto has = [](const std::string& msg, const std::string& phrase) {
    return msg.find(phrase) != std::string::npos
               ? ::testing::AssertionSuccess()
               : ::testing::AssertionFailure() << "\"" << phrase << "\" not in: " << msg;
  };
  EXPECT_TRUE(has(parseError("", R"("shutter": [0.5, 0.25])"),
                  "scene.json: camera.shutter: expected open <= close, got open 0.5 > close 0.25"));
  EXPECT_TRUE(has(parseError("", R"("shutter": [0.5])"), "scene.json: camera.shutter: expected [open, close]"));
  EXPECT_TRUE(has(parseError("", R"("shutter": [0, "a"])"), "scene.json: camera.shutter[1]: expected a number"));
  EXPECT_TRUE(
      has(parseError(
              R"({"type": "vdb", "file": "f.vdb", "emission": {"grid": "g", "color": 1, "blackbody": {"grid": "t"}}})"),
          "scene.json: media[0].emission: \"color\" and \"blackbody\" are exclusive"));
  EXPECT_TRUE(has(parseError(R"({"type": "vdb", "file": "f.vdb", "emission": {"color": 1}})"),
                  "scene.json: media[0].emission: missing required key \"grid\""));
  EXPECT_TRUE(has(parseError(R"({"type": "vdb", "file": "f.vdb", "emission": {"grid": "g", "scale": -1}})"),
                  "scene.json: media[0].emission.scale: expected a number >= 0, got -1"));
  EXPECT_TRUE(has(parseError(R"({"type": "vdb", "file": "f.vdb", "emission": {"grid": "g", "color": [1, -1, 0]}})"),
                  "scene.json: media[0].emission.color[1]"));
  EXPECT_TRUE(has(
      parseError(
          R"({"type": "vdb", "file": "f.vdb", "emission": {"grid": "g", "blackbody": {"grid": "t", "physcal": true}}})"),
      "scene.json: media[0].emission.blackbody: unknown key \"physcal\" (did you mean \"physical\"?"));
  EXPECT_TRUE(has(
      parseError(
          R"({"type": "vdb", "file": "f.vdb", "emission": {"grid": "g", "blackbody": {"grid": "t", "physical": 1}}})"),
      "scene.json: media[0].emission.blackbody.physical: expected true or false"));
  EXPECT_TRUE(has(parseError(R"({"type": "vdb", "file": "f.vdb", "velocity": {"grid": 3}})"),
                  "scene.json: media[0].velocity.grid: expected a string"));
  EXPECT_TRUE(has(parseError(R"({"type": "vdb", "file": "f.vdb", "velocity": {"grid": "v", "scale": "x"}})"),
                  "scene.json: media[0].velocity.scale: expected a number"));
  // Emission and velocity belong to vdb media only.
  EXPECT_TRUE(has(parseError(R"({"type": "homogeneous", "emission": {"grid": "g"}})"),
                  "scene.json: media[0]: unknown key \"emission\""));
}

// ---------------------------------------------------------------------------
// Grids by name: loading and validation

TEST(EmissionLoad, GridErrorsNameFileGridAndVoxel) {
  const std::string dir = tempDir();
  auto density = makeBoxGrid(4, 4, 4, 1.0, 0.1, openvdb::Vec3d(0));
  auto heat = named<openvdb::FloatGrid>(makeBoxGrid(4, 4, 4, 1.0, 0.1, openvdb::Vec3d(0)), "heat");
  auto temp = named<openvdb::FloatGrid>(makeBoxGrid(4, 4, 4, 1000.0, 0.1, openvdb::Vec3d(0)), "temperature");
  temp->tree().setValue(openvdb::Coord(1, 2, 3), -5.0f);
  auto vel = openvdb::Vec3SGrid::create(openvdb::Vec3s(0));
  vel->tree().setValue(openvdb::Coord(0, 0, 0), openvdb::Vec3s(3, 4, 0));
  vel->tree().setValue(openvdb::Coord(1, 0, 0), openvdb::Vec3s(0, 0, 1));
  vel->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  vel->setName("vel");
  auto coarse = named<openvdb::FloatGrid>(makeBoxGrid(4, 4, 4, 1.0, 0.2, openvdb::Vec3d(0)), "coarse");
  writeGrids(dir + "/f.vdb", {density, heat, temp, vel, coarse});
  auto med = [&](const std::string& extra) {
    return std::string("{") + kCam + R"(, "media": [{"type": "vdb", "file": "f.vdb")" + extra + "}]}";
  };
  auto has = [](const std::string& msg, const std::string& phrase) {
    return msg.find(phrase) != std::string::npos
               ? ::testing::AssertionSuccess()
               : ::testing::AssertionFailure() << "\"" << phrase << "\" not in: " << msg;
  };
  const std::string file = dir + "/f.vdb";
  EXPECT_TRUE(has(loadError(med(R"(, "emission": {"grid": "flame"})"), dir),
                  "test.json: media[0].emission.grid: VDB file \"" + file +
                      "\" has no grid named \"flame\"; it has: coarse, density, heat, temperature, vel"));
  EXPECT_TRUE(has(
      loadError(med(R"(, "emission": {"grid": "heat", "blackbody": {"grid": "temperature"}})"), dir),
      "test.json: media[0].emission.blackbody.grid: \"" + file +
          "\" grid \"temperature\": voxel (1, 2, 3) has temperature -5; temperature values must be finite and >= 0"));
  EXPECT_TRUE(has(loadError(med(R"(, "grid": "vel")"), dir),
                  "test.json: media[0]: \"" + file +
                      "\" grid \"vel\": grid is a vector grid (vec3s); density must be a scalar grid"));
  EXPECT_TRUE(has(loadError(med(R"(, "emission": {"grid": "vel"})"), dir), "emission must be a scalar grid"));
  EXPECT_TRUE(has(
      loadError(med(R"(, "velocity": {"grid": "heat"})"), dir),
      "test.json: media[0].velocity.grid: \"" + file + "\" grid \"heat\": grid type is float, expected a vec3 grid"));
  EXPECT_TRUE(has(loadError(med(R"(, "velocity": {"grid": "nope"})"), dir),
                  "has no grid named \"nope\"; it has: coarse, density, heat, temperature, vel"));
  EXPECT_TRUE(has(loadError(med(R"(, "emission": {"grid": "coarse"})"), dir),
                  "test.json: media[0].emission.grid: \"" + file + "\" grid \"coarse\" has a different transform"));
  // The valid combination loads, and `murk info` data shows the vec3 magnitudes.
  EXPECT_EQ(loadError(med(R"(, "emission": {"grid": "heat", "color": [1, 0.5, 0]}, "velocity": {"grid": "vel"})"), dir),
            "");
  const auto info = inspectVdbFile(file);
  ASSERT_EQ(info.size(), 5u);
  int seen = 0;
  for (const VdbGridInfo& g : info) {
    if (g.name == "vel") {
      ++seen;
      EXPECT_TRUE(g.hasMagnitude);
      EXPECT_FALSE(g.hasRange);
      EXPECT_DOUBLE_EQ(g.minMagnitude, 1.0);
      EXPECT_DOUBLE_EQ(g.maxMagnitude, 5.0);
    } else {
      EXPECT_FALSE(g.hasMagnitude) << g.name;
      EXPECT_TRUE(g.hasRange) << g.name;
    }
  }
  EXPECT_EQ(seen, 1);
}

// ---------------------------------------------------------------------------
// Known answers

namespace {

// A slab of n^2 x nz voxels of 0.05 ( [-1, 1]^2 x [0, nz * 0.05] counting the
// half-voxel ramps) in "density" and `emissionValue` in "heat"; a camera on
// the axis with a 5 degree field looks straight through it.
struct Slab {
  std::string dir;
  double depth;
};
Slab writeSlab(int nz, double emissionValue, double temperature = 0) {
  Slab s{tempDir(), nz * 0.05};
  auto d = makeBoxGrid(40, 40, nz, 1.0, 0.05, openvdb::Vec3d(-1, -1, 0));
  auto e = named<openvdb::FloatGrid>(makeBoxGrid(40, 40, nz, emissionValue, 0.05, openvdb::Vec3d(-1, -1, 0)), "heat");
  openvdb::GridPtrVec grids{d, e};
  if (temperature > 0) {
    // Two voxels wider than the emission, so T is constant wherever G > 0.
    auto t = named<openvdb::FloatGrid>(makeBoxGrid(1, 1, 1, 0.0, 0.05, openvdb::Vec3d(-1, -1, 0)), "temperature");
    t->clear();
    t->tree().denseFill(openvdb::CoordBBox(openvdb::Coord(-2), openvdb::Coord(41, 41, nz + 1)), float(temperature),
                        true);
    grids.push_back(t);
  }
  writeGrids(s.dir + "/slab.vdb", grids);
  return s;
}

std::string slabScene(const std::string& medium, const std::string& integrator, int spp) {
  return std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 8, 8, 5) +
         R"(, "media": [{"type": "vdb", "file": "slab.vdb", )" + medium + "}]" + R"(, "render": {"integrator": ")" +
         integrator + R"(", "spp": )" + std::to_string(spp) +
         // A fine step, so the closed form is tested to 1% (coarse steps: below).
         R"(, "march": {"mode": "fixed", "step": 0.005}}})";
}

}  // namespace

// An emitting, absorbing slab with eps proportional to sigma_t (one grid
// shape): L = eps / sigma_t (1 - exp(-sigma_t d)) per channel, whatever the
// ramps at the slab faces. Both integrators.
TEST(EmissionRender, EmittingAbsorbingSlabClosedForm) {
  const Slab slab = writeSlab(10, 1.0);
  const RGB sigmaA(1, 2, 3), color(1, 0.5, 0.25);
  const double scale = 2;
  for (const char* integrator : {"path", "photon"}) {
    const std::string json = slabScene(
        R"("sigma_a": [1, 2, 3], "sigma_s": 0, "emission": {"grid": "heat", "scale": 2, "color": [1, 0.5, 0.25]})",
        integrator, 256);
    const SceneDesc desc = parseSceneText(json, "test.json", slab.dir);
    auto scene = buildScene(desc);
    auto integ = makeIntegrator(*scene);
    RenderOptions opt;
    opt.threads = 2;
    opt.passes = true;  // the emission seen by the camera is all in the "emission" layer
    const RenderResult r = render(*scene, *integ, opt);
    ASSERT_GE(r.image.layers.size(), size_t(kPassCount));
    ASSERT_EQ(r.image.layers[kPassEmission].name, "emission");
    for (size_t i = 0; i < r.image.rgb.size(); ++i) {
      ASSERT_NEAR(r.image.layers[kPassEmission].data[i], r.image.rgb[i], 1e-5 * (1 + r.image.rgb[i])) << integrator;
      for (int p = 1; p < kPassCount; ++p) ASSERT_EQ(r.image.layers[p].data[i], 0.0f) << integrator << " pass " << p;
    }
    const ImageStats s = imageStats(r.image);
    for (int c = 0; c < 3; ++c) {
      const double eps = scale * color[c];
      const double expect = eps / sigmaA[c] * (1 - std::exp(-sigmaA[c] * slab.depth));
      EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.01 + 4 * s.stderr_[c] / expect) << integrator << " channel " << c;
    }
  }
}

// The photon marcher at its own steps (adaptive by default, and a coarse
// fixed step of 0.2 = 4 voxels, a third of the slab), with the slab's voxels
// aligned with the 8-voxel majorant cells (index z 0..9) and shifted off them
// (index z 3..12, the same place in the world). The ray's one step grid of
// random phase is carried over the majorant pieces, so the midpoint rule
// stays unbiased for the emission at any step and any alignment; the grid
// restarting at every piece read the shifted slab 3.7% high (the aligned one
// exactly), and the first piece's own midpoint (before that) 4% high. What
// is left at the coarse step is second order in sigma_t h: the step closed
// forms telescope to L = eps / sigma_t (1 - exp(-sigma_t tau_hat)), and the
// random count of points at the slab's faces makes tau_hat unbiased but
// exp(-sigma_t tau_hat) convex: -0.5, -0.8, -0.9% at sigma_t h = 0.2, 0.4,
// 0.6 (measured; 1.0005 at step 0.05, the views' 1/cos).
TEST(EmissionRender, PhotonMarcherCoarseStepsMatchClosedForm) {
  const Slab aligned = writeSlab(10, 1.0);
  const std::string shifted = tempDir();
  {
    auto box = [](const char* name) {
      auto g = openvdb::FloatGrid::create(0.0f);
      g->tree().denseFill(openvdb::CoordBBox(openvdb::Coord(0, 0, 3), openvdb::Coord(39, 39, 12)), 1.0f, true);
      auto xf = openvdb::math::Transform::createLinearTransform(0.05);
      xf->postTranslate(openvdb::Vec3d(-1, -1, -0.15));
      g->setTransform(xf);
      g->setName(name);
      return g;
    };
    writeGrids(shifted + "/slab.vdb", {box("density"), box("heat")});
  }
  const RGB sigmaA(1, 2, 3), color(1, 0.5, 0.25);
  for (const std::string& dir : {aligned.dir, shifted})
    for (const char* march : {"", R"(, "march": {"mode": "fixed", "step": 0.2})"}) {
      const std::string json = std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 8, 8, 5) +
                               R"(, "media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": [1, 2, 3], "sigma_s": 0, )"
                               R"("emission": {"grid": "heat", "scale": 2, "color": [1, 0.5, 0.25]}}])"
                               R"(, "render": {"integrator": "photon", "spp": 256)" +
                               march + "}}";
      const RenderResult r = renderJson(json, dir);
      const ImageStats s = imageStats(r.image);
      for (int c = 0; c < 3; ++c) {
        const double expect = 2 * color[c] / sigmaA[c] * (1 - std::exp(-sigmaA[c] * aligned.depth));
        EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.012 + 4 * s.stderr_[c] / expect)
            << (dir == shifted ? "shifted" : "aligned") << " march" << march << " channel " << c;
      }
    }
}

// Emission where sigma_t is 0 (majorant floor in emissive cells): L = eps d.
// Blackbody colour from a temperature grid with scale and offset, physical.
TEST(EmissionRender, PureEmitterColourAndBlackbody) {
  const Slab slab = writeSlab(8, 0.5, 1400.0);
  for (const char* integrator : {"path", "photon"}) {
    {
      const RenderResult r = renderJson(
          slabScene(R"("sigma_a": 0, "sigma_s": 0, "emission": {"grid": "heat", "color": [1, 2, 3]})", integrator, 64),
          slab.dir);
      const ImageStats s = imageStats(r.image);
      for (int c = 0; c < 3; ++c) {
        const double expect = 0.5 * (c + 1) * slab.depth;
        EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.01 + 4 * s.stderr_[c] / expect) << integrator << " channel " << c;
      }
    }
    {
      // T' = 1400 * 2 + 200 = 3000 K.
      const RenderResult r = renderJson(
          slabScene(
              R"("sigma_a": 0, "sigma_s": 0, "emission": {"grid": "heat", "scale": 4, "blackbody": {"grid": "temperature", "scale": 2, "offset": 200, "physical": true}})",
              integrator, 64),
          slab.dir);
      const ImageStats s = imageStats(r.image);
      const RGB b = blackbodyExact(3000, true);
      for (int c = 0; c < 3; ++c) {
        const double expect = 0.5 * 4 * b[c] * slab.depth;
        EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.01 + 4 * s.stderr_[c] / expect) << integrator << " channel " << c;
      }
    }
  }
}

namespace {

// Smooth positive fields on a 24^3 grid: density and an emission field of
// another shape (so eps / sigma_t varies along rays).
void writeHeterogeneous(const std::string& path) {
  initVdb();
  auto d = openvdb::FloatGrid::create(0.0f), e = openvdb::FloatGrid::create(0.0f);
  auto da = d->getAccessor(), ea = e->getAccessor();
  const int n = 24;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double u = (x + 0.5) / n, v = (y + 0.5) / n, w = (z + 0.5) / n;
        const double dens = 1.5 + std::sin(7 * u + 2 * w) * std::cos(5 * v) + 0.5 * std::sin(11 * w);
        const double em = std::max(0.0, std::sin(3.1 * u) * std::sin(3.1 * v) * std::sin(6 * w + 0.3) * 4);
        da.setValue(openvdb::Coord(x, y, z), float(std::max(0.0, dens)));
        if (em > 0) ea.setValue(openvdb::Coord(x, y, z), float(em));
      }
  for (auto* g : {d.get(), e.get()}) g->setTransform(openvdb::math::Transform::createLinearTransform(1.0 / n));
  d->setName("density");
  e->setName("flame");
  writeGrids(path, {d, e});
}

// L along r from a fine deterministic quadrature of the same fields:
// integral of eps(s) exp(-integral sigma_t) ds (midpoint rule, step h).
RGB quadrature(const Scene& scene, const Ray& r, double tMax, double h) {
  auto ctx = scene.media.makeContext();
  RGB L(0.0), tau(0.0);
  for (double t = 0.5 * h; t < tMax; t += h) {
    const Vec3 x = r.at(t);
    RGB a, s;
    scene.media.coefficients(x, *ctx, &a, &s);
    const RGB sigmaT = a + s;
    const RGB eps = scene.media.emission(x, *ctx);
    // Exact for constant coefficients over the step, as the half-steps bracket it.
    for (int c = 0; c < 3; ++c) {
      const double Tmid = std::exp(-(tau[c] + 0.5 * sigmaT[c] * h));
      L[c] += eps[c] * Tmid * h;
      tau[c] += sigmaT[c] * h;
    }
  }
  return L;
}

}  // namespace

// A heterogeneous emissive, scattering grid seen with max_depth 0 (emission
// attenuated by extinction, no scattering back): each integrator's estimate
// along fixed rays against a fine quadrature.
TEST(EmissionRender, HeterogeneousGridMatchesQuadrature) {
  const std::string dir = tempDir();
  writeHeterogeneous(dir + "/het.vdb");
  for (const char* integrator : {"path", "photon"}) {
    const std::string json =
        std::string("{") + camera("[0.5, 0.5, 3]", "[0.5, 0.5, 0]", 4, 4, 20) +
        R"(, "media": [{"type": "vdb", "file": "het.vdb", "sigma_a": [0.3, 0.6, 1], "sigma_s": [0.6, 0.4, 0.2], "emission": {"grid": "flame", "scale": 1.5, "color": [1, 0.6, 0.3]}}],
           "render": {"integrator": ")" +
        std::string(integrator) + R"(", "max_depth": 0,
             "march": {"mode": "fixed", "step": 0.004}}})";
    const SceneDesc desc = parseSceneText(json, "test.json", dir);
    auto scene = buildScene(desc);
    auto integ = makeIntegrator(*scene);
    integ->preprocess(1, false);
    ThreadState ts;
    ts.media = scene->media.makeContext();
    const Vec3 origins[] = {{0.3, 0.4, 3}, {0.5, 0.5, 3}, {0.62, 0.35, 3}, {0.8, 0.7, 3}};
    for (const Vec3& o : origins) {
      const Ray r{o, normalize(Vec3(0.05, -0.03, -1))};
      const RGB ref = quadrature(*scene, r, 6.0, 2e-4);
      const int n = std::string(integrator) == "path" ? 4000 : 64;
      RGB sum(0.0), sum2(0.0);
      for (int i = 0; i < n; ++i) {
        RNG rng(hashValues(7, uint64_t(i), 0x1234));
        PixelSample ps{hashValues(11, uint64_t(i)), 0, 1, 0};
        PathSamples samples(ps, rng);
        const RGB L = integ->Li(r, samples, rng, ts).L;
        sum += L;
        sum2 += L * L;
      }
      for (int c = 0; c < 3; ++c) {
        const double mean = sum[c] / n, se = std::sqrt(std::max(0.0, sum2[c] / n - mean * mean) / n);
        ASSERT_GT(ref[c], 0.05) << "test lacks signal";
        // The photon marcher's midpoint steps of 0.004 against 0.0002: ~0.5%.
        EXPECT_NEAR(mean / ref[c], 1.0, 4 * se / ref[c] + (std::string(integrator) == "path" ? 0.005 : 0.01))
            << integrator << " ray from " << o.x << "," << o.y << " channel " << c;
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Motion blur

namespace {

// An emitting box (sigma 0) of 8^3 voxels of 0.1 at the origin; a velocity
// grid that is V everywhere (its background), so at time t the box is seen
// translated by t V.
void writeMovingBox(const std::string& dir, const openvdb::Vec3s& V) {
  auto e = named<openvdb::FloatGrid>(makeBoxGrid(8, 8, 8, 1.0, 0.1, openvdb::Vec3d(0)), "density");
  auto v = openvdb::Vec3SGrid::create(V);
  v->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  v->setName("vel");
  writeGrids(dir + "/box.vdb", {e, v});
}

std::string boxScene(const std::string& shutter, const std::string& mediumExtra, int spp, int seed = 0) {
  return std::string("{") + camera("[0.35, 0.35, 4]", "[0.35, 0.35, 0]", 24, 6, 12, shutter.c_str()) +
         R"(, "media": [{"type": "vdb", "file": "box.vdb", "sigma_a": 0.5, "sigma_s": 0, "emission": {"grid": "density", "color": [1, 0.5, 0.2]})" +
         mediumExtra + "}], " + R"("render": {"integrator": "path", "seed": )" + std::to_string(seed) + R"(, "spp": )" +
         std::to_string(spp) + "}}";
}

}  // namespace

// A medium translating at constant velocity over the shutter renders as the
// mean of static renders at the shifted positions; majorants dilated over
// the shutter (the box moves out of its own cells).
TEST(MotionBlur, TranslatingMediumEqualsAverageOfShiftedStaticRenders) {
  const std::string dir = tempDir();
  writeMovingBox(dir, openvdb::Vec3s(0.6f, 0.1f, 0));
  const RenderResult blur =
      renderJson(boxScene(R"(, "shutter": [-0.5, 1])", R"(, "velocity": {"grid": "vel", "scale": 0.5})", 4096), dir);
  const int K = 24;
  std::vector<double> avg(blur.image.rgb.size(), 0.0);
  for (int k = 0; k < K; ++k) {
    const double t = -0.5 + 1.5 * (k + 0.5) / K;
    const std::string shift = ", \"transform\": {\"translate\": [" + std::to_string(0.5 * 0.6 * t) + ", " +
                              std::to_string(0.5 * 0.1 * t) + ", 0]}";
    // A seed per frame, so the frames' sampling errors average out.
    const RenderResult st = renderJson(boxScene("", shift, 256, k + 1), dir);
    for (size_t i = 0; i < avg.size(); ++i) avg[i] += st.image.rgb[i] / K;
  }
  // Column profiles (the motion is mostly along x): sums over rows and channels.
  const int W = blur.image.width, H = blur.image.height;
  std::vector<double> colB(W, 0.0), colS(W, 0.0);
  double meanB = 0, meanS = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        const size_t i = (size_t(y) * W + x) * 3 + c;
        colB[x] += blur.image.rgb[i];
        colS[x] += avg[i];
        meanB += blur.image.rgb[i];
        meanS += avg[i];
      }
  const double peak = *std::max_element(colS.begin(), colS.end());
  ASSERT_GT(peak, 1.0);
  EXPECT_NEAR(meanB / meanS, 1.0, 0.01);
  // Noise: ~0.7% of the peak per column here (measured from two seeds).
  for (int x = 0; x < W; ++x) EXPECT_NEAR(colB[x], colS[x], 0.03 * peak) << "column " << x;
  if (getenv("MURK_DEBUG"))
    for (int x = 0; x < W; ++x) printf("%d %.4f %.4f\n", x, colB[x], colS[x]);
  double maxDiff = 0;
  for (size_t i = 0; i < avg.size(); ++i) maxDiff = std::max(maxDiff, std::abs(avg[i] - blur.image.rgb[i]));
  // The blur is visible: the static render at t = 0 differs.
  const RenderResult still = renderJson(boxScene("", "", 128), dir);
  double diff0 = 0;
  for (size_t i = 0; i < avg.size(); ++i)
    diff0 = std::max(diff0, std::abs(double(still.image.rgb[i]) - blur.image.rgb[i]));
  EXPECT_GT(diff0, 10 * maxDiff / 3) << "the blur must be much larger than the noise";
}

TEST(MotionBlur, ZeroShutterIsBitIdenticalToNoVelocity) {
  const std::string dir = tempDir();
  writeMovingBox(dir, openvdb::Vec3s(2, 0, 0));
  for (const char* integrator : {"path", "photon"}) {
    auto withIntegrator = [&](std::string json) {
      json.replace(json.find("\"path\""), 6, std::string("\"") + integrator + "\"");
      return json;
    };
    // A light too, so the photon integrator traces photons through the medium.
    auto lit = [](std::string json) {
      json.replace(json.find("\"media\""), 8,
                   R"("lights": [{"type": "point", "position": [0.3, 2, 0.3], "intensity": 3}], "media":)");
      return json;
    };
    const RenderResult a = renderJson(
        withIntegrator(lit(boxScene(R"(, "shutter": [0, 0])", R"(, "velocity": {"grid": "vel"})", 16))), dir);
    const RenderResult b = renderJson(withIntegrator(lit(boxScene("", "", 16))), dir);
    ASSERT_EQ(a.image.rgb.size(), b.image.rgb.size());
    EXPECT_EQ(0, std::memcmp(a.image.rgb.data(), b.image.rgb.data(), a.image.rgb.size() * sizeof(float))) << integrator;
  }
}

// ---------------------------------------------------------------------------
// Emission lighting a surface

// A diffuse floor under an emitting, non-absorbing slab: irradiance at the
// floor point o is E = integral of eps(x) cos(theta) / r^2 dV over the slab
// (each direction's radiance is the integral of eps along it), and the floor
// reflects L = albedo / pi * E. The integral is a fine deterministic
// quadrature of the same trilinear field; the camera sits below the slab.
TEST(EmissionRender, EmittingSlabLightsADiffuseFloor) {
  const std::string dir = tempDir();
  auto g = makeBoxGrid(40, 4, 40, 1.0, 0.05, openvdb::Vec3d(-0.975, 1.0, -0.975));
  writeGrids(dir + "/slab.vdb", {g});
  const std::string json = std::string("{") + camera("[0, 0.5, 2.5]", "[0, 0, 0]", 4, 4, 0.5) +
                           R"(, "materials": {"floor": {"type": "diffuse", "albedo": 0.8}},
         "shapes": [{"type": "quad", "corner": [-5, 0, 5], "u": [10, 0, 0], "v": [0, 0, -10], "material": "floor"}],
         "media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 0, "sigma_s": 0, "emission": {"grid": "density", "scale": 3, "color": [1, 0.5, 0.25]}}],
         "render": {"integrator": "path", "spp": 2048, "max_depth": 1}})";
  const SceneDesc desc = parseSceneText(json, "test.json", dir);
  auto scene = buildScene(desc);
  const double E = slabFloorIrradiance(*scene);
  ASSERT_GT(E, 0.1);
  auto integ = makeIntegrator(*scene);
  RenderOptions opt;
  opt.threads = 2;
  const RenderResult r = render(*scene, *integ, opt);
  expectFloorUnderSlab(imageStats(r.image), E, 0.01, "floor under emitting slab");
}

// The emissive-voxel sampler of NEE: voxels chosen in proportion to their
// largest eps channel (chi-square over voxels), points uniform in the dual
// cell, the returned pdf equal to emissionPdf(x), and pdf integrating to 1.
#include "chi2.h"
TEST(EmissionNee, VoxelSamplerChiSquareAndPdf) {
  const std::string dir = tempDir();
  initVdb();
  auto d = makeBoxGrid(1, 1, 1, 1.0, 0.2, openvdb::Vec3d(0.1, 0, 0));
  auto e = openvdb::FloatGrid::create(0.0f);
  e->setTransform(d->transform().copy());
  e->setName("flame");
  const float vals[6] = {1, 2, 0.5f, 4, 3, 0.25f};
  for (int i = 0; i < 6; ++i) e->tree().setValue(openvdb::Coord(i % 3, i / 3, 0), vals[i]);
  writeGrids(dir + "/e.vdb", {d, e});
  const std::string json =
      std::string("{") + kCam +
      R"(, "media": [{"type": "vdb", "file": "e.vdb", "emission": {"grid": "flame", "color": [0.5, 2, 1]}}]})";
  auto scene = buildScene(parseSceneText(json, "test.json", dir));
  auto ctx = scene->media.makeContext();
  RNG rng(42);
  const int n = 60000;
  std::vector<double> counts(6, 0.0);
  const double vox = 0.2 * 0.2 * 0.2;
  for (int k = 0; k < n; ++k) {
    Vec3 x;
    double pdf = 0;
    ASSERT_TRUE(scene->media.sampleEmission(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(),
                                            &x, &pdf));
    ASSERT_NEAR(pdf, scene->media.emissionPdf(x, *ctx), 1e-9 * pdf);
    // Index of the dual cell (origin (0.1, 0, 0), voxel 0.2).
    const int ix = int(std::floor((x.x - 0.1) / 0.2 + 0.5)), iy = int(std::floor(x.y / 0.2 + 0.5));
    ASSERT_TRUE(ix >= 0 && ix < 3 && iy >= 0 && iy < 2) << x.x << " " << x.y;
    counts[iy * 3 + ix] += 1;
    ASSERT_NEAR(pdf * vox, vals[iy * 3 + ix] / 10.75, 1e-6);
  }
  double chi2 = 0;
  for (int i = 0; i < 6; ++i) {
    const double expect = n * vals[i] / 10.75;
    chi2 += sqr(counts[i] - expect) / expect;
  }
  EXPECT_GT(chi2PValue(chi2, 5), 1e-3) << "chi2 " << chi2;
  // Integral of the pdf over a box around the grid, by uniform sampling.
  double sum = 0;
  const int m = 200000;
  const Vec3 lo(-0.2, -0.2, -0.2), hi(0.8, 0.6, 0.2);
  const double V = (hi.x - lo.x) * (hi.y - lo.y) * (hi.z - lo.z);
  for (int k = 0; k < m; ++k) {
    const Vec3 x(lo.x + (hi.x - lo.x) * rng.uniform(), lo.y + (hi.y - lo.y) * rng.uniform(),
                 lo.z + (hi.z - lo.z) * rng.uniform());
    sum += scene->media.emissionPdf(x, *ctx) * V;
  }
  EXPECT_NEAR(sum / m, 1.0, 0.02);
}
