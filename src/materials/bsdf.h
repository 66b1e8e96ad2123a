// Materials: one interface (eval, sample, pdf, isSpecular), one class per
// type (diffuse.cpp, mirror.cpp, glass.cpp). Directions point away from the
// surface: wo towards the previous vertex, wi towards the next. All are
// two-sided except glass, whose outside is the side the geometric normal
// points to.
#pragma once

#include <memory>

#include "core/math.h"
#include "scene/scene_desc.h"

namespace murk {

enum class TransportMode { Radiance, Importance };  // camera paths, photon paths

struct BSDFSample {
  Vec3 wi;
  RGB weight;  // f * |cos| / pdf
  double pdf = 0;
  bool specular = false;
  double etaSq = 1;  // eta^2 of a refraction (1 otherwise): undoes the 1/eta^2 radiance scale for roulette
};

// Fresnel reflectance of an unpolarised dielectric interface; eta = eta_t / eta_i.
inline double fresnelDielectric(double cosI, double eta) {
  cosI = clamp(cosI, -1.0, 1.0);
  if (cosI < 0) {
    eta = 1 / eta;
    cosI = -cosI;
  }
  const double sin2T = (1 - cosI * cosI) / (eta * eta);
  if (sin2T >= 1) return 1.0;
  const double cosT = safeSqrt(1 - sin2T);
  const double rPar = (eta * cosI - cosT) / (eta * cosI + cosT);
  const double rPerp = (cosI - eta * cosT) / (cosI + eta * cosT);
  return 0.5 * (rPar * rPar + rPerp * rPerp);
}

class Material {
 public:
  virtual ~Material() = default;
  // Only delta lobes (mirror, glass): eval and pdf are 0, light sampling
  // cannot help, and integrators count the bounce as specular.
  virtual bool isSpecular() const = 0;
  // f * |cos(wi)| (0 for specular materials).
  virtual RGB eval(const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng) const = 0;
  // Solid-angle pdf that sample() gives wi (0 for specular materials).
  virtual double pdf(const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng) const = 0;
  // uc picks a lobe (glass: reflect or refract), u1, u2 the direction.
  virtual bool sample(const Vec3& wo, const Vec3& ns, const Vec3& ng, double uc, double u1, double u2,
                      TransportMode mode, BSDFSample* s) const = 0;
  // Directional-hemispherical reflectance bound per channel (photon
  // Russian roulette): the albedo of diffuse, the reflectance of a mirror.
  virtual RGB albedo() const = 0;
};

std::unique_ptr<Material> makeDiffuse(const MaterialDesc& d);
std::unique_ptr<Material> makeMirror(const MaterialDesc& d);
std::unique_ptr<Material> makeGlass(const MaterialDesc& d);
std::unique_ptr<Material> makeMaterial(const MaterialDesc& d);

// Shading normal turned to the side of w (two-sided materials).
inline Vec3 faceForward(const Vec3& n, const Vec3& w) { return dot(n, w) < 0 ? -n : n; }

}  // namespace murk
