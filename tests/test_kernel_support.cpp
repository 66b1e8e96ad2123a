// Known answers for the volume kernel near a medium's boundary
// (photons/kernel_support.h, issue 11). Photons are drawn in code with the
// density a real map has: in a medium whose sigma_s is known in closed form
// (a half-space, a thin rim), a photon is stored at y with rate lambda
// sigma_s(y) phi(y) / phi_0 and carries flux / sigma_s(y) (the tracer's rule),
// here phi_0 / (lambda sigma_s(y)), so that the sum of the fluxes in a ball
// has the expectation int_{ball ∩ medium} phi. The kernel estimate at x,
//   phi_hat(x) = sum_p caps_p factor(y_p - x) flux_p / (|B| measure),
// is compared with phi(x) in closed form, over independent photon sets.
// The support fraction alone (the estimator before, linear = false) reads
// the mean of phi over the part of the ball inside the medium, off by first
// order in r near the boundary: -9.4% at the boundary of a half-space with
// phi halving over one kernel radius inward; the boundary fit reads phi(x).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "core/rng.h"
#include "photons/kernel_support.h"

using namespace murk;

namespace {

struct Photon1 {
  Vec3 y;
  double flux, sigma;  // flux / sigma_s(y) as stored, and sigma_s(y)
};

// Photons of a medium sigma(y) under the fluence phi(y) in the cube of half
// size r around x: n candidates uniform in the cube, each kept with
// probability sigma phi / (sigmaMax phiMax), storing F / sigma with F =
// |cube| sigmaMax phiMax / n, so that E[sum over a region of F / sigma] =
// int_region phi exactly.
std::vector<Photon1> drawPhotons(const Vec3& x, double r, const std::function<double(const Vec3&)>& sigma,
                                 double sigmaMax, const std::function<double(const Vec3&)>& phi, double phiMax, int n,
                                 uint64_t seed) {
  RNG rng(seed);
  const double F = 8 * r * r * r * sigmaMax * phiMax / n;
  std::vector<Photon1> out;
  for (int i = 0; i < n; ++i) {
    const Vec3 y = x + Vec3(rng.uniform() * 2 - 1, rng.uniform() * 2 - 1, rng.uniform() * 2 - 1) * r;
    const double s = sigma(y);
    if (!(s > 0) || rng.uniform() * sigmaMax * phiMax >= s * phi(y)) continue;
    out.push_back({y, F / s, s});
  }
  return out;
}

// The kernel estimate of phi at x from photons within r, with the caps of
// radiance_cache.h (median sigma / 100). mode 0: the estimator before, the
// support fraction of the points where sigma > 0; 1: the support weighted as
// the caps weigh photons (the integrator's); 2: that and the boundary fit
// (photons/kernel_support.h).
double estimate(const std::vector<Photon1>& ph, const Vec3& x, double r,
                const std::function<double(const Vec3&)>& sigma, int mode) {
  const bool weighted = mode >= 1, fit = mode == 2;
  std::vector<double> sig;
  for (const Photon1& p : ph)
    if (length2(p.y - x) < r * r) sig.push_back(p.sigma);
  if (sig.empty()) return 0;
  std::nth_element(sig.begin(), sig.begin() + sig.size() / 2, sig.end());
  const double floor = sig[sig.size() / 2] / 100;
  const KernelSupport sup = KernelSupport::at(x, r, fit, [&](int, const Vec3& y) {
    return weighted ? KernelSupport::weight(sigma(y), floor) : sigma(y) > 0 ? 1.0 : 0.0;
  });
  double sum = 0;
  for (const Photon1& p : ph) {
    if (!(length2(p.y - x) < r * r)) continue;
    const double cap = p.sigma < floor ? p.sigma / floor : 1.0;
    sum += p.flux * cap * sup.factor(p.y - x);
  }
  return sum / (4.0 / 3.0 * kPi * r * r * r * sup.measure);
}

// Mean over seeds and over 6 orientations of the boundary of estimate /
// phi(x) - 1 for the estimator before (old) and for `mode` (fit), and
// their standard errors. sigma and phi are given in the frame of the
// boundary (z along its normal); x = (0.3, -0.2, z).
void relativeError(double z, double r, const std::function<double(const Vec3&)>& sigma, double sigmaMax,
                   const std::function<double(const Vec3&)>& phi, double phiMax, int n, int mode, double* mOld,
                   double* seOld, double* mFit, double* seFit) {
  constexpr int kSeeds = 4;
  const Vec3 normals[6] = {normalize(Vec3(0, 0, 1)),       normalize(Vec3(1, 2, 3)),  normalize(Vec3(-2, 1, 0.5)),
                           normalize(Vec3(0.3, -1, -0.2)), normalize(Vec3(1, 1, -1)), normalize(Vec3(-0.7, -0.2, 1))};
  double s[2] = {0, 0}, s2[2] = {0, 0};
  int runs = 0;
  for (const Vec3& nz : normals) {
    const Frame frame(nz);  // the boundary's frame
    auto local = [&](const Vec3& y) { return frame.toLocal(y); };
    auto sig = [&](const Vec3& y) { return sigma(local(y)); };
    auto ph = [&](const Vec3& y) { return phi(local(y)); };
    const Vec3 x = frame.toWorld(Vec3(0.3, -0.2, z));
    for (int seed = 1; seed <= kSeeds; ++seed, ++runs) {
      const auto photons = drawPhotons(x, r, sig, sigmaMax, ph, phiMax, n, uint64_t(seed + 10 * runs) * 7919);
      for (int f = 0; f < 2; ++f) {
        const double e = estimate(photons, x, r, sig, f == 1 ? mode : 0) / ph(x) - 1;
        s[f] += e, s2[f] += e * e;
      }
    }
  }
  double m[2], se[2];
  for (int f = 0; f < 2; ++f) {
    m[f] = s[f] / runs;
    se[f] = std::sqrt(std::max(0.0, s2[f] / runs - sqr(m[f])) / (runs - 1));
  }
  *mOld = m[0], *seOld = se[0], *mFit = m[1], *seFit = se[1];
}

}  // namespace
TEST(KernelSupport, PointsAreAntipodalAndFillTheBall) {
  const auto& u = KernelSupport::unitBallPoints();
  Vec3 m(0.0);
  double r2 = 0;
  for (const Vec3& p : u) {
    EXPECT_LE(length(p), 1.0);
    m += p, r2 += length2(p);
  }
  EXPECT_LT(length(m), 1e-12);  // a ball wholly inside: M1 = 0 exactly
  // E|u|^2 = 3/5 over the unit ball; stratified radii come close.
  EXPECT_NEAR(r2 / KernelSupport::kPoints, 0.6, 0.02);
  // Inside: the plain estimate (beta = 0, the whole ball).
  double ones[KernelSupport::kPoints];
  std::fill(ones, ones + KernelSupport::kPoints, 1.0);
  const KernelSupport k =
      KernelSupport::fromWeights(ones, KernelSupport::unitBallPoints().data(), KernelSupport::kPoints, 0.1, true);
  EXPECT_DOUBLE_EQ(k.measure, 1.0);
  EXPECT_FALSE(k.corrected);
  EXPECT_EQ(length(k.beta), 0.0);
}

// A half-space medium z < 0 lit from outside: phi(y) = 2 + y_z / r halves
// over one kernel radius inward (linear, so the fit is exact), sigma_s = 1.
// At depths 0, r / 4 and r / 2 below the boundary the support fraction reads
// low by the centroid's offset (-9.4%, -5.4%, -2.0% in closed form for the
// cut ball); the boundary fit within noise.
TEST(KernelSupport, HalfSpaceLinearFluence) {
  const double r = 0.1;
  auto sigma = [](const Vec3& y) { return y.z < 0 ? 1.0 : 0.0; };
  auto phi = [&](const Vec3& y) { return 2 + y.z / r; };  // > 0 down to 2 r below the boundary
  for (double depth : {0.0, 0.25, 0.5}) {
    double mOld, seOld, mNew, seNew;
    relativeError(-depth * r, r, sigma, 1.0, phi, 2.0, 200000, 2, &mOld, &seOld, &mNew, &seNew);
    std::printf("depth %.2f r: support fraction %+.4f (se %.4f), boundary fit %+.4f (se %.4f)\n", depth, mOld, seOld,
                mNew, seNew);
    EXPECT_NEAR(mNew, 0.0, 0.005 + 4 * seNew) << "depth " << depth;
    if (depth < 0.3) {
      EXPECT_LT(mOld, -0.04) << "the old estimator's first-order bias, depth " << depth;
    }
  }
}

// A thin rim (sigma_s 1e-3 for -0.3 r < z < 0) on a dense medium (sigma_s 1
// below), uniform fluence: the caps weigh the rim's photons (1000 x the
// median's flux) by sigma / floor = 0.1, so a support that counts the rim
// whole reads low by 0.9 of the rim's share of the ball; the support's
// weight min(1, sigma / floor) reads 1 (the integrator's support, without
// the fit).
TEST(KernelSupport, ThinRimUnderTheCaps) {
  const double r = 0.1;
  auto sigma = [&](const Vec3& y) { return y.z < -0.3 * r ? 1.0 : y.z < 0 ? 1e-3 : 0.0; };
  auto phi = [](const Vec3&) { return 1.0; };
  double mOld, seOld, mNew, seNew;
  relativeError(-0.4 * r, r, sigma, 1.0, phi, 1.0, 160000, 1, &mOld, &seOld, &mNew, &seNew);
  std::printf("thin rim: support fraction %+.4f (se %.4f), weighted support %+.4f (se %.4f)\n", mOld, seOld, mNew,
              seNew);
  EXPECT_NEAR(mNew, 0.0, 0.01 + 4 * seNew);
  EXPECT_LT(mOld, -0.1);
}
