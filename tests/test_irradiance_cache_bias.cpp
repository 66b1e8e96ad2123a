// Known answer for the surface irradiance cache (Christensen 1999) on a
// uniform plane: its lookups must read the irradiance E = n Phi / area
// without a bias of their own. The points used to sit on photons of the map
// they estimate from (every 4th) and counted their own photon: given a photon
// at q, the others are still the same Poisson process (Slivnyak's theorem),
// so the point's photon added 1 / (k - 2) with k-NN ((k - 1) / (pi r^2), r
// the distance of the (k - 1)-th other photon) and 1 / N with a fixed radius
// holding N photons on average, a bias that grew as progressive passes shrank
// the radius. Excluding the own photon alone left -3..-4% from the lookup's
// interpolation (the 8 nearest points are photons, so the disc they span
// holds a photon deficit that their estimates share). The cache now takes
// its points and the photons they gather as two independent thinnings of the
// map, and the interpolation's support a from the points' spacing or the
// pass's radius, never from a point's own photons (a from each point's
// k-NN radius read 0.834 at k = 8: points with few photons, low estimates,
// covered more lookups) (photons/irradiance_cache.h). The old code read
// 1.129 (k = 8), 0.999 (k = 64: +1/62 and the deficit cancel), 1.013 (fixed
// radius 0.02) and 1.042 (0.015) here, so the first and the last test fail
// on it; the new code 1.007 +- 0.004, 0.998 +- 0.002, 0.999 +- 0.002,
// 0.999 +- 0.003 (30 maps: 1.0005 +- 0.0034 and 1.0004 +- 0.0011 for the
// two k-NN cases). Tolerances from the spread of 12 independent maps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/rng.h"
#include "photons/irradiance_cache.h"
#include "photons/photon_map.h"

using namespace murk;

namespace {

constexpr int kPhotons = 60000;
constexpr uint64_t kMaps = 12;
constexpr double kArea = 4.0;  // [-1, 1]^2 in the plane z = 0, photons from above, power 1

PhotonMap uniformPlane(uint64_t seed) {
  RNG rng(seed);
  std::vector<Photon> photons;
  for (int i = 0; i < kPhotons; ++i) {
    Photon p;
    p.p[0] = float(rng.uniform() * 2 - 1), p.p[1] = float(rng.uniform() * 2 - 1), p.p[2] = 0;
    const Vec3 d = normalize(Vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, -1));
    for (int a = 0; a < 3; ++a) p.dir[a] = float(d[a]), p.power[a] = 1.0f;
    p.normal = encodeOctahedral(Vec3(0, 0, 1));
    photons.push_back(p);
  }
  PhotonMap map;
  map.build(photons, 0.05);
  return map;
}

// Mean of the lookups that answer on a grid well inside the plane (no
// kernel reaches its edge). With fixed radii a lookup answers only where a
// point lies within its own radius of x (else the integrator gathers
// exactly), which depends on the points' positions alone, not on their
// estimates: the answering lookups are not a biased selection.
double meanLookup(const SurfaceIrradianceCache& cache, double minAnswered) {
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      RGB E;
      const Vec3 x(-0.6 + 1.2 * (i + 0.5) / 40, -0.6 + 1.2 * (j + 0.5) / 40, 0);
      if (!cache.eval(x, Vec3(0, 0, 1), &E)) continue;
      sum += E.g;
      ++n;
    }
  EXPECT_GT(n, 1600 * minAnswered) << "lookups that answered";
  return sum / n;
}

// Mean over kMaps independent maps of the lookups' mean, relative to E, within
// 0.4% + 4 standard errors of 1.
void check(const char* what, int k, double fixedRadius, double minAnswered) {
  const double E = kPhotons * 1.0 / kArea;
  std::vector<double> rel;
  for (uint64_t seed = 1; seed <= kMaps; ++seed) {
    const PhotonMap map = uniformPlane(seed);
    SurfaceIrradianceCache cache;
    if (fixedRadius > 0)
      cache.build(
          map, [&](const Vec3&) { return fixedRadius; }, 0.3);
    else
      cache.build(map, k, 0.3);
    rel.push_back(meanLookup(cache, minAnswered) / E);
  }
  double m = 0, v = 0;
  for (double r : rel) m += r;
  m /= double(rel.size());
  for (double r : rel) v += (r - m) * (r - m);
  const double se = std::sqrt(v / double(rel.size() - 1) / double(rel.size()));
  std::printf("%s: mean / E = %.5f (standard error %.5f)\n", what, m, se);
  EXPECT_NEAR(m, 1.0, 0.004 + 4 * se) << what;
}

}  // namespace

// A lookup answers where a point lies within a = kSupport r of it. With
// k-NN, r is the distance to the (k / 4)-th nearest point and the other
// k / 4 - 1 points within it are uniform in its disc, so none is within a
// with probability (1 - kSupport^2)^(k/4 - 1) (k = 8: 36% answer, k = 64:
// 99.9%); with a fixed radius r a point within kSupport r holds 3750 pi
// (kSupport r)^2 points on average (0.02: 1.7, 82%; 0.015: 0.95, 61%).
TEST(IrradianceCacheBias, KnnLookupsReadTheUniformIrradiance) { check("k-NN, k = 8", 8, 0, 0.3); }

TEST(IrradianceCacheBias, KnnLookupsReadTheUniformIrradianceAtK64) { check("k-NN, k = 64", 64, 0, 0.95); }

TEST(IrradianceCacheBias, FixedRadiusLookupsReadTheUniformIrradiance) {
  // r = 0.02: N = 15000 pi r^2 = 18.8 photons in a point's disc.
  check("fixed radius 0.02", 0, 0.02, 0.7);
}

TEST(IrradianceCacheBias, FixedRadiusLookupsReadTheUniformIrradianceAtSmallRadius) {
  // r = 0.015: N = 10.6 photons, as late progressive passes.
  check("fixed radius 0.015", 0, 0.015, 0.5);
}

// About one photon in `stride` is a point, by a mark of the photon alone.
TEST(IrradianceCacheBias, PointsAreAThinningOfThePhotons) {
  const PhotonMap map = uniformPlane(9);
  for (int stride : {2, 4, 8}) {
    SurfaceIrradianceCache cache;
    cache.build(map, 16, 0.3, stride);
    const double p = 1.0 / stride, expect = kPhotons * p, sd = std::sqrt(kPhotons * p * (1 - p));
    EXPECT_NEAR(double(cache.points()), expect, 4 * sd) << "stride " << stride;
  }
}
