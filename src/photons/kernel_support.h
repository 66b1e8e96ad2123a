// The volume kernel near a medium's boundary (issue 11): the support's
// measure, and a boundary-corrected density estimate (the fit; off in the
// integrator, integrators/photon.cpp kBoundaryFit, for the reason given
// there).
//
// A volume photon carries flux / sigma_s(y) where it was stored (photon
// tracer), so sum_p w_p over the ball B(x, r), w_p that flux times the phase
// function, has the expectation int_{B ∩ M} phi(y) dy, M where the medium
// scatters and phi the phase-weighted fluence (Jensen & Christensen 1998,
// eq. 10). Dividing by |B ∩ M| (the support fraction) removes the zeroth-
// order loss where the ball leaves the medium, but the estimate is still the
// mean of phi over B ∩ M, whose centroid c lies inside the medium: near a
// boundary it reads phi(x) + grad phi . (c - x), a bias of first order in r.
// A medium lit from outside is brightest at its boundary, where the camera
// looks. (Measured in session 9, docs/status.md issue 11: on the soft-edged
// bias_check media, the dense albedo-0.99 ball, the cloud and the Schlick
// scene, this term is under 0.2% of the medium's radiance; their one-pass
// bias of 2.5-5% is elsewhere.)
//
// Local linear density estimation (Jones 1993, "Simple boundary correction
// for kernel density estimation", Statistics and Computing 3) fits
// phi(y) ~ a + b . (y - x) over the support with the moments
//   M0 = int omega, M1 = int omega (y - x), M2 = int omega (y - x)(y - x)^T
// of the support's weight omega over the ball: E[sum w] = a M0 + b . M1 and
// E[sum w (y - x)] = a M1 + M2 b, so
//   a = sum_p w_p (1 - beta . (y_p - x)) / D,  beta = M2^-1 M1,
//   D = M0 - M1 . beta,
// exact for any phi linear over the ball: the first-order term is gone and
// the bias is of second order, as inside the medium. Inside (omega = 1 over
// the whole ball) M1 = 0, beta = 0 and D = |B|: the plain estimate, the
// same as before. The moments are quadratures over fixed points of the unit
// ball in antipodal pairs (a first look at kPoints decides whether the ball
// is wholly inside at full weight, where M1 = 0 exactly; otherwise the fit
// takes kFitPoints more); the weight omega is 0 outside the medium and, where the kernel's
// weight caps (radiance_cache.h, kVolumeWeightRatio) scale photons by
// sigma_s / floor, the same min(1, sigma_s / floor), so the support carries
// what the caps take from the photons (before, a kernel reaching a thin rim
// lost the capped photons' share but divided by the rim's whole volume).
//
// The price is variance near a boundary: at a flat boundary through x the
// factor runs from 1 down to -0.875 at depth r and the estimate's variance is
// 3.4 times the plain half-ball's (int lambda^2 / D^2; lambda the factor).
// Where the support is too thin for a fit (D under kMinRelativeD of M0, or
// fewer than kMinPoints of the first look's inside) the estimate falls back
// to the support fraction alone. Negative sums (the factors' noise) are
// clamped to 0 by the callers.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "core/math.h"

namespace murk {

struct KernelSupport {
  double measure = 1;      // D / |B|: the kernel's volume as a fraction of the ball
  Vec3 beta{0, 0, 0};      // a photon at y weighs 1 - beta . (y - x)
  bool corrected = false;  // beta from the fit (else 0: the support fraction alone)

  double factor(const Vec3& offset) const { return 1 - dot(beta, offset); }

  static constexpr int kPoints = 32;      // the first look: is the ball wholly inside?
  static constexpr int kFitPoints = 128;  // the moments where it is not
  static constexpr double kMinRelativeD = 0.15;
  static constexpr int kMinPoints = 8;  // of kPoints inside, for a fit

  // N points of the unit ball, N / 2 spherical Fibonacci directions (z of
  // point i from zOf(i), azimuth i times the golden angle) at radius
  // radius(i), each with its antipode.
  template <int N, typename Z, typename R>
  static std::array<Vec3, N> antipodalFibonacci(const Z& zOf, const R& radius) {
    std::array<Vec3, N> p;
    for (int i = 0; i < N / 2; ++i) {
      const double z = zOf(i), phi = i * 2.399963229728653;
      const double s = std::sqrt(std::max(0.0, 1 - z * z));
      const double rad = radius(i);
      const Vec3 u(rad * s * std::cos(phi), rad * s * std::sin(phi), rad * z);
      p[size_t(2 * i)] = u;
      p[size_t(2 * i + 1)] = -u;
    }
    return p;
  }
  // kPoints points: 16 directions with radii stratified in volume.
  static const std::array<Vec3, kPoints>& unitBallPoints() {
    constexpr int kHalf = kPoints / 2;
    static const std::array<Vec3, kPoints> pts =
        antipodalFibonacci<kPoints>([](int i) { return 1 - (2 * i + 1.0) / kPoints; },
                                    [](int i) { return std::cbrt(((5 * i) % kHalf + 0.5) / kHalf); });
    return pts;
  }
  // kFitPoints points for the moments: 64 directions over the whole sphere
  // with radii cbrt of the golden-ratio sequence (so radius and direction
  // are not correlated). For a ball cut by a plane through the centre
  // (random orientations), the fit's mean error from these moments is +0.1%
  // (rms 4%), from the 32 points above +4.4% (rms 11%); the support
  // fraction's bias there is -18.8% (out/exp/quad.py of session 9).
  static const std::array<Vec3, kFitPoints>& fitPoints() {
    constexpr int kHalf = kFitPoints / 2;
    static const std::array<Vec3, kFitPoints> pts =
        antipodalFibonacci<kFitPoints>([](int i) { return 1 - (2 * i + 1.0) / kHalf; },
                                       [](int i) {
                                         const double g = (i + 0.5) * 0.6180339887498949;
                                         return std::cbrt(g - std::floor(g));
                                       });
    return pts;
  }

  // The support's weight at a point whose sigma_s has luminance s, for the
  // weight caps' floor (0 = no caps): 0 outside the medium, min(1, s / floor).
  static double weight(double s, double floor) { return !(s > 0) ? 0.0 : s < floor ? std::max(s / floor, 1e-9) : 1.0; }

  // The support of the ball (x, r) from omega(j, y), the weight at y: first
  // at the kPoints points (j their index, for a stratified time); where one
  // is under full weight and linear, again at the kFitPoints points (j =
  // kPoints + their index) for the fit.
  template <class Omega>
  static KernelSupport at(const Vec3& x, double r, bool linear, const Omega& omega) {
    double w[kFitPoints];
    const auto& u = unitBallPoints();
    int whole = 0, inside = 0;
    for (int j = 0; j < kPoints; ++j) {
      w[j] = omega(j, x + u[size_t(j)] * r);
      whole += w[j] >= 1, inside += w[j] > 0;
    }
    if (!linear || whole == kPoints || inside < kMinPoints) return fromWeights(w, u.data(), kPoints, r, false);
    const auto& v = fitPoints();
    for (int j = 0; j < kFitPoints; ++j) w[j] = omega(kPoints + j, x + v[size_t(j)] * r);
    return fromWeights(w, v.data(), kFitPoints, r, true);
  }

  // From omega_j in [0, 1], the support's weight at x + r u_j for n points
  // u_j of the unit ball (in antipodal pairs). linear = false: the support
  // fraction only.
  static KernelSupport fromWeights(const double* omega, const Vec3* u, int n, double r, bool linear) {
    KernelSupport k;
    double m0 = 0, m1[3] = {0, 0, 0}, m2[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    int whole = 0;
    for (int j = 0; j < n; ++j) {
      const double w = omega[j];
      if (!(w > 0)) continue;
      whole += w >= 1;
      const double v[3] = {u[j].x, u[j].y, u[j].z};
      m0 += w;
      for (int a = 0; a < 3; ++a) {
        m1[a] += w * v[a];
        for (int b = 0; b < 3; ++b) m2[a][b] += w * v[a] * v[b];
      }
    }
    // At least one point's worth, as the support fraction always had.
    k.measure = std::max(m0, 1.0) / n;
    // The whole ball at full weight: M1 = 0 (antipodal pairs), beta = 0.
    if (!linear || whole == n) return k;
    // beta (in units of 1 / r) = M2^-1 M1, by Cramer's rule.
    const double det = m2[0][0] * (m2[1][1] * m2[2][2] - m2[1][2] * m2[2][1]) -
                       m2[0][1] * (m2[1][0] * m2[2][2] - m2[1][2] * m2[2][0]) +
                       m2[0][2] * (m2[1][0] * m2[2][1] - m2[1][1] * m2[2][0]);
    const double tr = m2[0][0] + m2[1][1] + m2[2][2];
    if (!(std::abs(det) > 1e-6 * tr * tr * tr)) return k;
    double inv[3][3];
    inv[0][0] = (m2[1][1] * m2[2][2] - m2[1][2] * m2[2][1]) / det;
    inv[0][1] = (m2[0][2] * m2[2][1] - m2[0][1] * m2[2][2]) / det;
    inv[0][2] = (m2[0][1] * m2[1][2] - m2[0][2] * m2[1][1]) / det;
    inv[1][0] = (m2[1][2] * m2[2][0] - m2[1][0] * m2[2][2]) / det;
    inv[1][1] = (m2[0][0] * m2[2][2] - m2[0][2] * m2[2][0]) / det;
    inv[1][2] = (m2[0][2] * m2[1][0] - m2[0][0] * m2[1][2]) / det;
    inv[2][0] = (m2[1][0] * m2[2][1] - m2[1][1] * m2[2][0]) / det;
    inv[2][1] = (m2[0][1] * m2[2][0] - m2[0][0] * m2[2][1]) / det;
    inv[2][2] = (m2[0][0] * m2[1][1] - m2[0][1] * m2[1][0]) / det;
    double b[3];
    for (int a = 0; a < 3; ++a) b[a] = inv[a][0] * m1[0] + inv[a][1] * m1[1] + inv[a][2] * m1[2];
    const double d = m0 - (m1[0] * b[0] + m1[1] * b[1] + m1[2] * b[2]);
    if (!(d > kMinRelativeD * m0)) return k;
    k.measure = d / n;
    k.beta = Vec3(b[0], b[1], b[2]) / r;
    k.corrected = true;
    return k;
  }
};

}  // namespace murk
