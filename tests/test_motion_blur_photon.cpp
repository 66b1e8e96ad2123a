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
