// The fast part of the stability suite: scenes built to break methods. For
// each, both integrators must give finite images (no NaN/Inf samples) with
// bounded work, and the path tracer's error must fall as its budget grows.
#include <gtest/gtest.h>

#include <chrono>

#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

struct Case {
  const char* name;
  std::string scene;  // JSON without the render block's closing
};

std::string sceneJson(const std::string& camera, const std::string& lights, const std::string& shapes,
                      const std::string& media, const std::string& render) {
  return "{\"camera\": " + camera + ", \"lights\": [" + lights + "], \"materials\": {\"glass\": {\"type\": \"glass\"}},"
         " \"shapes\": [" + shapes + "], \"media\": [" + media + "], \"render\": {" + render + "}}";
}

const std::string kCam = "{\"position\": [0, 0.2, 2.2], \"look_at\": [0, 0, 0], \"fov\": 40, \"resolution\": [16, 12]}";
const std::string kSun = "{\"type\": \"directional\", \"direction\": [-0.3, -1, -0.2], \"irradiance\": 3}";
const std::string kSky = "{\"type\": \"environment\", \"radiance\": 0.3}";
const std::string kFloor = "{\"type\": \"quad\", \"corner\": [-2, -0.6, 2], \"u\": [4, 0, 0], \"v\": [0, 0, -4]}";

std::string cloud(const char* file, const std::string& extra) {
  return std::string("{\"type\": \"vdb\", \"file\": \"") + file + "\", " + extra + "}";
}

std::vector<Case> cases() {
  return {
      {"dense albedo 0.99", sceneJson(kCam, kSun + "," + kSky, kFloor, cloud("c.vdb", "\"sigma_s\": 99, \"sigma_a\": 1"), "")},
      {"thin wisp", sceneJson(kCam, kSun, kFloor, cloud("c.vdb", "\"sigma_s\": 0.05, \"sigma_a\": 0.001"), "")},
      {"schlick 0.95", sceneJson(kCam, kSun + "," + kSky, kFloor, cloud("c.vdb", "\"sigma_s\": 10, \"phase\": {\"type\": \"schlick\", \"k\": 0.95}"), "")},
      {"schlick -0.9", sceneJson(kCam, kSun, kFloor, cloud("c.vdb", "\"sigma_s\": 10, \"phase\": {\"type\": \"schlick\", \"k\": -0.9}"), "")},
      {"volume caustic", sceneJson(kCam, "{\"type\": \"point\", \"position\": [0, 1.5, 0], \"intensity\": 20}",
                                   kFloor + ", {\"type\": \"sphere\", \"center\": [0, 0.3, 0], \"radius\": 0.3, \"material\": \"glass\"}",
                                   "{\"type\": \"homogeneous\", \"min\": [-2, -0.6, -2], \"max\": [2, 2, 2], \"sigma_s\": 0.3}", "")},
      {"camera inside", sceneJson("{\"position\": [0, 0, 0], \"look_at\": [1, 0, 0], \"resolution\": [16, 12]}", kSun + "," + kSky, kFloor,
                                  cloud("c.vdb", "\"sigma_s\": 5"), "")},
      {"light inside", sceneJson(kCam, "{\"type\": \"point\", \"position\": [0, 0, 0], \"intensity\": 2}", kFloor,
                                 cloud("c.vdb", "\"sigma_s\": 5, \"sigma_a\": 0.5"), "")},
      {"optical depth 5000", sceneJson(kCam, kSun, kFloor, cloud("c.vdb", "\"sigma_s\": 4900, \"sigma_a\": 100"), "")},
      {"empty grid", sceneJson(kCam, kSun + "," + kSky, kFloor, cloud("empty.vdb", "\"sigma_s\": 5"), "")},
  };
}

std::string withRender(const std::string& scene, const std::string& render) {
  // The scene ends with `"render": {}}`; put the render settings inside.
  return scene.substr(0, scene.size() - 2) + render + "}}";
}

}  // namespace

class Stability : public ::testing::TestWithParam<int> {};

TEST_P(Stability, BothIntegratorsFiniteAndBounded) {
  const std::string dir = tempDir();
  writeBallCloud(dir, "c.vdb");
  writeBallCloud(dir, "empty.vdb", true);
  const Case c = cases()[size_t(GetParam())];
  for (const char* render : {"\"integrator\": \"path\", \"spp\": 8, \"max_depth\": 64",
                             "\"integrator\": \"photon\", \"spp\": 2, \"max_depth\": 64, "
                             "\"photons\": {\"volume\": 5000, \"indirect\": 5000, \"caustic\": 2000, \"volume_caustic\": 2000}",
                             "\"integrator\": \"photon\", \"spp\": 1, \"photons\": {\"volume\": 8, \"indirect\": 8, \"caustic\": 8, \"volume_caustic\": 8}"}) {
    const auto t0 = std::chrono::steady_clock::now();
    const RenderResult r = renderJson(withRender(c.scene, render), dir);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.stats.integer("nan_samples"), 0u) << c.name << " / " << render;
    for (float v : r.image.rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0) << c.name << " / " << render;
    // Work bounds: marcher steps per ray bounded by length / min_step (here
    // well under 10^4), and no render of 192 pixels takes long.
    EXPECT_LT(r.stats.at("march_steps").max, 10000u) << c.name << " / " << render;
    EXPECT_LT(seconds, 20.0) << c.name << " / " << render;
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, Stability, ::testing::Range(0, 9), [](const ::testing::TestParamInfo<int>& info) {
  std::string n = cases()[size_t(info.param)].name;
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
});

// Error falls as the budget doubles twice, for the path tracer on the
// anisotropic and the dense case (8 seeds' spread would be the full suite).
TEST(StabilityTrend, PathErrorFallsWithBudget) {
  const std::string dir = tempDir();
  writeBallCloud(dir, "c.vdb");
  for (int which : {0, 2}) {
    const Case c = cases()[size_t(which)];
    const RenderResult ref = renderJson(withRender(c.scene, "\"integrator\": \"path\", \"spp\": 1024, \"seed\": 77"), dir);
    double prev = kInfinity;
    for (int spp : {4, 16, 64}) {
      const RenderResult r = renderJson(withRender(c.scene, "\"integrator\": \"path\", \"spp\": " + std::to_string(spp)), dir);
      double se = 0;
      for (size_t i = 0; i < r.image.rgb.size(); ++i) se += sqr(double(r.image.rgb[i]) - ref.image.rgb[i]);
      const double rmse = std::sqrt(se / r.image.rgb.size());
      EXPECT_LT(rmse, prev * 0.8) << c.name << " at " << spp << " spp";
      prev = rmse;
    }
  }
}

// Consistency of the photon integrator with its default caches (issue 11,
// item 6): on the Schlick -0.9 case, the error against the path tracer at 4x
// and 16x the progressive passes falls below that at 1x by the variance rate
// (N^-alpha / (2 - alpha))^(1/2) (alpha = 2/3: 0.55 and 0.34) with 30% slack
// for noise. The reference's own noise is measured (two independent path
// references) and taken out of each squared error, so the test sees the
// photon estimate's error only: a cache bias that outlived the passes would
// hold the 16x error above the rate (measured: 0.072 -> 0.032 -> 0.021).
TEST(StabilityTrend, PhotonPassesConverge) {
  const std::string dir = tempDir();
  writeBallCloud(dir, "c.vdb");
  const Case c = cases()[3];
  const RenderResult ref = renderJson(withRender(c.scene, "\"integrator\": \"path\", \"spp\": 1024, \"seed\": 77"), dir);
  const RenderResult ref2 = renderJson(withRender(c.scene, "\"integrator\": \"path\", \"spp\": 1024, \"seed\": 78"), dir);
  const double refVar = 0.5 * sqr(rmse(ref.image, ref2.image));
  const double alpha = 2.0 / 3.0;
  auto rate = [&](int n) { return std::sqrt(std::pow(n, -alpha) / (2 - alpha)); };
  double err[3];
  const int passes[3] = {1, 4, 16};
  for (int i = 0; i < 3; ++i) {
    const RenderResult r = renderJson(
        withRender(c.scene, "\"spp\": 1, \"photons\": {\"volume\": 4000, \"indirect\": 2000},"
                            " \"progressive\": {\"passes\": " + std::to_string(passes[i]) + "}"),
        dir);
    err[i] = std::sqrt(std::max(0.0, sqr(rmse(r.image, ref.image)) - refVar));
  }
  const std::string what = std::string(c.name) + ": excess errors " + std::to_string(err[0]) + " " +
                           std::to_string(err[1]) + " " + std::to_string(err[2]) + ", reference noise " +
                           std::to_string(std::sqrt(refVar));
  std::printf("%s\n", what.c_str());
  EXPECT_LT(err[1], err[0] * rate(4) * 1.3) << what;
  EXPECT_LT(err[2], err[0] * rate(16) * 1.3) << what;
}
