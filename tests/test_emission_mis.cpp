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
  auto ctx = scene->media.makeContext();
  const Vec3 p(0.05, 0.02, -0.03);
  // Bins over direction: u = w.x in [0.6, 1] (the box lies towards +x), phi = atan2(w.z, w.y).
  const int nu = 8, nphi = 8, n = 200000;
  auto bin = [&](const Vec3& w) {
    if (w.x < 0.6) return -1;
    const int iu = std::min(nu - 1, int((w.x - 0.6) / 0.4 * nu));
    const double phi = std::atan2(w.z, w.y) + kPi;
    const int ip = std::min(nphi - 1, int(phi / (2 * kPi) * nphi));
    return iu * nphi + ip;
  };
  std::vector<double> counts(nu * nphi + 1, 0.0), expect(nu * nphi + 1, 0.0);
  RNG rng(9);
  for (int k = 0; k < n; ++k) {
    Vec3 x;
    double pdf;
    ASSERT_TRUE(scene->media.sampleEmission(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(),
                                            &x, &pdf));
    const int b = bin(normalize(x - p));
    counts[b < 0 ? nu * nphi : b] += 1;
  }
  // Expected counts: the pdf integrated over each bin (solid angle: du dphi), 40 x 40 midpoints per bin.
  double total = 0;
  for (int iu = 0; iu < nu; ++iu)
    for (int ip = 0; ip < nphi; ++ip) {
      double sum = 0;
      const int m = 40;
      for (int a = 0; a < m; ++a)
        for (int c = 0; c < m; ++c) {
          const double u = 0.6 + 0.4 * (iu + (a + 0.5) / m) / nu;
          const double phi = 2 * kPi * (ip + (c + 0.5) / m) / nphi - kPi;
          const double r = std::sqrt(std::max(0.0, 1 - u * u));
          sum += scene->media.emissionLinePdf(p, Vec3(u, r * std::cos(phi), r * std::sin(phi)), *ctx);
        }
      const double area = (0.4 / nu) * (2 * kPi / nphi);
      expect[iu * nphi + ip] = n * sum / (m * m) * area;
      total += sum / (m * m) * area;
    }
  EXPECT_NEAR(total, 1.0, 0.01) << "the directional pdf integrates to 1 over the box's directions";
  expect[nu * nphi] = std::max(0.0, n * (1 - total));
  double chi2 = 0;
  int dof = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (expect[i] < 5) {
      EXPECT_LT(counts[i], 20) << "bin " << i;
      continue;
    }
    chi2 += sqr(counts[i] - expect[i]) / expect[i];
    ++dof;
  }
  EXPECT_GT(chi2PValue(chi2, dof - 1), 1e-3) << "chi2 " << chi2 << " dof " << dof - 1;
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
