// Photon-integrator motion blur: a scattering box translating at constant
// velocity, lit by a directional light, against the mean of static renders
// at the shifted positions. The camera rays take a time each (exact, as in
// the path tracer); the first pass's maps hold photons from the whole shutter, so
// the in-scattered radiance they give is the shutter average of the
// box-frame field, not the field at the camera sample's time: a bias of
// the order of the field's change over the displacement. With the support
// correction of the volume kernel evaluated over the shutter (space-time
// fraction of the gather ball inside the medium), the rest of the bias is
// that averaging; measured below with all in-scattering from the maps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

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

std::string scene(const std::string& shutter, const std::string& mediumExtra, int seed, const std::string& direct,
                  int passes = 1) {
  return std::string(R"({"camera": {"position": [0.35, 0.35, 4], "look_at": [0.35, 0.35, 0], "fov": 14,
      "resolution": [24, 8])") +
         shutter + R"(},
    "lights": [{"type": "directional", "direction": [-0.3, -1, -0.2], "irradiance": 3}],
    "media": [{"type": "vdb", "file": "box.vdb", "sigma_a": 0.2, "sigma_s": 2.5)" +
         mediumExtra + R"(}],
    "render": {"integrator": "photon", "seed": )" +
         std::to_string(seed) + R"(, "spp": 32, "volume_direct": ")" + direct +
         R"(", "photons": {"volume": 60000}, "progressive": {"passes": )" + std::to_string(passes) + "}}}";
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

// With progressive passes (explicit single scattering, 2 passes: the second
// in two time strata) the blur must weigh the shutter as evenly as one pass
// does; the uneven weighting of session 11's reverted strata (3:1 between
// the shutter's halves at 2 passes) would shift the blurred profile's
// centroid by an eighth of the displacement, 1.4 of the 24 columns.
TEST(MotionBlurPhoton, TranslatingMediumMatchesAverageOfShiftedStaticRenders) {
  const std::string dir = tempDir();
  writeMovingBox(dir, openvdb::Vec3s(0.6f, 0.1f, 0));
  const int K = 12;
  std::map<std::string, std::vector<double>> statics;  // the mean of K static renders, per direct mode
  for (const char* direct : {"explicit", "photons"}) {
    std::vector<double>& colS = statics[direct];
    colS.assign(24, 0.0);
    for (int k = 0; k < K; ++k) {
      const double t = -0.5 + 1.5 * (k + 0.5) / K;
      const std::string shift = ", \"transform\": {\"translate\": [" + std::to_string(0.5 * 0.6 * t) + ", " +
                                std::to_string(0.5 * 0.1 * t) + ", 0]}";
      const std::vector<double> c = columns(renderJson(scene("", shift, k + 1, direct), dir).image);
      for (int x = 0; x < 24; ++x) colS[x] += c[x] / K;
    }
  }
  for (const auto& [direct, passes] : {std::pair<std::string, int>{"explicit", 1}, {"photons", 1}, {"explicit", 2}}) {
    const std::vector<double>& colS = statics[direct];
    // The blurred render twice (seeds 100, 101) gives the noise of a column.
    std::vector<double> colB, colB2;
    for (int rep = 0; rep < 2; ++rep) {
      const RenderResult b =
          renderJson(scene(R"(, "shutter": [-0.5, 1])", R"(, "velocity": {"grid": "vel", "scale": 0.5})", 100 + rep,
                           direct, passes),
                     dir);
      (rep == 0 ? colB : colB2) = columns(b.image);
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
        "photon blur (%s, %d passes): mean ratio %.4f (blur seeds differ by %.4f), rms column difference %.4f of"
        " peak, its noise %.4f\n",
        direct.c_str(), passes, meanRatio, 2 * meanNoise, std::sqrt(d2) / peak, sigma / peak);
    // The shutter-averaged maps' bias (docs/status.md): within 3% of the
    // peak per column and 2% on the mean, beyond the noise.
    EXPECT_NEAR(meanRatio, 1.0, 0.02 + 3 * meanNoise + 3 * sigma / peak / std::sqrt(24.0)) << direct << passes;
    EXPECT_LT(std::sqrt(d2), 0.03 * peak + 3 * sigma) << direct << passes;
    // The blur is visible: a static render at t = 0 is far off.
    if (passes > 1) continue;
    const std::vector<double> c0 = columns(renderJson(scene("", "", 50, direct), dir).image);
    double e0 = 0;
    for (int x = 0; x < 24; ++x) e0 += sqr(c0[x] - colS[x]) / 24;
    EXPECT_GT(std::sqrt(e0), 3 * (std::sqrt(d2) + 3 * sigma)) << direct;
  }
}

// A slab moving along the view axis, lit along it: its image is the same at
// every time of the shutter, so the blurred render must equal the static
// one. It moves by 10 mean free paths (2.5 thicknesses) over the shutter,
// so a map holding photons from the whole shutter reads far too dark: it
// averages the light at a point over times when the slab's lit face was
// elsewhere. Progressive passes after the first split the shutter into time
// strata with their own photons (photons/progressive.h): pass 8 has 8, and
// its own image (8 P_8 - 7 P_7 of the running means, which are
// deterministic) must be much closer. A small max_radius keeps the kernel's
// own blur (which the whole-shutter pilot radius would widen) out of it.
TEST(MotionBlurPhoton, ProgressivePassesSplitTheShutterIntoTimeStrata) {
  const std::string dir = tempDir();
  {
    auto d = makeBoxGrid(16, 16, 4, 1.0, 0.1, openvdb::Vec3d(-0.8, -0.8, -0.2));
    auto v = openvdb::Vec3SGrid::create(openvdb::Vec3s(0, 0, 1));
    v->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
    v->setName("vel");
    writeGrids(dir + "/slab.vdb", {d, v});
  }
  auto json = [](bool blur, int passes, int seed) {
    return std::string(R"({"camera": {"position": [0, 0, 20], "look_at": [0, 0, 0], "fov": 2,
        "resolution": [8, 8])") +
           (blur ? R"(, "shutter": [-0.5, 0.5])" : "") + R"(},
      "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": 3}],
      "media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 1, "sigma_s": 9)" +
           (blur ? R"(, "velocity": {"grid": "vel", "scale": 1})" : "") + R"(}],
      "render": {"integrator": "photon", "seed": )" +
           std::to_string(seed) + R"(, "spp": 8, "volume_direct": "explicit", "photons": {"volume": 100000},
        "gather": {"max_radius": 0.03}, "progressive": {"passes": )" +
           std::to_string(passes) + "}}}";
  };
  auto mean = [&](bool blur, int passes, int seed, uint64_t* strata = nullptr) {
    const RenderResult r = renderJson(json(blur, passes, seed), dir);
    if (strata) *strata = r.stats.has("photons.time_strata") ? r.stats.integer("photons.time_strata") : 1;
    const ImageStats s = imageStats(r.image);
    return (s.mean[0] + s.mean[1] + s.mean[2]) / 3;
  };
  double still = 0, first = 0, eighth = 0;
  uint64_t strata = 0;
  for (int seed : {1, 2}) {
    still += 0.5 * mean(false, 8, seed);
    first += 0.5 * mean(true, 1, seed);
    eighth += 0.5 * (8 * mean(true, 8, seed, &strata) - 7 * mean(true, 7, seed));
  }
  std::printf("moving slab against static: pass 1 %.4f, pass 8 (%llu strata) %.4f\n", first / still,
              (unsigned long long)strata, eighth / still);
  EXPECT_EQ(strata, 8u);
  ASSERT_LT(first / still, 0.9);  // the whole shutter in one map (measured 0.817)
  EXPECT_LT(std::abs(eighth / still - 1), 0.6 * std::abs(first / still - 1));  // measured 0.917
}
