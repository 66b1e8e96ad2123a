#include "world/medium_light.h"

#include <cmath>

#include "media/media.h"

namespace murk {

namespace {

class MediumLight final : public Light {
 public:
  explicit MediumLight(const MediaSystem& media) : media_(media) {
    BBox b;
    for (size_t i = 0; i < media.size(); ++i)
      if (media.medium(i).emissive()) b.expand(media.medium(i).emissionBounds());
    if (b.empty() || !isFinite(b.lo) || !isFinite(b.hi)) b = media.bounds();
    bounds_.centre = b.center();
    bounds_.radius = 0.5 * length(b.diagonal());
    bounds_.phi = media.emissionPower() / (4 * kPi);
    bounds_.cosThetaO = -1;
    bounds_.cosThetaE = 0;
  }
  bool isDelta() const override { return false; }
  bool isInfinite() const override { return false; }
  bool isVolume() const override { return true; }

  bool sampleLi(const Vec3&, double, double, LightSample*) const override { return false; }
  double pdfLi(const Vec3&, const Vec3&, const Vec3&) const override { return 0; }
  RGB Le(const Vec3&) const override { return RGB(0.0); }

  bool sampleLine(const Vec3& p, double u1, double u2, RNG& rng, MediaContext& ctx, LightSample* s) const override {
    Vec3 x;
    double pdfV = 0;
    const double u3 = rng.uniform(), u4 = rng.uniform(), u5 = rng.uniform();
    if (!media_.sampleEmission(u1, u2, u3, u4, u5, &x, &pdfV)) return false;
    const double d2 = length2(x - p);
    if (!(d2 > 0)) return false;
    s->wi = (x - p) / std::sqrt(d2);
    s->dist = kInfinity;
    s->Li = RGB(1.0);
    s->isDelta = false;
    s->pdf = media_.emissionLinePdf(p, s->wi, ctx);
    return s->pdf > 0;
  }
  double pdfLine(const Vec3& p, const Vec3& wi, MediaContext& ctx) const override {
    return media_.emissionLinePdf(p, wi, ctx);
  }

  RGB power(const BoundingSphere&) const override { return RGB(media_.emissionPower()); }
  // Photons from the media are the photon tracer's own emission stratum
  // (photons/photon_tracer.cpp), which needs the media's per-thread lookups.
  bool emit(double, double, double, double, const BoundingSphere&, double, PhotonRay*) const override { return false; }
  bool emitTowards(const std::vector<BoundingSphere>&, const BoundingSphere&, double, RNG&, PhotonRay*) const override {
    return false;
  }

  double importance(const LightSampleContext& ctx) const override { return bounds_.importance(ctx); }
  double unoccludedProxy(const Vec3&) const override { return 0; }

 private:
  const MediaSystem& media_;
  LightBounds bounds_;
};

}  // namespace

std::unique_ptr<Light> makeMediumLight(const MediaSystem& media) {
  if (!media.emissive() || !(media.emissionPower() > 0)) return nullptr;
  return std::make_unique<MediumLight>(media);
}

}  // namespace murk
