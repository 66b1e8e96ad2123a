// NEE towards emissive media along lines (media/emission_line_pdf.h): the
// directional pdf against brute-force quadrature and against the sampler's
// own directions (chi-square), and emissionAlong against quadrature.
#include <gtest/gtest.h>

#include <cmath>

#include "chi2.h"
#include "core/rng.h"
#include "media/emission_line_pdf.h"
#include "seed_scenes.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

// The walk over dual cells against a midpoint rule with 2e5 steps, on a
// random sparse box of cell values and random rays (origins inside and
// outside, axis-parallel directions included).
TEST(EmissionLinePdf, DualCellWalkMatchesQuadrature) {
  const int lo[3] = {-2, 1, 0}, hi[3] = {4, 6, 3};
  auto value = [&](int x, int y, int z) {
    if (x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1] || z < lo[2] || z > hi[2]) return 0.0;
    const uint64_t h = hashValues(uint64_t(x + 10), uint64_t(y + 10), uint64_t(z + 10));
    return (h % 3 == 0) ? 0.0 : double(h % 1000) / 1000.0;
  };
  RNG rng(5);
  for (int k = 0; k < 40; ++k) {
    const Vec3 q0(-4 + 10 * rng.uniform(), -1 + 9 * rng.uniform(), -2 + 7 * rng.uniform());
    Vec3 d = normalize(Vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5));
    if (k % 10 == 0) d = Vec3(0, 0, k % 20 == 0 ? 1 : -1);
    const Vec3 dq = d * 1.7;  // index units per unit length
    const double got = dualCellLineIntegralS2(q0, dq, lo, hi, value);
    double want = 0;
    const double h = 12.0 / 2e5;
    for (double s = 0.5 * h; s < 12; s += h) {
      const Vec3 q = q0 + dq * s;
      want += value(int(std::floor(q.x + 0.5)), int(std::floor(q.y + 0.5)), int(std::floor(q.z + 0.5))) * s * s * h;
    }
    EXPECT_NEAR(got, want, 2e-3 * (1 + want)) << "ray " << k;
  }
}

namespace {
// The emissive 6 x 5 x 4 box of test::emitterScene, without lights.
using test::emitterScene;
}  // namespace

// Directions of sampleEmission seen from the origin, binned on the sphere
// (cosine-theta x phi bins around the box), against the integral of
// emissionLinePdf over each bin: a chi-square test of the directional pdf.
TEST(EmissionLinePdf, MatchesSampledDirectionsChiSquare) {
  const std::string dir = tempDir();
  auto scene = emitterScene(dir);
  expectEmissionDirectionsMatchLinePdf(*scene, Vec3(0.05, 0.02, -0.03), 200000, 9);
}

// emissionAlong is unbiased for the integral of T(s) eps(s) ds: its mean
// over many calls against a fine quadrature along the same rays.
TEST(EmissionLinePdf, EmissionAlongMatchesQuadrature) {
  const std::string dir = tempDir();
  auto scene = emitterScene(dir);
  auto ctx = scene->media.makeContext();
  RNG rng(3);
  const Ray rays[] = {{Vec3(0, 0, 0), normalize(Vec3(1, 0.05, 0.02))},
                      {Vec3(0.2, -0.3, 0.1), normalize(Vec3(1, 0.2, -0.1))},
                      {Vec3(1.5, 0.4, 0.3), normalize(Vec3(-1, -0.3, -0.2))}};
  for (const Ray& r : rays) {
    RGB ref(0.0), tau(0.0);
    const double h = 1e-4;
    for (double t = 0.5 * h; t < 3; t += h) {
      RGB a, s;
      scene->media.coefficients(r.at(t), *ctx, &a, &s);
      const RGB eps = scene->media.emission(r.at(t), *ctx);
      for (int c = 0; c < 3; ++c) {
        ref[c] += eps[c] * std::exp(-(tau[c] + 0.5 * (a[c] + s[c]) * h)) * h;
        tau[c] += (a[c] + s[c]) * h;
      }
    }
    ASSERT_GT(ref.r, 0.05);
    const int n = 40000;
    RGB sum(0.0), sum2(0.0);
    for (int k = 0; k < n; ++k) {
      const RGB L = scene->media.emissionAlong(r, kInfinity, rng, *ctx);
      sum += L;
      sum2 += L * L;
    }
    for (int c = 0; c < 3; ++c) {
      const double mean = sum[c] / n, se = std::sqrt(std::max(0.0, sum2[c] / n - mean * mean) / n);
      EXPECT_NEAR(mean, ref[c], 4 * se + 1e-3 * ref[c]) << "channel " << c;
    }
  }
}
