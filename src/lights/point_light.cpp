// Point light: intensity I (W/sr) at a position; delta in direction.
#include "core/sampling.h"
#include "lights/light.h"

namespace murk {

namespace {

class PointLight final : public Light {
 public:
  explicit PointLight(const LightDesc& d) : position_(d.position), intensity_(d.intensity) {
    // Irradiance I / d^2 from every direction.
    bounds_.centre = position_;
    bounds_.radius = 0;
    bounds_.phi = intensity_.average();
    bounds_.cosThetaO = -1;
    bounds_.cosThetaE = 0;
  }
  bool isDelta() const override { return true; }
  bool isInfinite() const override { return false; }

  bool sampleLi(const Vec3& p, double, double, LightSample* s) const override {
    const Vec3 d = position_ - p;
    const double d2 = length2(d);
    s->dist = std::sqrt(d2);
    s->wi = d / s->dist;
    s->Li = intensity_ / d2;
    s->pdf = 1;  // delta: no density
    s->isDelta = true;
    return true;
  }
  double pdfLi(const Vec3&, const Vec3&, const Vec3&) const override { return 0; }
  RGB Le(const Vec3&) const override { return RGB(0.0); }

  RGB power(const BoundingSphere&) const override { return intensity_ * (4 * kPi); }
  bool emit(double u1, double u2, double, double, RNG&, MediaContext&, const BoundingSphere& scene, double sel,
            PhotonRay* out) const override {
    out->flux = power(scene) / sel;
    out->ray = Ray{position_, sampleUniformSphere(u1, u2)};
    return true;
  }
  bool emitTowards(const std::vector<BoundingSphere>& targets, const BoundingSphere&, double sel, RNG& rng,
                   MediaContext&, PhotonRay* out) const override {
    const Vec3 w = sampleCone(targets, position_, rng);
    out->ray = Ray{position_, w};
    out->flux = intensity_ / (sel * coneMixturePdf(targets, position_, w));
    return true;
  }

  double importance(const LightSampleContext& ctx) const override { return bounds_.importance(ctx); }
  double unoccludedProxy(const Vec3& x) const override {
    return intensity_.luminance() / std::max(1e-12, length2(position_ - x));
  }

 private:
  Vec3 position_;
  RGB intensity_;
  LightBounds bounds_;
};

}  // namespace

std::unique_ptr<Light> makePointLight(const LightDesc& d) { return std::make_unique<PointLight>(d); }

}  // namespace murk
