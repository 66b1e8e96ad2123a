// Format 1.1, path tracer: Russian roulette with emissive media (issue #13).
//
// Roulette raises its survivors to the throughput render.roulette_weight w
// (survival probability m / w, weight w / m). With w = 1, the classic rule,
// a deep path whose throughput had decayed to m came back at weight 1 and
// picked up the emission of a small bright emitter at full strength: the
// fireball's outliers at depth >= 5 (docs/performance.md "Fire-lit smoke").
// With emissive media the default is w = 0.1.
//
// - the heavy tail: the project's fireball (built in code) seen at points
//   of its outer smoke through a tiny field of view, 1 spp: the share of the
//   second moment in the samples above 16x the mean is large with w = 1 and
//   falls by a clear factor with the default, as does the variance; the
//   means agree within 4 standard errors;
// - unbiasedness of the rule for other w: an absorbing-scattering box
//   (albedo 0.5) holding a small emitting ball, at w = 0.5 and 0.03 against
//   w = 0.1, over more samples;
// - without emission the setting's default stays 1 (images bit-identical
//   to before: the pinned-hash tests), and it is reported only with
//   emissive media.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "media/fireball.h"
#include "seed_scenes.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

// The box [-1, 1]^3 (sigma_s 1, sigma_a 1: albedo 0.5, so that a path's throughput is about 0.03 at depth 5, where
// roulette starts) holding the emitting ball at (0.5, 0, 0); the camera on the line x = -0.6 with a tiny field of view,
// so every pixel sees nearly the same ray, far from the ball. rouletteWeight < 0: the default.
std::string boxScene(int res, int spp, int seed, double rouletteWeight, bool emissive = true) {
  char roulette[64] = "";
  if (rouletteWeight > 0) std::snprintf(roulette, sizeof roulette, ", \"roulette_weight\": %g", rouletteWeight);
  char buf[2048];
  std::snprintf(buf, sizeof buf, R"({"camera": {"position": [-0.6, 0, 3], "look_at": [-0.6, 0, 0], "fov": 0.2,
                       "resolution": [%d, %d]},
      "media": [{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_a": 1.0, "sigma_s": 1.0}%s],
      "lights": [%s],
      "render": {"integrator": "path", "spp": %d, "seed": %d, "max_depth": 32%s}})",
                res, res,
                emissive ? R"(, {"type": "vdb", "file": "ball.vdb", "sigma_a": 0, "sigma_s": 0,
                 "emission": {"grid": "density", "scale": 40}})"
                         : "",
                emissive ? "" : R"({"type": "point", "position": [0.5, 0, 0], "intensity": 1})", spp, seed, roulette);
  return buf;
}

// The project's procedural fireball (media/fireball.h, at half the
// resolution of scenes/fireball.json's, no blur), as that scene's medium
// over its floor under a dim sky; the camera sees one point of the outer
// smoke beside the fire through a tiny field of view.
std::string fireScene(const std::string& dir, int res, int spp, int seed, double rouletteWeight, double lx, double ly) {
  FireballParams fp;
  fp.resolution = 48;
  fp.voxelSize = 2.0 / 48;
  writeFireballVdb(dir + "/fire.vdb", fp);
  char roulette[64] = "";
  if (rouletteWeight > 0) std::snprintf(roulette, sizeof roulette, ", \"roulette_weight\": %g", rouletteWeight);
  char buf[2048];
  std::snprintf(buf, sizeof buf, R"({"camera": {"position": [0, 0.3, 4.6], "look_at": [%g, %g, 0], "fov": 0.3,
                       "resolution": [%d, %d]},
      "lights": [{"type": "environment", "radiance": [0.02, 0.025, 0.035]}],
      "materials": {"ground": {"type": "diffuse", "albedo": 0.4}},
      "shapes": [{"type": "quad", "corner": [-6, -1.0, 6], "u": [12, 0, 0], "v": [0, 0, -12], "material": "ground"}],
      "media": [{"type": "vdb", "file": "fire.vdb", "grid": "density", "sigma_a": 1.0, "sigma_s": 2.0,
                 "emission": {"grid": "flame", "scale": 4.0,
                              "blackbody": {"grid": "temperature", "scale": 1700, "offset": 600}}}],
      "render": {"integrator": "path", "spp": %d, "seed": %d, "max_depth": 8%s}})",
                lx, ly, res, res, spp, seed, roulette);
  return buf;
}

struct Tail {
  double mean = 0, varPerSample = 0, shareAbove16 = 0, maxRatio = 0;
};

// 1-spp pixels as samples (red channel).
Tail tailOf(const Image& img) {
  const size_t n = size_t(img.width) * img.height;
  Tail t;
  for (size_t i = 0; i < n; ++i) t.mean += img.rgb[i * 3];
  t.mean /= double(n);
  double m2 = 0, m2hi = 0;
  for (size_t i = 0; i < n; ++i) {
    const double v = img.rgb[i * 3];
    m2 += v * v;
    if (v > 16 * t.mean) m2hi += v * v;
    t.maxRatio = std::max(t.maxRatio, v / t.mean);
    t.varPerSample += sqr(v - t.mean);
  }
  t.varPerSample /= double(n - 1);
  t.shareAbove16 = m2 > 0 ? m2hi / m2 : 0;
  return t;
}

}  // namespace

// The heavy tail on two points of the fireball's outer smoke, 1 spp, 128 x
// 128 samples each (seeded, deterministic). Measured (seed 17): share of the
// second moment above 16x the mean 0.254 -> 0.030 and 0.483 -> 0.169,
// variance per sample 0.0137 -> 0.0100 and 0.0053 -> 0.0030.
TEST(EmissionRoulette, HeavyTailReduced) {
  const std::string dir = tempDir();
  for (double lx : {0.6, 0.75}) {
    Tail t[2];
    for (int k = 0; k < 2; ++k) {
      const RenderResult r = renderJson(fireScene(dir, 128, 1, 17, k == 0 ? 1.0 : -1, lx, 0.1), dir);
      EXPECT_EQ(r.settings.at("roulette_weight"), k == 0 ? "1" : "0.1");
      t[k] = tailOf(r.image);
      std::printf(
          "smoke at x %.2f, roulette weight %s: mean %.5f, variance per sample %.3g, second moment above "
          "16x mean %.3f, largest %.1fx\n",
          lx, k == 0 ? "1" : "default", t[k].mean, t[k].varPerSample, t[k].shareAbove16, t[k].maxRatio);
    }
    const double n = 128.0 * 128.0;
    EXPECT_NEAR(t[0].mean, t[1].mean, 4 * std::sqrt((t[0].varPerSample + t[1].varPerSample) / n)) << lx;
    EXPECT_GT(t[0].shareAbove16, 0.15) << "the view must have a heavy tail with the classic roulette, x " << lx;
    EXPECT_LT(t[1].shareAbove16, 0.6 * t[0].shareAbove16) << lx;
    EXPECT_LT(t[1].varPerSample, t[0].varPerSample) << lx;
  }
}

// The rule is unbiased for any w in (0, 1]: means at w = 0.5 and 0.03
// against w = 0.1 within 4 standard errors of the difference.
TEST(EmissionRoulette, MeanIndependentOfWeight) {
  const std::string dir = tempDir();
  writeEmitterBall(dir + "/ball.vdb", Vec3(0.5, 0, 0));
  const RenderResult ref = renderJson(boxScene(64, 16, 23, 0.1), dir);
  const ImageStats s0 = imageStats(ref.image);
  for (double w : {0.5, 0.03}) {
    const RenderResult r = renderJson(boxScene(64, 16, 29, w), dir);
    const ImageStats s = imageStats(r.image);
    std::printf("w %.2f: mean %.5f +- %.5f, w 0.1: %.5f +- %.5f\n", w, s.mean[0], s.stderr_[0], s0.mean[0],
                s0.stderr_[0]);
    EXPECT_NEAR(s.mean[0], s0.mean[0], 4 * std::hypot(s.stderr_[0], s0.stderr_[0])) << "w " << w;
    EXPECT_LT(s.stderr_[0], 0.02 * s.mean[0]) << "the test must resolve 8% errors";
  }
}

// Without emissive media the default stays the classic w = 1: the image
// equals the one with roulette_weight 1 given explicitly, bit for bit, and
// differs from w = 0.1 (so the setting is read).
TEST(EmissionRoulette, DefaultIsClassicWithoutEmission) {
  const std::string dir = tempDir();
  const RenderResult a = renderJson(boxScene(16, 4, 3, -1, false), dir);
  const RenderResult b = renderJson(boxScene(16, 4, 3, 1.0, false), dir);
  const RenderResult c = renderJson(boxScene(16, 4, 3, 0.1, false), dir);
  EXPECT_EQ(a.settings.count("roulette_weight"), 0u);
  EXPECT_EQ(a.image.rgb, b.image.rgb);
  EXPECT_NE(a.image.rgb, c.image.rgb);
}
