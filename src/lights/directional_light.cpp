// Directional light: irradiance E arriving along one direction from
// infinitely far; delta in direction.
#include "lights/light.h"

namespace murk {

namespace {

class DirectionalLight final : public Light {
 public:
  explicit DirectionalLight(const LightDesc& d) : direction_(d.direction), irradiance_(d.irradiance) {}
  bool isDelta() const override { return true; }
  bool isInfinite() const override { return true; }

  bool sampleLi(const Vec3&, double, double, LightSample* s) const override {
    s->wi = -direction_;
    s->dist = kInfinity;
    s->Li = irradiance_;
    s->pdf = 1;  // delta: no density
    s->isDelta = true;
    return true;
  }
  double pdfLi(const Vec3&, const Vec3&, const Vec3&) const override { return 0; }
  RGB Le(const Vec3&) const override { return RGB(0.0); }

  // E over the disk of the scene's bounding sphere.
  RGB power(const BoundingSphere& scene) const override {
    const double disk = kPi * scene.radius * scene.radius;
    return irradiance_ * disk;
  }
  bool emit(double u1, double u2, double, double, RNG&, MediaContext&, const BoundingSphere& scene, double sel,
            PhotonRay* out) const override {
    out->flux = power(scene) / sel;
    out->ray = rayFromSceneDisk(direction_, scene, u1, u2);
    return true;
  }
  bool emitTowards(const std::vector<BoundingSphere>& targets, const BoundingSphere& scene, double sel, RNG& rng,
                   MediaContext&, PhotonRay* out) const override {
    out->ray = aimedRayAlong(direction_, targets, scene, rng);
    const double pdfArea = diskMixturePdf(targets, out->ray.o, direction_);
    out->flux = irradiance_ / (sel * pdfArea);
    return true;
  }

  // E, times the receiver's |cos| at a surface.
  double importance(const LightSampleContext& ctx) const override {
    const double scale = irradiance_.average();
    const bool surface = length2(ctx.n) > 0;
    return surface ? scale * std::abs(dot(-direction_, ctx.n)) / std::sqrt(length2(ctx.n)) : scale;
  }
  double unoccludedProxy(const Vec3&) const override { return irradiance_.luminance(); }

 private:
  Vec3 direction_;  // the direction light travels
  RGB irradiance_;
};

}  // namespace

std::unique_ptr<Light> makeDirectionalLight(const LightDesc& d) { return std::make_unique<DirectionalLight>(d); }

}  // namespace murk
