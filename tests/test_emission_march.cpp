// The photon integrator's marcher on emission, where a ray crosses several
// majorant cells (8 voxels each) and its step is long against the medium:
// every piece of the ray must get a step grid of random phase, closed at
// the piece's end as it is opened at its start, or the midpoint rule turns
// deterministic and biased. Known answers with grids built in code: a thin
// emitting slab (4 voxels of 0.05, value 1, eps 3 x (1, 0.5, 0.25), no
// absorption) seen straight through (L = integral of eps along the ray, for
// the trilinear box exactly 3 * 4 * 0.05 / cos theta), and the floor under it
// through final-gather rays (which march at the long maximum step, 32 voxels):
// a 0.5 degree view of one floor point against a quadrature of its irradiance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "integrators/integrator.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

const char* kSlabMedia =
    R"("media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 0, "sigma_s": 0, "emission": {"grid": "density", "scale": 3, "color": [1, 0.5, 0.25]}}])";

std::string writeThinSlab() {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(40, 4, 40, 1.0, 0.05, openvdb::Vec3d(-0.975, 1.0, -0.975))});
  return dir;
}

ImageStats renderStats(const std::string& json, const std::string& dir) {
  return imageStats(renderJson(json, dir).image);
}

}  // namespace

// Camera rays straight up through the slab (y in [0.95, 1.2] with the
// trilinear ramps; majorant cells split it at y = 1), at a fixed step of
// 1.6 (longer than the slab) and at the default adaptive steps. With one
// phase per ray the second cell's only point sat at its fixed midpoint
// (y = 1.2 or 1.1 depending on the cell's clipping): 8-12% off.
TEST(EmissionMarch, CoarseStepThroughSeveralCellsMatchesLineIntegral) {
  const std::string dir = writeThinSlab();
  // At the long step a ray's one point lands in the slab with probability ~1/6
  // (weight 1.6): unbiased but noisy, hence the samples.
  for (const char* march : {R"(, "spp": 1024, "march": {"mode": "fixed", "step": 1.6})", R"(, "spp": 64)"}) {
    const std::string json =
        std::string(R"({"camera": {"position": [0.013, 0.5, 0.021], "look_at": [0.013, 2, 0.021], )"
                    R"("up": [0, 0, -1], "fov": 4, "resolution": [8, 8]}, )") +
        kSlabMedia + R"(, "render": {"integrator": "photon")" + march + "}}";
    const ImageStats s = renderStats(json, dir);
    // cos theta over a 4 degree view: 1/cos within 0.05%.
    const RGB color(1, 0.5, 0.25);
    for (int c = 0; c < 3; ++c) {
      const double expect = 3 * 4 * 0.05 * color[c];
      EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.01 + 4 * s.stderr_[c] / expect) << "march" << march << " channel " << c;
    }
    std::printf("through the slab%s: %.5f expect %.5f (stderr %.5f)\n", march, s.mean[0], 0.6, s.stderr_[0]);
  }
}

// The floor point under the slab with final gathering (64 rays per sample):
// its radiance is albedo / pi times E = integral eps cos / r^2 dV, all of it
// from gather rays marching through the slab (no photon map is read there:
// the slab neither scatters nor is hit by gather rays). Read 9% high (0.322
// against 0.2955, 4 seeds of a 16 x 12 view) when each piece restarted the grid.
TEST(EmissionMarch, FinalGatherThroughThinSlabMatchesQuadrature) {
  const std::string dir = writeThinSlab();
  const std::string json =
      std::string(R"({"camera": {"position": [0, 0.5, 2.5], "look_at": [0, 0, 0], "fov": 0.5, )"
                  R"("resolution": [4, 4]}, )") +
      R"("materials": {"floor": {"type": "diffuse", "albedo": 0.8}},
       "shapes": [{"type": "quad", "corner": [-5, 0, 5], "u": [10, 0, 0], "v": [0, 0, -10], "material": "floor"}], )" +
      kSlabMedia +
      R"(, "render": {"integrator": "photon", "spp": 256, "max_depth": 4, "final_gather": {"rays": 64}, )"
      // Fixed steps (camera rays 0.01; gather rays take the maximum, 1.6), as
      // the anomaly was seen: the adaptive rule's halving hid part of it (+3.5%).
      R"("march": {"mode": "fixed", "step": 0.01}, )"
      // No photon map is read at the floor point: few photons.
      R"("photons": {"direct": 1000, "indirect": 1000}}})";
  const SceneDesc desc = parseSceneText(json, "test.json", dir);
  auto scene = buildScene(desc);
  const double E = slabFloorIrradiance(*scene);
  ASSERT_GT(E, 0.1);
  expectFloorUnderSlab(renderStats(json, dir), E, 0.015, "final gather under the slab");
}

// The adaptive step control halves a step when its point's value differs
// from the previous point's by more than the tolerance: the steps then
// depend on the values they sample, and the midpoint rule is no longer
// unbiased for the line integral of eps, whatever the grid's random phase.
// Emissive media march one fixed grid of random phase, exact in expectation
// for any eps. Known answer: a slab of 48 voxel layers of 0.025 along y in
// blocks of 4 equal layers, block values in [0.1, 1] from a fixed
// pseudo-random sequence, no absorption, seen straight through: the
// trilinear eps along y is piecewise linear through the layer values, so
// its integral is 0.025 * 3 * sum_i v_i (times the colour). The adaptive
// rule read 1.65% low here (stderr 0.02%; 0.1% to 1.6% low for seeds 1-8
// of the sequence, one 0.4% high), fixed steps +0.04% (the 4 degree view's
// 1/cos).
TEST(EmissionMarch, DefaultStepsThroughVaryingLayersMatchLineIntegral) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  constexpr int kLayers = 48, kBlock = 4;
  double sum = 0;
  uint32_t state = 6;
  for (int b = 0; b < kLayers / kBlock; ++b) {
    state = state * 1664525u + 1013904223u;
    const float v = float(0.1 + 0.9 * double((state >> 8) & 0xFFFFu) / 65535.0);
    sum += kBlock * double(v);
    g->tree().denseFill(
        openvdb::CoordBBox(openvdb::Coord(0, b * kBlock, 0), openvdb::Coord(39, b * kBlock + kBlock - 1, 39)), v, true);
  }
  auto xf = openvdb::math::Transform::createLinearTransform(0.025);
  xf->postTranslate(openvdb::Vec3d(-0.4875, 1.0, -0.4875));
  g->setTransform(xf);
  g->setName("density");
  g->setGridClass(openvdb::GRID_FOG_VOLUME);
  writeGrids(dir + "/layers.vdb", {g});
  const std::string json =
      R"({"camera": {"position": [0.013, 0.5, 0.021], "look_at": [0.013, 2, 0.021], "up": [0, 0, -1], )"
      R"("fov": 4, "resolution": [8, 8]}, )"
      R"("media": [{"type": "vdb", "file": "layers.vdb", "sigma_a": 0, "sigma_s": 0, )"
      R"("emission": {"grid": "density", "scale": 3, "color": [1, 0.5, 0.25]}}], )"
      R"("render": {"integrator": "photon", "spp": 64}})";
  const ImageStats s = renderStats(json, dir);
  const RGB color(1, 0.5, 0.25);
  for (int c = 0; c < 3; ++c) {
    // cos theta over a 4 degree view: 1/cos within 0.05%.
    const double expect = 3 * 0.025 * sum * color[c];
    EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.002 + 4 * s.stderr_[c] / expect) << "channel " << c;
  }
  std::printf("through the layers: %.5f expect %.5f (stderr %.5f)\n", s.mean[0], 3 * 0.025 * sum, s.stderr_[0]);
}
