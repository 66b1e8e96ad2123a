// Progressive photon mapping (photons/progressive.h, Knaus & Zwicker 2011)
// and the time budget: the radius rule, determinism, the keys' validation,
// and consistency: error falls with the passes towards a closed-form answer
// (a furnace) and towards the path tracer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "photons/progressive.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

TEST(Progressive, RadiusRatioFollowsKnausZwicker) {
  const double a = 2.0 / 3.0;
  EXPECT_DOUBLE_EQ(progressiveRadiusRatio(0, a), 1.0);
  EXPECT_DOUBLE_EQ(progressiveRadiusRatio(1, a), (1 + a) / 2);
  EXPECT_DOUBLE_EQ(progressiveRadiusRatio(2, a), (1 + a) / 2 * (2 + a) / 3);
  // r_i^d ~ C i^(alpha - 1): the ratio at 2i over that at i tends to 2^(alpha - 1).
  for (double alpha : {0.2, 0.5, 0.9}) {
    const double q = progressiveRadiusRatio(4000, alpha) / progressiveRadiusRatio(2000, alpha);
    EXPECT_NEAR(q, std::pow(2.0, alpha - 1), 1e-3) << alpha;
  }
}

// Motion blur's time strata per pass (photons/progressive.h): one in the
// first pass, pass + 1 while a pixel's samples can visit them all, then
// spp (i / spp)^(2/9) (i = pass + 1), never fewer than before, at most 256.
TEST(Progressive, TimeStrataSchedule) {
  for (int spp : {1, 4, 16, 300}) {
    EXPECT_EQ(progressiveTimeStrata(0, spp), 1);
    int last = 1;
    for (int pass = 1; pass < 200000; pass += pass < 100 ? 1 : 97) {
      const int m = progressiveTimeStrata(pass, spp);
      const int i = pass + 1;
      const int expect = i <= spp ? i : int(std::lround(spp * std::pow(double(i) / spp, 2.0 / 9.0)));
      ASSERT_EQ(m, std::min(expect, 256)) << "spp " << spp << " pass " << pass;
      ASSERT_GE(m, last) << "spp " << spp << " pass " << pass;
      last = m;
    }
    if (spp < 256) {
      EXPECT_GT(last, spp) << spp;  // still growing past spp
    }
  }
  EXPECT_EQ(progressiveTimeStrata(15, 16), 16);
  EXPECT_EQ(progressiveTimeStrata(99, 4), 8);  // 4 (100 / 4)^(2/9) = 8.2
  EXPECT_EQ(progressiveTimeStrata(7, 1), 2);   // 8^(2/9) = 1.59
}

TEST(Progressive, PassSeeds) {
  EXPECT_EQ(progressivePassSeed(7, 0), 7u);
  EXPECT_NE(progressivePassSeed(7, 1), progressivePassSeed(7, 2));
  EXPECT_NE(progressivePassSeed(7, 1), progressivePassSeed(8, 1));
  EXPECT_EQ(progressivePassSeed(7, 3), progressivePassSeed(7, 3));
}

namespace {

std::string errorOf(const std::string& json) {
  try {
    parseSceneText(json, "test.json", ".");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A furnace: a box of non-absorbing medium under a uniform sky of radiance
// 1, seen from outside. Every ray leaves with radiance exactly 1 whatever the
// phase function (albedo 1, the light field is uniform and isotropic).
std::string furnace(const std::string& phase, const std::string& render) {
  return "{\"camera\": {\"position\": [0, 0, 3], \"look_at\": [0, 0, 0], \"fov\": 40, \"resolution\": [12, 9]},"
         " \"lights\": [{\"type\": \"environment\", \"radiance\": 1}],"
         " \"media\": [{\"type\": \"homogeneous\", \"min\": [-0.8, -0.8, -0.8], \"max\": [0.8, 0.8, 0.8],"
         " \"sigma_s\": 3, \"sigma_a\": 0, \"phase\": " +
         phase +
         "}],"
         " \"render\": {" +
         render + "}}";
}

// RMS of the error against 1 over the pixels that see the box (alpha > 0.5).
double furnaceError(const Image& img, double* mean) {
  double se = 0, sum = 0;
  size_t n = 0;
  for (size_t i = 0; i < img.alpha.size(); ++i) {
    if (img.alpha[i] < 0.5f) continue;
    for (int c = 0; c < 3; ++c) {
      se += sqr(double(img.rgb[i * 3 + c]) - 1.0);
      sum += img.rgb[i * 3 + c];
      ++n;
    }
  }
  *mean = sum / double(std::max<size_t>(1, n));
  return std::sqrt(se / double(std::max<size_t>(1, n)));
}

}  // namespace

TEST(Progressive, KeysAreValidatedWithTheirPaths) {
  const std::string iso = "{\"type\": \"isotropic\"}";
  EXPECT_NE(errorOf(furnace(iso, "\"progressive\": {\"passes\": 0}")).find("render.progressive.passes"),
            std::string::npos);
  EXPECT_NE(errorOf(furnace(iso, "\"progressive\": {\"alpha\": 1}")).find("render.progressive.alpha"),
            std::string::npos);
  EXPECT_NE(errorOf(furnace(iso, "\"progressive\": {\"alpha\": 0}")).find("render.progressive.alpha"),
            std::string::npos);
  EXPECT_NE(errorOf(furnace(iso, "\"progressive\": {\"pases\": 2}")).find("did you mean \"passes\""),
            std::string::npos);
  EXPECT_NE(errorOf(furnace(iso, "\"time_limit\": 0")).find("render.time_limit"), std::string::npos);
  EXPECT_NE(errorOf(furnace(iso, "\"time_limit\": 5, \"adaptive\": {}")).find("render.adaptive cannot be combined"),
            std::string::npos);
  EXPECT_EQ(errorOf(furnace(iso, "\"progressive\": {\"passes\": 3, \"alpha\": 0.5}, \"time_limit\": 2.5")), "");
}

// The image depends on the scene and the number of passes, not on threads.
TEST(Progressive, DeterministicForAnyThreadCount) {
  const std::string json = furnace("{\"type\": \"hg\", \"g\": 0.6}",
                                   "\"spp\": 1, \"photons\": {\"volume\": 5000}, \"progressive\": {\"passes\": 3}");
  const RenderResult a = renderJson(json, ".", 1), b = renderJson(json, ".", 2);
  EXPECT_EQ(a.stats.integer("passes"), 3u);
  ASSERT_EQ(a.image.rgb.size(), b.image.rgb.size());
  EXPECT_EQ(a.image.rgb, b.image.rgb);
  EXPECT_EQ(a.image.alpha, b.image.alpha);
}

// A time budget stops after whole passes; the image is that of the same
// number of passes without a budget (no timing is asserted).
TEST(Progressive, TimeLimitGivesTheImageOfItsPassCount) {
  const std::string render = "\"spp\": 1, \"photons\": {\"volume\": 2000}";
  const RenderResult t = renderJson(furnace("{\"type\": \"isotropic\"}", render + ", \"time_limit\": 0.6"), ".", 2);
  ASSERT_GE(t.stats.integer("passes"), 1u);
  EXPECT_EQ(t.settings.at("time_limit"), "0.6");
  const RenderResult p =
      renderJson(furnace("{\"type\": \"isotropic\"}",
                         render + ", \"progressive\": {\"passes\": " + std::to_string(t.stats.integer("passes")) + "}"),
                 ".", 1);
  EXPECT_EQ(p.stats.integer("passes"), t.stats.integer("passes"));
  EXPECT_EQ(t.image.rgb, p.image.rgb);
}

// The furnace converges to 1. With exact gathers in every pass
// (render.gather.cache = false: the pure Knaus & Zwicker estimator) the
// error at 4x and 16x the passes is below that at 1x by about the rate the
// variance alone gives, (N^-alpha / (2 - alpha))^(1/2) = 0.55 and 0.34 for
// alpha = 2/3 (25% slack for noise), and the mean approaches 1. For
// HG g = -0.9 the estimate is heavy-tailed at this photon count: only the
// fall of the error is checked.
TEST(Progressive, FurnaceConverges) {
  const double alpha = 2.0 / 3.0;
  auto rate = [&](int n) { return std::sqrt(std::pow(n, -alpha) / (2 - alpha)); };
  for (const std::string phase :
       {"{\"type\": \"isotropic\"}", "{\"type\": \"hg\", \"g\": 0.6}", "{\"type\": \"hg\", \"g\": -0.9}"}) {
    const bool strong = phase.find("-0.9") != std::string::npos;
    double err[3] = {0, 0, 0}, mean[3] = {0, 0, 0};
    const int passes[3] = {1, 4, 16};
    // HG -0.9: the pooled RMS error of three seeds (one seed's error is
    // ruled by a few heavy-tailed samples: its 16-pass / 1-pass ratio was
    // 0.18-1.08 over seeds 1-4, in the old marcher and in the new).
    const int seeds = strong ? 3 : 1;
    for (int i = 0; i < 3; ++i) {
      if (strong && i == 1) continue;
      double se = 0, msum = 0;
      for (int seed = 0; seed < seeds; ++seed) {
        const RenderResult r =
            renderJson(furnace(phase, "\"spp\": 1, \"seed\": " + std::to_string(seed) +
                                          ", \"photons\": {\"volume\": 4000}, \"gather\": {\"cache\": false},"
                                          " \"march\": {\"mode\": \"fixed\", \"step\": 0.1},"
                                          " \"progressive\": {\"passes\": " +
                                          std::to_string(passes[i]) + "}"),
                       ".", 2);
        double m = 0;
        se += sqr(furnaceError(r.image, &m));
        msum += m;
      }
      err[i] = std::sqrt(se / seeds);
      mean[i] = msum / seeds;
    }
    const std::string what = phase + " errors " + std::to_string(err[0]) + " " + std::to_string(err[1]) + " " +
                             std::to_string(err[2]) + " means " + std::to_string(mean[0]) + " " +
                             std::to_string(mean[1]) + " " + std::to_string(mean[2]);
    std::printf("%s\n", what.c_str());
    if (strong) {
      // A fall, pooled over the seeds (0.49 -> 0.39 here; 0.75 of err[0]
      // held for the default seed of the old marcher only by luck), and the mean.
      EXPECT_LT(err[2], err[0]) << what;
      EXPECT_LT(std::abs(mean[2] - 1), 0.04) << what;
      continue;
    }
    EXPECT_LT(err[1], err[0] * rate(4) * 1.25) << what;
    EXPECT_LT(err[2], err[0] * rate(16) * 1.25) << what;
    EXPECT_LT(std::abs(mean[2] - 1), 0.04) << what;
  }
}

// The same furnace with the default caches (the view-direction volume cache
// rebuilt every pass at the pass's radius, photons/view_cache.h): the error
// falls at the variance rate too, also for HG 0.9, where the two-band cache
// left a bias the passes did not remove (RMSE 0.42 at 1 pass, 0.82 at 16).
TEST(Progressive, FurnaceConvergesWithCaches) {
  const double alpha = 2.0 / 3.0;
  auto rate = [&](int n) { return std::sqrt(std::pow(n, -alpha) / (2 - alpha)); };
  for (const std::string phase : {"{\"type\": \"isotropic\"}", "{\"type\": \"hg\", \"g\": 0.9}"}) {
    double err[3] = {0, 0, 0}, mean[3] = {0, 0, 0};
    const int passes[3] = {1, 4, 16};
    for (int i = 0; i < 3; ++i) {
      const RenderResult r = renderJson(
          furnace(phase,
                  "\"spp\": 1, \"photons\": {\"volume\": 4000}, \"march\": {\"mode\": \"fixed\", \"step\": 0.1},"
                  " \"progressive\": {\"passes\": " +
                      std::to_string(passes[i]) + "}"),
          ".", 2);
      EXPECT_GT(r.stats.integer("cache_lookups"), 0u);
      err[i] = furnaceError(r.image, &mean[i]);
    }
    const std::string what = phase + " errors " + std::to_string(err[0]) + " " + std::to_string(err[1]) + " " +
                             std::to_string(err[2]) + " means " + std::to_string(mean[0]) + " " +
                             std::to_string(mean[1]) + " " + std::to_string(mean[2]);
    std::printf("%s\n", what.c_str());
    EXPECT_LT(err[1], err[0] * rate(4) * 1.25) << what;
    EXPECT_LT(err[2], err[0] * rate(16) * 1.25) << what;
    EXPECT_LT(std::abs(mean[2] - 1), 0.04) << what;
  }
}

// A small cloud (a ball of falling density, HG 0.6, sun and sky over a
// floor) against the path tracer: with exact gathers in every pass the RMSE
// at 4x and 16x the passes falls by about the variance rate (30% slack: the
// reference's own noise and the first pass's bias are in it too), and the
// image mean moves towards the reference's.
TEST(Progressive, SmallCloudApproachesThePathReference) {
  const std::string dir = tempDir();
  writeBallCloud(dir, "c.vdb");
  auto json = [](const std::string& render) {
    return "{\"camera\": {\"position\": [0, 0.2, 2.2], \"look_at\": [0, 0, 0], \"fov\": 40, \"resolution\": [16, 12]},"
           " \"lights\": [{\"type\": \"directional\", \"direction\": [-0.3, -1, -0.2], \"irradiance\": 3},"
           " {\"type\": \"environment\", \"radiance\": 0.3}],"
           " \"shapes\": [{\"type\": \"quad\", \"corner\": [-2, -0.6, 2], \"u\": [4, 0, 0], \"v\": [0, 0, -4]}],"
           " \"media\": [{\"type\": \"vdb\", \"file\": \"c.vdb\", \"sigma_s\": 10, \"sigma_a\": 0.5,"
           " \"phase\": {\"type\": \"hg\", \"g\": 0.6}}], \"render\": {" +
           render + "}}";
  };
  const RenderResult ref = renderJson(json("\"integrator\": \"path\", \"spp\": 512, \"seed\": 5"), dir);
  const double refMean = imageStats(ref.image).mean[0];
  double err[3], mean[3];
  const int passes[3] = {1, 4, 16};
  for (int i = 0; i < 3; ++i) {
    const RenderResult r = renderJson(
        json("\"spp\": 1, \"photons\": {\"volume\": 4000, \"indirect\": 2000}, \"gather\": {\"cache\": false},"
             " \"progressive\": {\"passes\": " +
             std::to_string(passes[i]) + "}"),
        dir);
    err[i] = rmse(r.image, ref.image);
    mean[i] = imageStats(r.image).mean[0];
  }
  const double alpha = 2.0 / 3.0;
  auto rate = [&](int n) { return std::sqrt(std::pow(n, -alpha) / (2 - alpha)); };
  const std::string what = "errors " + std::to_string(err[0]) + " " + std::to_string(err[1]) + " " +
                           std::to_string(err[2]) + " means " + std::to_string(mean[0]) + " " +
                           std::to_string(mean[1]) + " " + std::to_string(mean[2]) + " ref " + std::to_string(refMean);
  std::printf("%s\n", what.c_str());
  EXPECT_LT(err[1], err[0] * rate(4) * 1.3) << what;
  EXPECT_LT(err[2], err[0] * rate(16) * 1.3) << what;
  EXPECT_LT(std::abs(mean[2] / refMean - 1), std::max(0.02, std::abs(mean[0] / refMean - 1))) << what;
}
