// Scenes and seed statistics shared by the emission and light-selection
// tests (test_emission_mis.cpp, test_medium_light.cpp,
// test_light_selection_images.cpp, test_emission_distance.cpp,
// test_emission_roulette.cpp, test_emission_escape.cpp).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "chi2.h"
#include "core/rng.h"
#include "test_util.h"

namespace murk::test {

// A ball of radius 0.1 (voxel 0.025, value 1) centred at `centre`, as "density".
inline void writeEmitterBall(const std::string& path, const Vec3& centre) {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  auto xf = openvdb::math::Transform::createLinearTransform(0.025);
  xf->postTranslate(openvdb::Vec3d(centre.x, centre.y, centre.z));
  g->setTransform(xf);
  g->setName("density");
  for (int x = -4; x <= 4; ++x)
    for (int y = -4; y <= 4; ++y)
      for (int z = -4; z <= 4; ++z)
        if (x * x + y * y + z * z <= 16) g->tree().setValue(openvdb::Coord(x, y, z), 1.0f);
  writeGrids(path, {g});
}

// An emissive, scattering 6 x 5 x 4 box of varying values beside the
// origin; `lights` is the scene's "lights" entry (JSON, with its key and a
// trailing comma), if any; `coefficients` the medium's sigma_a and sigma_s
// entries, `extra` more top-level entries (with a leading comma).
inline std::unique_ptr<Scene> emitterScene(const std::string& dir, const std::string& lights = "",
                                           const std::string& coefficients = R"("sigma_a": 2, "sigma_s": 1)",
                                           const std::string& extra = "") {
  initVdb();
  auto e = openvdb::FloatGrid::create(0.0f);
  e->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  e->setName("density");
  for (int x = 0; x < 6; ++x)
    for (int y = 0; y < 5; ++y)
      for (int z = 0; z < 4; ++z)
        e->tree().setValue(openvdb::Coord(x + 3, y - 2, z - 2), float(1 + (x * 7 + y * 3 + z) % 5));
  writeGrids(dir + "/e.vdb", {e});
  const std::string json = R"({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
    )" + lights + R"(
    "media": [{"type": "vdb", "file": "e.vdb", )" +
                           coefficients + R"(, "emission": {"grid": "density", "color": [1, 0.5, 0.2]}}])" + extra +
                           "}";
  return buildScene(parseSceneText(json, "test.json", dir));
}

// Directions from a point near the origin towards emitterScene's box (it
// lies towards +x): bins u = w.x in [0.6, 1] by phi = atan2(w.z, w.y), and
// one bin for every other direction. For the chi-square tests of the
// emission's directional pdf (test_emission_mis, test_medium_light,
// test_emission_escape).
struct BoxDirectionBins {
  static constexpr int kU = 8, kPhi = 8, kRest = kU * kPhi;
  std::vector<double> counts = std::vector<double>(kRest + 1, 0.0);
  void add(const Vec3& w) {
    if (w.x < 0.6) {
      counts[kRest] += 1;
      return;
    }
    const int iu = std::min(kU - 1, int((w.x - 0.6) / 0.4 * kU));
    const int ip = std::min(kPhi - 1, int((std::atan2(w.z, w.y) + kPi) / (2 * kPi) * kPhi));
    counts[iu * kPhi + ip] += 1;
  }
  // Expected counts of n samples: pdf(w) (solid angle) integrated over each
  // bin by m x m midpoints in (u, phi); the rest bin takes what is left.
  // *total: the pdf's integral over the binned directions.
  template <typename Pdf>
  static std::vector<double> expected(double n, int m, const Pdf& pdf, double* total) {
    std::vector<double> e(kRest + 1, 0.0);
    *total = 0;
    for (int iu = 0; iu < kU; ++iu)
      for (int ip = 0; ip < kPhi; ++ip) {
        double sum = 0;
        for (int a = 0; a < m; ++a)
          for (int c = 0; c < m; ++c) {
            const double u = 0.6 + 0.4 * (iu + (a + 0.5) / m) / kU;
            const double phi = 2 * kPi * (ip + (c + 0.5) / m) / kPhi - kPi;
            const double r = std::sqrt(std::max(0.0, 1 - u * u));
            sum += pdf(Vec3(u, r * std::cos(phi), r * std::sin(phi)));
          }
        const double area = (0.4 / kU) * (2 * kPi / kPhi);
        e[iu * kPhi + ip] = n * sum / (m * m) * area;
        *total += sum / (m * m) * area;
      }
    e[kRest] = std::max(0.0, n * (1 - *total));
    return e;
  }
  // Pearson's statistic over the bins expecting 5 or more, its p-value
  // (chi2.h); *sparse counts the samples in the other bins.
  double pValue(const std::vector<double>& e, double* sparse = nullptr) const {
    double chi2 = 0, rare = 0;
    int dof = 0;
    for (size_t i = 0; i < counts.size(); ++i) {
      if (e[i] < 5) {
        rare = std::max(rare, counts[i]);
        continue;
      }
      chi2 += (counts[i] - e[i]) * (counts[i] - e[i]) / e[i];
      ++dof;
    }
    if (sparse) *sparse = rare;
    return chi2PValue(chi2, dof - 1);
  }
};

// The mean image mean over seeds and its standard error, per channel.
struct SeedMean {
  double mean[3] = {0, 0, 0}, se[3] = {0, 0, 0};
};
inline SeedMean meanOverSeeds(int seeds, const std::function<ImageStats(int k)>& render) {
  double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
  for (int k = 0; k < seeds; ++k) {
    const ImageStats st = render(k);
    for (int c = 0; c < 3; ++c) {
      s[c] += st.mean[c];
      s2[c] += st.mean[c] * st.mean[c];
    }
  }
  SeedMean m;
  for (int c = 0; c < 3; ++c) {
    m.mean[c] = s[c] / seeds;
    m.se[c] = std::sqrt(std::max(0.0, s2[c] / seeds - m.mean[c] * m.mean[c]) / (seeds - 1));
  }
  return m;
}

// n points of MediaSystem::sampleEmission (each pdf equal to emissionPdf at
// the point), their directions from p binned, against emissionLinePdf
// integrated over the bins: a chi-square test of the directional pdf.
inline void expectEmissionDirectionsMatchLinePdf(const Scene& scene, const Vec3& p, int n, uint64_t seed) {
  auto ctx = scene.media.makeContext();
  BoxDirectionBins bins;
  RNG rng(seed);
  for (int k = 0; k < n; ++k) {
    Vec3 x;
    double pdf;
    if (!scene.media.sampleEmission(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), &x,
                                    &pdf)) {
      ADD_FAILURE() << "sampleEmission failed at draw " << k;
      return;
    }
    if (k % 1000 == 0) {
      EXPECT_NEAR(pdf, scene.media.emissionPdf(x, *ctx), 1e-9 * pdf);
    }
    bins.add(normalize(x - p));
  }
  double total, sparse;
  const auto expect = BoxDirectionBins::expected(
      n, 40, [&](const Vec3& w) { return scene.media.emissionLinePdf(p, w, *ctx); }, &total);
  EXPECT_NEAR(total, 1.0, 0.01) << "the directional pdf integrates to 1 over the box's directions";
  EXPECT_GT(bins.pValue(expect, &sparse), 1e-3);
  EXPECT_LT(sparse, 20) << "samples in a bin expecting fewer than 5";
}

}  // namespace murk::test
