// Smooth dielectric: Fresnel reflection or Snell refraction, chosen with
// probability F and 1 - F by uc, so the weight of either is 1 (times the
// 1/eta^2 radiance compression of a refraction on camera paths).
#include "materials/bsdf.h"

namespace murk {

namespace {

class Glass final : public Material {
 public:
  explicit Glass(const MaterialDesc& d) : ior_(d.ior) {}
  bool isSpecular() const override { return true; }
  RGB eval(const Vec3&, const Vec3&, const Vec3&, const Vec3&) const override { return RGB(0.0); }
  double pdf(const Vec3&, const Vec3&, const Vec3&, const Vec3&) const override { return 0; }
  bool sample(const Vec3& wo, const Vec3& ns, const Vec3&, double uc, double, double, TransportMode mode,
              BSDFSample* s) const override {
    const double cosO = dot(wo, ns);
    const double F = fresnelDielectric(cosO, ior_);
    s->specular = true;
    if (uc < F) {
      s->wi = ns * (2 * cosO) - wo;
      s->weight = RGB(1.0);
      s->pdf = F;
      return true;
    }
    // Refraction (Snell); eta = eta_t / eta_i relative to the side of wo.
    const bool entering = cosO > 0;
    const double eta = entering ? ior_ : 1.0 / ior_;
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
  RGB albedo() const override { return RGB(1.0); }

 private:
  double ior_;
};

}  // namespace

std::unique_ptr<Material> makeGlass(const MaterialDesc& d) { return std::make_unique<Glass>(d); }

}  // namespace murk
