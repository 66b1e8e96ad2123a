// Two-sided Lambertian reflection, f = albedo / pi, sampled by the cosine
// lobe about the shading normal on wo's side.
#include "core/sampling.h"
#include "materials/bsdf.h"

namespace murk {

namespace {

class Diffuse final : public Material {
 public:
  explicit Diffuse(const MaterialDesc& d) : albedo_(d.albedo) {}
  bool isSpecular() const override { return false; }

  RGB eval(const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng) const override {
    // Reflection only: wi must leave on the same geometric side as wo.
    if (dot(wo, ng) * dot(wi, ng) <= 0) return RGB(0.0);
    const Vec3 n = faceForward(ns, wo);
    const double c = dot(n, wi);
    return c > 0 ? albedo_ * (c * kInvPi) : RGB(0.0);
  }
  double pdf(const Vec3& wo, const Vec3& wi, const Vec3& ns, const Vec3& ng) const override {
    if (dot(wo, ng) * dot(wi, ng) <= 0) return 0;
    return cosineHemispherePdf(dot(faceForward(ns, wo), wi));
  }
  bool sample(const Vec3& wo, const Vec3& ns, const Vec3& ng, double, double u1, double u2, TransportMode,
              BSDFSample* s) const override {
    const Vec3 n = faceForward(ns, wo);
    const Vec3 local = sampleCosineHemisphere(u1, u2);
    s->wi = Frame(n).toWorld(local);
    s->pdf = cosineHemispherePdf(local.z);
    if (s->pdf <= 0 || dot(wo, ng) * dot(s->wi, ng) <= 0) return false;
    s->weight = albedo_;  // (albedo / pi) cos / (cos / pi)
    s->specular = false;
    return true;
  }
  RGB albedo() const override { return albedo_; }

 private:
  RGB albedo_;
};

}  // namespace

std::unique_ptr<Material> makeDiffuse(const MaterialDesc& d) { return std::make_unique<Diffuse>(d); }

}  // namespace murk
