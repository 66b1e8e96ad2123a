// Perfect two-sided mirror with a reflectance per channel.
#include "materials/bsdf.h"

namespace murk {

namespace {

class Mirror final : public Material {
 public:
  explicit Mirror(const MaterialDesc& d) : reflectance_(d.reflectance) {}
  bool isSpecular() const override { return true; }
  RGB eval(const Vec3&, const Vec3&, const Vec3&, const Vec3&) const override { return RGB(0.0); }
  double pdf(const Vec3&, const Vec3&, const Vec3&, const Vec3&) const override { return 0; }
  bool sample(const Vec3& wo, const Vec3& ns, const Vec3& ng, double, double, double, TransportMode,
              BSDFSample* s) const override {
    const Vec3 n = faceForward(ns, wo);
    s->wi = n * (2 * dot(wo, n)) - wo;
    if (dot(wo, ng) * dot(s->wi, ng) <= 0) return false;
    s->weight = reflectance_;
    s->pdf = 1;
    s->specular = true;
    return true;
  }
  RGB albedo() const override { return reflectance_; }

 private:
  RGB reflectance_;
};

}  // namespace

std::unique_ptr<Material> makeMirror(const MaterialDesc& d) { return std::make_unique<Mirror>(d); }

}  // namespace murk
