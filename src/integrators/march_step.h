// One step of the photon integrator's ray marcher through a medium without
// emission: the optical depth inside the step and the point that stands for
// it.
//
// The step [t, t + h] sees sigma_t (per channel) at its start, midpoint and
// end, and models it as linear on each half, so the optical depth tau(s) to
// s in [0, h] is piecewise quadratic and tau(h) = (s0 + 2 sm + s1) h / 4. The
// step's in-scattering integral
//   I_c = int_0^h sigma_s,c(s) L_c(s) e^{-tau_c(s)} ds
// is estimated from one point s* drawn with density
//   p(s) = sigma(s) e^{-tau(s)} / (1 - e^{-tau(h)})
// (sigma, tau: the channels' mean; the inverse of tau found in closed form on
// each half): I_c ~ S_c(s*) e^{-tau_c(s*)} / p(s*), with S = sigma_s L at the
// point. That is unbiased for any source S and any sigma_t that the model
// holds, also where sigma_t h >> 1. The marcher used to put the point at the
// midpoint with the weight (1 - e^{-sigma h}) / sigma of a constant source,
// after a jittered start that left [t0, t0 + u h] out: where a ray enters a
// dense medium the light is in the first mean free paths, and single
// scattering in a cube of sigma_t 100 read 0.0086 against the closed form
// 0.118 (tests/test_march_step.cpp).
#pragma once

#include <algorithm>
#include <cmath>

#include "core/math.h"

namespace murk {

struct MarchStep {
  RGB s0, sm, s1;  // sigma_t at the step's start, midpoint and end
  double h = 0;    // the step's length

  // Optical depth from the start to s in [0, h], per channel.
  RGB tau(double s) const {
    RGB out;
    for (int c = 0; c < 3; ++c) out[c] = tauOf(s0[c], sm[c], s1[c], s);
    return out;
  }
  // The step's transmittance e^{-tau(h)}.
  RGB transmittance() const {
    RGB out;
    for (int c = 0; c < 3; ++c) out[c] = std::exp(-tauOf(s0[c], sm[c], s1[c], h));
    return out;
  }
  // A point s in [0, h] from p(s) for the uniform number u, and the factor
  // e^{-tau_c(s)} / p(s) per channel that turns S(s) into the estimate of
  // the step's integral (uniform s and factor h e^{-tau_c(s)} where the
  // step is (nearly) transparent).
  double sample(double u, RGB* weight) const {
    const double a0 = s0.average(), am = sm.average(), a1 = s1.average();
    const double total = tauOf(a0, am, a1, h);
    double s = u * h;
    double pdf = 1 / h;
    if (total > 1e-7) {
      const double norm = -std::expm1(-total);       // 1 - e^{-tau(h)}
      const double target = -std::log1p(-u * norm);  // tau(s) of the draw, in [0, tau(h)]
      const double half = h / 2, tauHalf = tauOf(a0, am, a1, half);
      s = target <= tauHalf ? invert(a0, (am - a0) / half, target)
                            : half + invert(am, (a1 - am) / half, target - tauHalf);
      s = std::clamp(s, 0.0, h);
      const double sigma = s < half ? a0 + (am - a0) * s / half : am + (a1 - am) * (s - half) / half;
      pdf = sigma * std::exp(-tauOf(a0, am, a1, s)) / norm;
      if (!(pdf > 0)) {  // a draw where the model's sigma vanishes: the uniform point
        s = u * h;
        pdf = 1 / h;
      }
    }
    const RGB t = tau(s);
    for (int c = 0; c < 3; ++c) (*weight)[c] = std::exp(-t[c]) / pdf;
    return s;
  }

 private:
  // tau(s) for sigma linear from a at 0 to m at h/2 and to b at h.
  double tauOf(double a, double m, double b, double s) const {
    const double half = h / 2;
    if (s <= half) return a * s + (m - a) * s * s / (2 * half);
    const double x = s - half;
    return (a + m) * half / 2 + m * x + (b - m) * x * x / (2 * half);
  }
  // x >= 0 with alpha x + beta x^2 / 2 = d (alpha >= 0, the piece's sigma at its start).
  static double invert(double alpha, double beta, double d) {
    const double disc = std::max(0.0, alpha * alpha + 2 * beta * d);
    const double den = alpha + std::sqrt(disc);
    return den > 0 ? 2 * d / den : 0.0;
  }
};

}  // namespace murk
