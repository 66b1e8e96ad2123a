#include "world/medium_light.h"

#include <cmath>

#include "core/sampling.h"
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
  // A photon: a medium chosen by its power, a point x of its emissive-voxel
  // sampler (u1 the medium, u2..u4 and one more the voxel and the point in
  // its trilinear tent) with flux 4 pi eps(x) / pdf(x), divided by the
  // choice and sel, and a uniform direction (the flux is already per 4 pi
  // sr: isotropic emission).
  bool emit(double u1, double u2, double u3, double u4, RNG& rng, MediaContext& ctx, const BoundingSphere&, double sel,
            PhotonRay* out) const override {
    const double u5 = rng.uniform();
    Vec3 x;
    RGB flux;
    if (!media_.sampleEmittedPhoton(u1, u2, u3, u4, u5, ctx, &x, &flux)) return false;
    // v before u: the order GCC gave the photon tracer's former
    // sampleUniformSphere(rng.uniform(), rng.uniform()).
    const double v = rng.uniform(), u = rng.uniform();
    out->ray = Ray{x, sampleUniformSphere(u, v)};
    out->flux = flux / sel;
    return true;
  }
  // Aimed (the caustic pass: at specular shapes): the point as emit draws
  // it, the direction from the cone mixture towards the targets, the
  // intensity 4 pi eps(x) / (4 pi pdf(x)) divided by that pdf.
  bool emitTowards(const std::vector<BoundingSphere>& targets, const BoundingSphere&, double sel, RNG& rng,
                   MediaContext& ctx, PhotonRay* out) const override {
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform(), u4 = rng.uniform(), u5 = rng.uniform();
    Vec3 x;
    RGB flux;
    if (!media_.sampleEmittedPhoton(u1, u2, u3, u4, u5, ctx, &x, &flux)) return false;
    const Vec3 w = sampleCone(targets, x, rng);
    const double pdf = coneMixturePdf(targets, x, w);
    if (!(pdf > 0)) return false;
    out->ray = Ray{x, w};
    out->flux = flux / (sel * 4 * kPi * pdf);
    return true;
  }
  // The camera's marcher and final-gather rays pick up the emission itself.
  bool photonsScatteredOnly() const override { return true; }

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
