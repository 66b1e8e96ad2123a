// Constant environment: radiance L from every direction at infinity
// (Lights merges several into one). Sampled uniformly on the sphere.
#include "core/sampling.h"
#include "lights/light.h"

namespace murk {

namespace {

class EnvironmentLight final : public Light {
 public:
  explicit EnvironmentLight(const LightDesc& d) : radiance_(d.radiance) {}
  bool isDelta() const override { return false; }
  bool isInfinite() const override { return true; }

  bool sampleLi(const Vec3&, double u1, double u2, LightSample* s) const override {
    s->wi = sampleUniformSphere(u1, u2);
    s->dist = kInfinity;
    s->Li = radiance_;
    s->pdf = uniformSpherePdf();
    s->isDelta = false;
    return true;
  }
  double pdfLi(const Vec3&, const Vec3&, const Vec3&) const override { return uniformSpherePdf(); }
  RGB Le(const Vec3&) const override { return radiance_; }

  // 4 pi L over the disk of the scene's bounding sphere.
  RGB power(const BoundingSphere& scene) const override {
    const double disk = kPi * scene.radius * scene.radius;
    return radiance_ * (4 * kPi * disk);
  }
  // Uniform directions, each from the disk of the bounding sphere.
  bool emit(double u1, double u2, double u3, double u4, RNG&, MediaContext&, const BoundingSphere& scene, double sel,
            PhotonRay* out) const override {
    out->flux = power(scene) / sel;
    out->ray = rayFromSceneDisk(sampleUniformSphere(u3, u4), scene, u1, u2);
    return true;
  }
  bool emitTowards(const std::vector<BoundingSphere>& targets, const BoundingSphere& scene, double sel, RNG& rng,
                   MediaContext&, PhotonRay* out) const override {
    const Vec3 d = sampleUniformSphere(rng.uniform(), rng.uniform());
    out->ray = aimedRayAlong(d, targets, scene, rng);
    const double pdfArea = diskMixturePdf(targets, out->ray.o, d);
    out->flux = radiance_ * (4 * kPi) / (sel * pdfArea);
    return true;
  }

  // pi L at a surface (the cosine-weighted hemisphere), 4 pi L in a medium.
  double importance(const LightSampleContext& ctx) const override {
    const bool surface = length2(ctx.n) > 0;
    return radiance_.average() * (surface ? kPi : 4 * kPi);
  }
  double unoccludedProxy(const Vec3&) const override { return 4 * kPi * radiance_.luminance(); }

 private:
  RGB radiance_;
};

}  // namespace

std::unique_ptr<Light> makeEnvironmentLight(const LightDesc& d) { return std::make_unique<EnvironmentLight>(d); }

}  // namespace murk
