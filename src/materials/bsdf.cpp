#include "materials/bsdf.h"

#include "core/sampling.h"

namespace murk {

namespace {
// Shading normal turned to the side of wo (two-sided materials).
inline Vec3 faceForward(const Vec3& n, const Vec3& w) { return dot(n, w) < 0 ? -n : n; }
}  // namespace

RGB evalDiffuse(const MaterialDesc& m, const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng) {
  // Reflection only: wi must leave on the same geometric side as wo.
  if (dot(wo, ng) * dot(wi, ng) <= 0) return RGB(0.0);
  const Vec3 n = faceForward(ns, wo);
  const double c = dot(n, wi);
  return c > 0 ? m.albedo * (c * kInvPi) : RGB(0.0);
}

double pdfDiffuse(const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng) {
  if (dot(wo, ng) * dot(wi, ng) <= 0) return 0;
  return cosineHemispherePdf(dot(faceForward(ns, wo), wi));
}

bool sampleBSDF(const MaterialDesc& m, const Vec3& wo, const Vec3& ns, const Vec3& ng, double uc,
                double u1, double u2, TransportMode mode, BSDFSample* s) {
  switch (m.type) {
    case MaterialDesc::Type::Diffuse: {
      const Vec3 n = faceForward(ns, wo);
      const Vec3 local = sampleCosineHemisphere(u1, u2);
      s->wi = Frame(n).toWorld(local);
      s->pdf = cosineHemispherePdf(local.z);
      if (s->pdf <= 0 || dot(wo, ng) * dot(s->wi, ng) <= 0) return false;
      s->weight = m.albedo;  // (albedo / pi) cos / (cos / pi)
      s->specular = false;
      return true;
    }
    case MaterialDesc::Type::Mirror: {
      const Vec3 n = faceForward(ns, wo);
      s->wi = n * (2 * dot(wo, n)) - wo;
      if (dot(wo, ng) * dot(s->wi, ng) <= 0) return false;
      s->weight = m.reflectance;
      s->pdf = 1;
      s->specular = true;
      return true;
    }
    case MaterialDesc::Type::Glass: {
      const double cosO = dot(wo, ns);
      const double F = fresnelDielectric(cosO, m.ior);
      s->specular = true;
      if (uc < F) {
        s->wi = ns * (2 * cosO) - wo;
        s->weight = RGB(1.0);
        s->pdf = F;
        return true;
      }
      // Refraction (Snell); eta = eta_t / eta_i relative to the side of wo.
      const bool entering = cosO > 0;
      const double eta = entering ? m.ior : 1.0 / m.ior;
      const Vec3 n = entering ? ns : -ns;
      const double c = std::abs(cosO);
      const double sin2T = (1 - c * c) / (eta * eta);
      if (sin2T >= 1) return false;  // cannot happen when F < 1
      const double cosT = std::sqrt(1 - sin2T);
      s->wi = -wo / eta + n * (c / eta - cosT);
      s->pdf = 1 - F;
      // Radiance is compressed entering a denser medium (Veach 1997, 5.2).
      s->weight = RGB(mode == TransportMode::Radiance ? 1.0 / (eta * eta) : 1.0);
      s->etaSq = eta * eta;
      return true;
    }
  }
  return false;
}

}  // namespace murk
