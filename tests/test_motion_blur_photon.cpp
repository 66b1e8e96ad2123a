// Photon-integrator motion blur: a scattering box translating at constant
// velocity, lit by a directional light, against the mean of static renders
// at the shifted positions. The camera rays take a time each (exact, as in
// the path tracer); the photon maps hold photons from the whole shutter, so
// the in-scattered radiance they give is the shutter average of the
// box-frame field, not the field at the camera sample's time: a bias of
// the order of the field's change over the displacement. With the support
// correction of the volume kernel evaluated over the shutter (space-time
// fraction of the gather ball inside the medium), the rest of the bias is
// that averaging; measured below with all in-scattering from the maps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

void writeMovingBox(const std::string& dir, const openvdb::Vec3s& V) {
  auto e = makeBoxGrid(8, 8, 8, 1.0, 0.1, openvdb::Vec3d(0));
  auto v = openvdb::Vec3SGrid::create(V);
  v->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  v->setName("vel");
  writeGrids(dir + "/box.vdb", {e, v});
}

std::string scene(const std::string& shutter, const std::string& mediumExtra, int seed, const std::string& direct) {
  return std::string(R"({"camera": {"position": [0.35, 0.35, 4], "look_at": [0.35, 0.35, 0], "fov": 14,
      "resolution": [24, 8])") +
         shutter + R"(},
    "lights": [{"type": "directional", "direction": [-0.3, -1, -0.2], "irradiance": 3}],
    "media": [{"type": "vdb", "file": "box.vdb", "sigma_a": 0.2, "sigma_s": 2.5)" +
         mediumExtra + R"(}],
    "render": {"integrator": "photon", "seed": )" +
         std::to_string(seed) + R"(, "spp": 32, "volume_direct": ")" + direct + R"(", "photons": {"volume": 60000}}})";
}

// Column sums (rows and channels) of an image.
std::vector<double> columns(const Image& img) {
  std::vector<double> col(img.width, 0.0);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) col[x] += img.rgb[(size_t(y) * img.width + x) * 3 + c];
  return col;
}

}  // namespace

TEST(MotionBlurPhoton, TranslatingMediumMatchesAverageOfShiftedStaticRenders) {
  const std::string dir = tempDir();
  writeMovingBox(dir, openvdb::Vec3s(0.6f, 0.1f, 0));
  for (const char* direct : {"explicit", "photons"}) {
    const int K = 12;
    // Blur and statics with independent seeds; the blurred render twice
    // (seeds 100, 101) gives the noise of a column.
    std::vector<double> colB(24, 0.0), colB2, colS(24, 0.0);
    for (int rep = 0; rep < 2; ++rep) {
      const RenderResult b = renderJson(
          scene(R"(, "shutter": [-0.5, 1])", R"(, "velocity": {"grid": "vel", "scale": 0.5})", 100 + rep, direct), dir);
      (rep == 0 ? colB : colB2) = columns(b.image);
    }
    for (int k = 0; k < K; ++k) {
      const double t = -0.5 + 1.5 * (k + 0.5) / K;
      const std::string shift = ", \"transform\": {\"translate\": [" + std::to_string(0.5 * 0.6 * t) + ", " +
                                std::to_string(0.5 * 0.1 * t) + ", 0]}";
      const std::vector<double> c = columns(renderJson(scene("", shift, k + 1, direct), dir).image);
      for (int x = 0; x < 24; ++x) colS[x] += c[x] / K;
    }
    const double peak = *std::max_element(colS.begin(), colS.end());
    ASSERT_GT(peak, 0.1);
    // Noise of one render's column from the two blurred renders; the
    // compared quantities are their mean and the mean of K statics.
    double sumB = 0, sumB2 = 0, sumS = 0, n2 = 0, d2 = 0;
    for (int x = 0; x < 24; ++x) {
      sumB += colB[x], sumB2 += colB2[x], sumS += colS[x];
      n2 += sqr(colB[x] - colB2[x]) / 2 / 24;
      d2 += sqr(0.5 * (colB[x] + colB2[x]) - colS[x]) / 24;
    }
    const double sigma = std::sqrt(n2 * (0.5 + 1.0 / K));  // of a column of the difference
    const double meanRatio = 0.5 * (sumB + sumB2) / sumS, meanNoise = std::abs(sumB - sumB2) / (2 * sumS);
    std::printf(
        "photon blur (%s): mean ratio %.4f (blur seeds differ by %.4f), rms column difference %.4f of peak,"
        " its noise %.4f\n",
        direct, meanRatio, 2 * meanNoise, std::sqrt(d2) / peak, sigma / peak);
    // The shutter-averaged maps' bias (docs/status.md): within 3% of the
    // peak per column and 2% on the mean, beyond the noise.
    EXPECT_NEAR(meanRatio, 1.0, 0.02 + 3 * meanNoise + 3 * sigma / peak / std::sqrt(24.0)) << direct;
    EXPECT_LT(std::sqrt(d2), 0.03 * peak + 3 * sigma) << direct;
    // The blur is visible: a static render at t = 0 is far off.
    const std::vector<double> c0 = columns(renderJson(scene("", "", 50, direct), dir).image);
    double e0 = 0;
    for (int x = 0; x < 24; ++x) e0 += sqr(c0[x] - colS[x]) / 24;
    EXPECT_GT(std::sqrt(e0), 3 * (std::sqrt(d2) + 3 * sigma)) << direct;
  }
}

namespace {

// A slab (1.6 x 1.6 x 0.4, sigma_t 10: 4 mean free paths) moving along z
// by 0.4 over the shutter, lit along -z by a directional light and seen
// from far along +z: its image is the same at every time, so the blurred
// render must equal the static one. Maps holding photons from the whole
// shutter miss it (at a world point near the front face they average times
// when it was deeper); the progressive passes' shutter strata
// (photons/progressive.h) shrink that. Fine fixed steps keep the marcher's
// own error (its steps straddle the moving faces) out of the comparison.
std::string slabScene(bool blur, int passes, int seed) {
  return std::string(R"({"camera": {"position": [0, 0, 20], "look_at": [0, 0, 0], "fov": 2, "resolution": [8, 8])") +
         (blur ? R"(, "shutter": [-0.5, 0.5])" : "") + R"(},
    "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": 3}],
    "media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 1, "sigma_s": 9)" +
         (blur ? R"(, "velocity": {"grid": "vel", "scale": 1})" : "") + R"(}],
    "render": {"integrator": "photon", "seed": )" +
         std::to_string(seed) + R"(, "spp": 4, "volume_direct": "photons", "photons": {"volume": 20000},
      "march": {"mode": "fixed", "step": 0.005}, "progressive": {"passes": )" +
         std::to_string(passes) + "}}}";
}

double imageMean(const Image& img) {
  double s = 0;
  for (float v : img.rgb) s += v;
  return s / double(img.rgb.size());
}

}  // namespace

TEST(MotionBlurPhoton, ProgressivePassesShrinkTheShutterAveragingBias) {
  const std::string dir = tempDir();
  auto slab = makeBoxGrid(16, 16, 4, 1.0, 0.1, openvdb::Vec3d(-0.8, -0.8, -0.2));
  auto v = openvdb::Vec3SGrid::create(openvdb::Vec3s(0, 0, 1.0f));
  v->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  v->setName("vel");
  writeGrids(dir + "/slab.vdb", {slab, v});
  auto mean = [&](int passes, int seeds, double* se) {
    double m = 0, m2 = 0;
    for (int i = 0; i < seeds; ++i) {
      const double x = imageMean(renderJson(slabScene(true, passes, 100 + i), dir).image);
      m += x / seeds, m2 += x * x / seeds;
    }
    *se = std::sqrt(std::max(0.0, m2 - m * m) / (seeds - 1));
    return m;
  };
  // The reference: the path tracer, blurred (it takes a time per sample).
  std::string pj = slabScene(true, 1, 7);
  pj.replace(pj.find("\"photon\""), 8, "\"path\"");
  pj.replace(pj.find("\"spp\": 4"), 8, "\"spp\": 1024");
  const double ref = imageMean(renderJson(pj, dir).image);
  double se1, se15;
  const double m1 = mean(1, 4, &se1), m15 = mean(15, 2, &se15);
  const double e1 = m1 / ref - 1, e15 = m15 / ref - 1;
  std::printf("path %.5f; photon, 1 pass: %.5f +- %.5f (%+.1f%%); 15 passes: %.5f +- %.5f (%+.1f%%)\n", ref, m1, se1,
              100 * e1, m15, se15, 100 * e15);
  // Measured: -28% at 1 pass, -10% at 15 (the time bias alone, against
  // static renders of as many passes: -24% and -8%); the whole shutter at
  // every pass left -24% at 15.
  EXPECT_LT(e1, -0.15 + 3 * se1 / ref);
  EXPECT_LT(std::abs(e15), 0.5 * std::abs(e1) + 3 * se15 / ref);
}
