// Phase functions. Convention (scene format): cos t is the cosine between the
// direction light travels before and after scattering. For a camera path that
// arrives along d and continues along wi, light travels -wi then -d, so
// cos t = dot(wi, d); for a photon arriving along d and leaving along d',
// cos t = dot(d, d'). Every sampler is exact, so pdf == value.
#pragma once

#include "core/math.h"
#include "core/sampling.h"
#include "scene/scene_desc.h"

namespace murk {

struct PhaseFunction {
  using Type = PhaseDesc::Type;  // one enum: the scene description's
  Type type = Type::Isotropic;
  double g = 0;   // HG asymmetry g, or Schlick's k; both in (-1, 1), > 0 forward
  double g1 = 0;  // meanCosine(), kept so that per-step users need no log

  static PhaseFunction isotropic() { return {}; }
  static PhaseFunction hg(double g) { return withMeanCosine({Type::HenyeyGreenstein, g}); }
  static PhaseFunction schlick(double k) { return withMeanCosine({Type::Schlick, k}); }
  static PhaseFunction withMeanCosine(PhaseFunction p) {
    p.g1 = p.meanCosine();
    return p;
  }

  // p(cos t), per steradian.
  double eval(double cosT) const {
    switch (type) {
      case Type::Isotropic: return kInv4Pi;
      case Type::HenyeyGreenstein: {
        // Henyey & Greenstein 1941.
        const double denom = 1.0 + g * g - 2.0 * g * cosT;
        return kInv4Pi * (1.0 - g * g) / (denom * std::sqrt(std::max(denom, 1e-300)));
      }
      case Type::Schlick: {
        // Blasi, Le Saec & Schlick 1993: p = (1 - k^2) / (4 pi (1 - k cos t)^2).
        const double denom = 1.0 - g * cosT;
        return kInv4Pi * (1.0 - g * g) / (denom * denom);
      }
    }
    return 0;
  }

  // Mean cosine g_1 = 2 pi integral(cos t p(cos t) dcos t): the first
  // Legendre coefficient, which scales the linear (l = 1) part of radiance.
  double meanCosine() const {
    switch (type) {
      case Type::Isotropic: return 0;
      case Type::HenyeyGreenstein: return g;
      case Type::Schlick: {
        const double k = g;
        if (std::abs(k) < 1e-3) return 2 * k / 3 + 2 * k * k * k / 15;  // series; the closed form cancels
        return 1 / k + (1 - k * k) / (2 * k * k) * std::log((1 - k) / (1 + k));
      }
    }
    return 0;
  }

  // Inverse-CDF sample of cos t for u in [0, 1).
  double sampleCos(double u) const {
    switch (type) {
      case Type::Isotropic: return 2.0 * u - 1.0;
      case Type::HenyeyGreenstein: {
        if (std::abs(g) < 1e-6) return 2.0 * u - 1.0;
        const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        return clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
      }
      case Type::Schlick: {
        // Invert CDF(c) = (1 - k^2)/(2k) (1/(1 - k c) - 1/(1 + k)) = u.
        const double k = g;
        if (std::abs(k) < 1e-6) return 2.0 * u - 1.0;
        return clamp((2.0 * u + k - 1.0) / (1.0 - k + 2.0 * k * u), -1.0, 1.0);
      }
    }
    return 0;
  }

  // Given the travel direction d before scattering, samples the travel
  // direction after; returns it and sets pdf (solid angle).
  Vec3 sample(const Vec3& d, double u1, double u2, double* pdf) const {
    const double c = sampleCos(u1);
    if (pdf) *pdf = eval(c);
    return directionAround(d, c, u2);
  }
};

}  // namespace murk
