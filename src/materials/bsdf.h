// Diffuse, mirror and glass. Directions point away from the surface: wo
// towards the previous vertex, wi towards the next. All are two-sided except
// glass, whose outside is the side the geometric normal points to.
#pragma once

#include "core/math.h"
#include "scene/scene_desc.h"

namespace murk {

enum class TransportMode { Radiance, Importance };  // camera paths, photon paths

struct BSDFSample {
  Vec3 wi;
  RGB weight;   // f * |cos| / pdf
  double pdf = 0;
  bool specular = false;
  double etaSq = 1;  // eta^2 of a refraction (1 otherwise): undoes the 1/eta^2 radiance scale for roulette
};

inline bool isSpecular(const MaterialDesc& m) { return m.type != MaterialDesc::Type::Diffuse; }

// Fresnel reflectance of an unpolarised dielectric interface; eta = eta_t / eta_i.
inline double fresnelDielectric(double cosI, double eta) {
  cosI = clamp(cosI, -1.0, 1.0);
  if (cosI < 0) { eta = 1 / eta; cosI = -cosI; }
  const double sin2T = (1 - cosI * cosI) / (eta * eta);
  if (sin2T >= 1) return 1.0;
  const double cosT = safeSqrt(1 - sin2T);
  const double rPar = (eta * cosI - cosT) / (eta * cosI + cosT);
  const double rPerp = (cosI - eta * cosT) / (cosI + eta * cosT);
  return 0.5 * (rPar * rPar + rPerp * rPerp);
}

// Lambertian value f * |cos(wi)| for two-sided diffuse (zero across the surface).
RGB evalDiffuse(const MaterialDesc& m, const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng);
double pdfDiffuse(const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng);

bool sampleBSDF(const MaterialDesc& m, const Vec3& wo, const Vec3& ns, const Vec3& ng, double uc,
                double u1, double u2, TransportMode mode, BSDFSample* s);

}  // namespace murk
