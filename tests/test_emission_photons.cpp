// Format 1.1 emission in the photon integrator: emissive media emit photons.
// Known answers with grids built in code: the photon emission sampler's flux
// is unbiased for the emitted power 4 pi integral eps dV (per channel), and
// a floor lit only by an emitting slab (alone, and beside scattering smoke)
// renders in `photon` as in `path` / a deterministic quadrature.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/rng.h"
#include "integrators/integrator.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

template <typename GridT>
typename GridT::Ptr named(typename GridT::Ptr g, const char* name) {
  g->setName(name);
  return g;
}

// 4 pi integral of eps over the medium's support by a midpoint rule (4 points
// per voxel edge of 0.05) over [lo, hi].
RGB emittedPower(const Scene& scene, const Vec3& lo, const Vec3& hi, double time = 0) {
  auto ctx = scene.media.makeContext();
  if (time != 0) scene.media.setTime(*ctx, time);
  const double h = 0.0125;
  RGB P(0.0);
  for (double x = lo.x + 0.5 * h; x < hi.x; x += h)
    for (double y = lo.y + 0.5 * h; y < hi.y; y += h)
      for (double z = lo.z + 0.5 * h; z < hi.z; z += h) P += scene.media.emission(Vec3(x, y, z), *ctx) * (h * h * h);
  return P * (4 * kPi);
}

// n draws of sampleEmittedPhoton at the context's time: every point where
// the medium emits, the mean flux within tol (plus 4 SE) of `expect` per
// channel.
void expectMeanFlux(const Scene& scene, MediaContext& ctx, uint64_t seed, const RGB& expect, double tol,
                    const std::string& what) {
  RNG rng(seed);
  const int n = 200000;
  RGB sum(0.0), sum2(0.0);
  for (int i = 0; i < n; ++i) {
    Vec3 x;
    RGB f;
    const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform(), u4 = rng.uniform();
    ASSERT_TRUE(scene.media.sampleEmittedPhoton(u0, u1, u2, u3, u4, ctx, &x, &f)) << what;
    ASSERT_GT(scene.media.emission(x, ctx).maxComponent(), 0.0) << what;
    sum += f;
    sum2 += f * f;
  }
  for (int c = 0; c < 3; ++c) {
    const double mean = sum[c] / n, se = std::sqrt(std::max(0.0, sum2[c] / n - mean * mean) / n);
    EXPECT_NEAR(mean / expect[c], 1.0, tol + 4 * se / expect[c]) << what << " channel " << c;
  }
}

const char* kFloor =
    R"("materials": {"floor": {"type": "diffuse", "albedo": 0.8}},
       "shapes": [{"type": "quad", "corner": [-5, 0, 5], "u": [10, 0, 0], "v": [0, 0, -10], "material": "floor"}])";

}  // namespace

// The mean flux of sampleEmittedPhoton equals the emitted power per channel,
// for a colour emission (every draw exact) and a blackbody one whose
// temperature varies across the grid (so eps / pdf varies); the quadrature
// covers the half voxel outside the active voxels, which the sampler must
// reach too.
TEST(EmissionPhotons, SamplerFluxIsUnbiasedForEmittedPower) {
  const std::string dir = tempDir();
  auto g = named<openvdb::FloatGrid>(makeBoxGrid(6, 4, 5, 1.0, 0.05, openvdb::Vec3d(0, 0, 0)), "heat");
  // A ramp in the values too: voxel (i, j, k) = 1 + i + 2 k.
  for (auto it = g->beginValueOn(); it; ++it) it.setValue(float(1 + it.getCoord().x() + 2 * it.getCoord().z()));
  // Temperature one voxel wider than the emission, on the same transform (a varying T wherever G > 0).
  auto t = named<openvdb::FloatGrid>(makeBoxGrid(1, 1, 1, 0.0, 0.05, openvdb::Vec3d(0, 0, 0)), "temperature");
  t->clear();
  t->tree().denseFill(openvdb::CoordBBox(openvdb::Coord(-1), openvdb::Coord(6, 4, 5)), 1.0f, true);
  for (auto it = t->beginValueOn(); it; ++it)
    it.setValue(float(1500 + 200 * it.getCoord().x() + 100 * it.getCoord().y()));
  writeGrids(dir + "/e.vdb", {g, t});
  for (const char* emission : {R"({"grid": "heat", "scale": 2, "color": [1, 0.5, 0.25]})",
                               R"({"grid": "heat", "scale": 2, "blackbody": {"grid": "temperature"}})"}) {
    const std::string json =
        std::string(R"({"camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [2, 2]},)") +
        R"("media": [{"type": "vdb", "file": "e.vdb", "grid": "heat", "sigma_a": 0, "sigma_s": 0, "emission": )" +
        emission + "}]}";
    const SceneDesc desc = parseSceneText(json, "test.json", dir);
    auto scene = buildScene(desc);
    const RGB expect = emittedPower(*scene, Vec3(-0.1, -0.1, -0.1), Vec3(0.35, 0.25, 0.3));
    auto ctx = scene->media.makeContext();
    // The quadrature's midpoint rule on the trilinear ramps: well below 0.2%.
    expectMeanFlux(*scene, *ctx, 7, expect, 0.002, emission);
  }
}

// Motion blur: photons leave a moving emitter with the power it has at
// their time. Under the format's lookup eps_t(x) = eps(x - t s V(x)) a
// divergent field changes that power: with V(x) = a (x - c) it is the
// time-0 power over (1 - t a)^3 (0.343 at t a = 0.3, 2.74 at t a = -0.4),
// which a sampler that moved time-0 points without their Jacobian missed.
TEST(EmissionPhotons, SamplerFluxFollowsADivergentVelocityField) {
  const std::string dir = tempDir();
  auto g = named<openvdb::FloatGrid>(makeBoxGrid(6, 4, 5, 1.0, 0.05, openvdb::Vec3d(0, 0, 0)), "heat");
  for (auto it = g->beginValueOn(); it; ++it) it.setValue(float(1 + it.getCoord().x() + 2 * it.getCoord().z()));
  // V(x) = a (x - c) (+ b (x - c)_x^2 along x: a Jacobian that varies over
  // the emitter) on voxels of 0.05 well past the support at either time
  // (trilinear interpolation of the linear field is exact).
  const double a = 1.0;
  const openvdb::Vec3d c(0.125, 0.075, 0.1);
  for (double b : {0.0, 1.0}) {
    auto v = openvdb::Vec3SGrid::create(openvdb::Vec3s(0));
    v->setTransform(openvdb::math::Transform::createLinearTransform(0.05));
    v->setName("vel");
    auto acc = v->getAccessor();
    for (int i = -12; i <= 18; ++i)
      for (int j = -12; j <= 16; ++j)
        for (int k = -12; k <= 17; ++k) {
          const openvdb::Vec3d d = v->indexToWorld(openvdb::Coord(i, j, k)) - c;
          acc.setValue(openvdb::Coord(i, j, k), openvdb::Vec3s(a * d + openvdb::Vec3d(b * d.x() * d.x(), 0, 0)));
        }
    writeGrids(dir + "/e.vdb", {g, v});
    const std::string json =
        R"({"camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [2, 2], "shutter": [-0.5, 0.5]},
            "media": [{"type": "vdb", "file": "e.vdb", "grid": "heat", "sigma_a": 0, "sigma_s": 0,
                       "emission": {"grid": "heat", "scale": 2, "color": [1, 0.5, 0.25]},
                       "velocity": {"grid": "vel"}}]})";
    auto scene = buildScene(parseSceneText(json, "test.json", dir));
    const RGB still = emittedPower(*scene, Vec3(-0.1, -0.1, -0.1), Vec3(0.35, 0.25, 0.3));
    for (double t : {0.3, -0.4}) {
      const RGB expect = emittedPower(*scene, Vec3(-0.3, -0.3, -0.3), Vec3(0.6, 0.45, 0.5), t);
      // The quadrature itself follows the closed form of the linear field.
      if (b == 0) {
        EXPECT_NEAR(expect[0] / still[0] * std::pow(1 - t * a, 3), 1.0, 0.01) << t;
      }
      auto ctx = scene->media.makeContext();
      scene->media.setTime(*ctx, t);
      expectMeanFlux(*scene, *ctx, 11, expect, 0.005, "b " + std::to_string(b) + " t " + std::to_string(t));
    }
  }
}

namespace {

// A 2 x 0.2 x 2 emitting slab 1 above the floor, the camera looking at the
// floor from below the slab; optionally a scattering smoke box beside it.
std::string floorScene(const std::string& integrator, bool smoke, int spp) {
  std::string media =
      R"([{"type": "vdb", "file": "slab.vdb", "sigma_a": 0, "sigma_s": 0, "emission": {"grid": "density", "scale": 3, "color": [1, 0.5, 0.25]}})";
  if (smoke) media += R"(, {"type": "vdb", "file": "smoke.vdb", "sigma_a": 0.5, "sigma_s": 4})";
  media += "]";
  return std::string(R"({"camera": {"position": [0, 0.5, 2.5], "look_at": [0, 0, 0], "fov": )") +
         (smoke ? "40" : "30") + R"(, "resolution": [16, 12]}, )" + kFloor + R"(, "media": )" + media +
         R"(, "render": {"integrator": ")" + integrator + R"(", "spp": )" + std::to_string(spp) +
         // The marcher's midpoint rule on the slab's ramps (0.2 by default here) is 10% off on gather rays.
         R"(, "max_depth": 4, "march": {"mode": "fixed", "step": 0.01}}})";
}

std::string writeFloorGrids() {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(40, 4, 40, 1.0, 0.05, openvdb::Vec3d(-0.975, 1.0, -0.975))});
  writeGrids(dir + "/smoke.vdb", {makeBoxGrid(12, 16, 12, 1.0, 0.05, openvdb::Vec3d(1.2, 0.1, -0.3))});
  return dir;
}

ImageStats renderStats(const std::string& json, const std::string& dir) {
  return imageStats(renderJson(json, dir).image);
}

}  // namespace

// The floor under the slab, no light at all: before emissive media emitted
// photons the photon integrator rendered it black. A 30 degree view of the
// floor (many kernel radii: a narrow view is one density estimate, whose
// noise at k = 64 is ~12%) against the path tracer, which matches the
// quadrature irradiance (EmissionRender.EmittingSlabLightsADiffuseFloor).
TEST(EmissionPhotons, SlabLightsFloorPhotonMatchesPath) {
  const std::string dir = writeFloorGrids();
  const ImageStats p = renderStats(floorScene("path", false, 256), dir);
  const ImageStats q = renderStats(floorScene("photon", false, 4), dir);
  for (int c = 0; c < 3; ++c)
    // Fixed tolerance: the images' stderr is mostly the floor's variation
    // over pixels, not noise (path's noise in the mean is ~0.5% here).
    EXPECT_NEAR(q.mean[c] / p.mean[c], 1.0, 0.03) << "channel " << c;
  std::printf("floor under slab: path mean %.5f (stderr %.5f), photon mean %.5f\n", p.mean[0], p.stderr_[0], q.mean[0]);
}

// The slab beside a scattering smoke box, the camera seeing floor, smoke and
// the slab itself: photon and path image means agree (the slab seen directly
// is the marcher's emission, the smoke lit by the slab comes only from the
// slab's photons).
TEST(EmissionPhotons, SlabAndSmokePhotonMatchesPath) {
  const std::string dir = writeFloorGrids();
  const ImageStats p = renderStats(floorScene("path", true, 256), dir);
  const ImageStats q = renderStats(floorScene("photon", true, 4), dir);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(q.mean[c] / p.mean[c], 1.0, 0.04) << "channel " << c;  // fixed, as above
  std::printf("slab + smoke: path mean %.5f (stderr %.5f), photon mean %.5f\n", p.mean[0], p.stderr_[0], q.mean[0]);
}

namespace {

// A hot box above a glass sphere over a diffuse floor, alone or with a dim
// quad light (which runs a caustic pass); the camera sees the sphere and the
// fire's caustic under it.
std::string fireThroughGlass(const std::string& integrator, int spp, int seed, bool finalGather, bool quad) {
  const std::string light =
      R"("lights": [{"type": "quad", "corner": [1.5, 2.5, -0.5], "u": [0.5, 0, 0], "v": [0, 0, 0.5], "radiance": 1}],)";
  return R"({"camera": {"position": [0, 2.2, 2.2], "look_at": [0, 0.2, 0], "fov": 40, "resolution": [40, 30]},)" +
         (quad ? light : std::string()) +
         R"("materials": {"floor": {"type": "diffuse", "albedo": 0.7}, "glass": {"type": "glass", "ior": 1.5}},
    "shapes": [{"type": "quad", "corner": [-3, 0, 3], "u": [6, 0, 0], "v": [0, 0, -6], "material": "floor"},
               {"type": "sphere", "center": [0, 0.8, 0], "radius": 0.35, "material": "glass"}],
    "media": [{"type": "vdb", "file": "fire.vdb", "sigma_a": 1, "sigma_s": 0,
               "emission": {"grid": "density", "color": [40, 20, 8]}}],
    "render": {"integrator": ")" +
         integrator + R"(", "spp": )" + std::to_string(spp) + R"(, "seed": )" + std::to_string(seed) +
         R"(, "max_depth": 8, "final_gather": {"rays": )" + (finalGather ? "16" : "0") + "}}}";
}

}  // namespace

// Final-gather rays follow specular bounces and pick up the emission they
// march through, so they see the fire through the glass: its photons'
// caustics on the floor must not reach the camera's hit through the caustic
// map as well. With final gathering photon agrees with photon without it and
// with path (the image mean; photon reads 3-4% low on both). Before session
// 13 the fire alone read +31% with final gathering: the main pass stored its
// caustics in the caustic map, which the camera's hit reads beside the
// gather rays.
TEST(EmissionPhotons, FireThroughGlassIsCountedOnceWithFinalGathering) {
  const std::string dir = tempDir();
  writeGrids(dir + "/fire.vdb", {makeBoxGrid(8, 4, 8, 1.0, 0.05, openvdb::Vec3d(-0.175, 1.425, -0.175))});
  for (const bool quad : {false, true}) {
    const ImageStats path = renderStats(fireThroughGlass("path", 256, 1, false, quad), dir);
    double fg = 0, plain = 0;
    for (int seed = 1; seed <= 2; ++seed) {
      fg += renderStats(fireThroughGlass("photon", 4, seed, true, quad), dir).mean[0] / 2;
      plain += renderStats(fireThroughGlass("photon", 4, seed, false, quad), dir).mean[0] / 2;
    }
    const char* what = quad ? "fire and quad" : "fire alone";
    EXPECT_NEAR(fg / plain, 1.0, 0.06) << what;
    EXPECT_NEAR(fg / path.mean[0], 1.0, 0.06) << what;
    EXPECT_NEAR(plain / path.mean[0], 1.0, 0.06) << what;
    std::printf("fire through glass, %s: path %.5f, photon %.5f, with final gathering %.5f\n", what, path.mean[0],
                plain, fg);
  }
}
