// The path tracer's occlusion-aware light selection
// (integrators/light_visibility.h): the factors see what shadows a point,
// are a deterministic function of the point, stay off where they cannot help,
// and leave the image's mean where the single-light images put it.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "integrators/light_visibility.h"
#include "test_util.h"

namespace murk {
namespace {

// A dense slab (optical depth 12 across its 2 units of height) under a quad
// light, an environment around it; camera from the side.
std::string slabScene(const std::string& lights, const std::string& extraShapes = "", int seed = 3, int spp = 4,
                      const std::string& extraMaterials = "", bool withMedium = true) {
  const std::string medium = withMedium ? R"(
    "media": [{"type": "homogeneous", "min": [-1.5, 0, -1.5], "max": [1.5, 2, 1.5],
               "sigma_a": 0.5, "sigma_s": 5.5, "phase": {"type": "hg", "g": 0.3}}],)"
                                        : "";
  return std::string(R"({
    "camera": {"position": [0, 1, 5], "look_at": [0, 1, 0], "fov": 40, "resolution": [24, 18]},
    "lights": [)") +
         lights + R"(],
    "materials": {"floor": {"type": "diffuse", "albedo": 0.6})" +
         extraMaterials + R"(},
    "shapes": [)" +
         extraShapes + R"(
      {"type": "quad", "corner": [-3, 0, 3], "u": [6, 0, 0], "v": [0, 0, -6], "material": "floor"}
    ],)" +
         medium + R"(
    "render": {"integrator": "path", "spp": )" +
         std::to_string(spp) + R"(, "max_depth": 8, "seed": )" + std::to_string(seed) + R"(}
  })";
}
const char* kQuad = R"({"type": "quad", "corner": [-0.5, 3, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 20})";
const char* kEnv = R"({"type": "environment", "radiance": 0.3})";
const char* kBlackQuadShape =
    R"({"type": "quad", "corner": [-0.5, 3, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "material": "black"},)";

std::unique_ptr<Scene> build(const std::string& json) {
  return buildScene(parseSceneText(json, "test.json", test::tempDir()));
}

TEST(LightVisibility, FactorsSeeTheShadow) {
  auto scene = build(slabScene(std::string(kQuad) + ", " + kEnv));
  const LightVisibility vis(*scene);
  ASSERT_TRUE(vis.active());
  double top[LightVisibility::kMaxLights], bottom[LightVisibility::kMaxLights];
  ASSERT_NE(vis.factors(Vec3(0, 1.99, 0), top), nullptr);
  ASSERT_NE(vis.factors(Vec3(1.45, 0.5, 0), bottom), nullptr);
  const double d = LightVisibility::kDelta;
  // The quad (light 0) is seen from the slab's top face, hidden low on its
  // side behind optical depth ~10: phi falls to the floor there.
  EXPECT_GT(top[0], 0.75);
  EXPECT_LT(bottom[0], d + 0.02);
  EXPECT_GE(bottom[0], d);
  // The environment still reaches that point through the thin layer
  // beside it.
  EXPECT_GT(bottom[1], bottom[0] + 0.05);
  for (double p : {top[0], top[1], bottom[0], bottom[1]}) {
    EXPECT_GE(p, d);
    EXPECT_LE(p, 1.0);
  }
  EXPECT_GT(vis.points(), 0u);
  // Far outside the media's bounds nothing changes.
  double far[LightVisibility::kMaxLights];
  vis.factors(Vec3(40, 0, 0), far);
  EXPECT_EQ(far[0], 1.0);
  EXPECT_EQ(far[1], 1.0);
}

TEST(LightVisibility, OffWhereItCannotHelp) {
  // One light: selection is 1 anyway (single-light images stay bit-identical).
  EXPECT_FALSE(LightVisibility(*build(slabScene(kQuad))).active());
  // No media: surfaces-only scenes keep the unoccluded importance.
  EXPECT_FALSE(LightVisibility(*build(slabScene(std::string(kQuad) + ", " + kEnv, "", 3, 4, "", false))).active());
}

TEST(LightVisibility, SameFactorsInAnyOrderAndThreadCount) {
  auto scene = build(slabScene(std::string(kQuad) + ", " + kEnv));
  std::vector<Vec3> pts;
  RNG rng(7);
  for (int i = 0; i < 400; ++i)
    pts.push_back(Vec3(-1.5 + 3 * rng.uniform(), 2 * rng.uniform(), -1.5 + 3 * rng.uniform()));
  // Reference: one thread, in order.
  std::vector<double> want;
  {
    const LightVisibility vis(*scene);
    for (const Vec3& p : pts) {
      double phi[LightVisibility::kMaxLights];
      vis.factors(p, phi);
      want.insert(want.end(), phi, phi + 2);
    }
  }
  // Four threads, reversed and interleaved, filling the lattice concurrently.
  const LightVisibility vis(*scene);
  std::vector<double> got(want.size());
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = int(pts.size()) - 1 - t; i >= 0; i -= 4) {
        double phi[LightVisibility::kMaxLights];
        vis.factors(pts[size_t(i)], phi);
        got[size_t(i) * 2] = phi[0];
        got[size_t(i) * 2 + 1] = phi[1];
      }
    });
  for (auto& th : threads) th.join();
  for (size_t i = 0; i < want.size(); ++i) ASSERT_EQ(got[i], want[i]) << i;
}

// Light is additive: quad + environment against quad alone plus environment
// alone (with the quad's black surface kept, as in MultiLightImages). The
// single-light renders select with probability 1, so a factor used when
// sampling but not in the MIS pmf (or the other way round) would move the
// two-light mean. Means over seeds, standard errors from their spread.
TEST(LightVisibility, TwoLightMeanIsTheSumOfSingleLightMeans) {
  const std::string dir = test::tempDir();
  const int seeds = 8;
  auto seedMean = [&](const std::string& lights, const std::string& shapes, double* mean, double* se) {
    double s = 0, s2 = 0;
    for (int k = 0; k < seeds; ++k) {
      const std::string json = slabScene(lights, shapes, 100 + k, 64, R"(, "black": {"type": "diffuse", "albedo": 0})");
      const test::ImageStats st = test::imageStats(test::renderJson(json, dir).image);
      const double m = (st.mean[0] + st.mean[1] + st.mean[2]) / 3;
      s += m;
      s2 += m * m;
    }
    *mean = s / seeds;
    *se = std::sqrt(std::max(0.0, s2 / seeds - *mean * *mean) / (seeds - 1));
  };
  double both, seBoth, q, seQ, e, seE;
  seedMean(std::string(kQuad) + ", " + kEnv, "", &both, &seBoth);
  seedMean(kQuad, "", &q, &seQ);
  seedMean(kEnv, kBlackQuadShape, &e, &seE);
  const double se = std::sqrt(seBoth * seBoth + seQ * seQ + seE * seE);
  // A pmf without the factors at hits (sampling with them) read +5.6 SE here.
  EXPECT_NEAR(both, q + e, 4 * se + 1e-9) << "standard error " << se;
  EXPECT_LT(se, 0.02 * both) << "too noisy to tell";
}

}  // namespace
}  // namespace murk
