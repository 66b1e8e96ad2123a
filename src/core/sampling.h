// Warping functions from [0,1)^2 to directions, each with its pdf.
#pragma once

#include "core/math.h"

namespace murk {

inline Vec3 sampleUniformSphere(double u1, double u2) {
  const double z = 1.0 - 2.0 * u1;
  const double r = safeSqrt(1.0 - z * z);
  const double phi = 2.0 * kPi * u2;
  return {r * std::cos(phi), r * std::sin(phi), z};
}
inline double uniformSpherePdf() { return kInv4Pi; }

// Cosine-weighted hemisphere about +z (Malley's method on a concentric disk).
inline Vec3 sampleCosineHemisphere(double u1, double u2) {
  const double a = 2.0 * u1 - 1.0, b = 2.0 * u2 - 1.0;
  double r = 0, phi = 0;
  if (a != 0 || b != 0) {
    if (std::abs(a) > std::abs(b)) {
      r = a;
      phi = (kPi / 4) * (b / a);
    } else {
      r = b;
      phi = kPi / 2 - (kPi / 4) * (a / b);
    }
  }
  const double x = r * std::cos(phi), y = r * std::sin(phi);
  return {x, y, safeSqrt(1.0 - x * x - y * y)};
}
inline double cosineHemispherePdf(double cosTheta) { return cosTheta > 0 ? cosTheta * kInvPi : 0.0; }

// Direction with polar cosine `cosTheta` about axis w (unit), azimuth 2*pi*u.
inline Vec3 directionAround(const Vec3& w, double cosTheta, double u) {
  const double sinTheta = safeSqrt(1.0 - cosTheta * cosTheta);
  const double phi = 2.0 * kPi * u;
  const Frame f(w);
  return f.toWorld({sinTheta * std::cos(phi), sinTheta * std::sin(phi), cosTheta});
}

inline double powerHeuristic(double fPdf, double gPdf) {
  const double f = fPdf * fPdf, g = gPdf * gPdf;
  if (std::isinf(f)) return 1.0;
  return (f + g) > 0 ? f / (f + g) : 0.0;
}

}  // namespace murk
