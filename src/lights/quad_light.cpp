// Quad light: constant radiance L leaving the front (the side cross(u, v)
// points to) of the parallelogram corner + a u + b v; the back is black.
// Sampled by area (uniform in (a, b)), converted to solid angle.
#include "core/sampling.h"
#include "lights/light.h"

namespace murk {

namespace {

class QuadLight final : public Light {
 public:
  explicit QuadLight(const LightDesc& d) : corner_(d.corner), u_(d.u), v_(d.v), radiance_(d.radiance) {
    // Irradiance at most L A cos(theta_L) / d^2, normals all along
    // cross(u, v), emission into its hemisphere (the back is black).
    const Vec3 nc = cross(u_, v_);
    const double area = length(nc);
    const Vec3 c = corner_ + (u_ + v_) * 0.5;
    bounds_.centre = c;
    bounds_.radius = 0.5 * std::max(length(u_ + v_), length(u_ - v_));
    bounds_.phi = radiance_.average() * area;
    bounds_.w = area > 0 ? nc / area : Vec3(0, 0, 1);
    bounds_.cosThetaO = 1;
    bounds_.cosThetaE = 0;
  }
  bool isDelta() const override { return false; }
  bool isInfinite() const override { return false; }

  bool sampleLi(const Vec3& p, double u1, double u2, LightSample* s) const override {
    const Vec3 q = corner_ + u_ * u1 + v_ * u2;
    const Vec3 nc = cross(u_, v_);
    const double area = length(nc);
    const Vec3 n = nc / area;
    const Vec3 d = q - p;
    const double d2 = length2(d);
    s->dist = std::sqrt(d2);
    s->wi = d / s->dist;
    const double cosL = -dot(n, s->wi);
    if (cosL <= 0 || d2 == 0) return false;  // back side is black
    s->Li = radiance_;
    s->pdf = d2 / (cosL * area);
    s->isDelta = false;
    return true;
  }
  // Area-to-solid-angle: |q - p|^2 / (cos(theta_l) A) for the point q.
  double pdfLi(const Vec3& p, const Vec3&, const Vec3& q) const override {
    const Vec3 nc = cross(u_, v_);
    const double area = length(nc);
    const Vec3 d = q - p;
    const double d2 = length2(d);
    const double cosL = -dot(nc / area, d / std::sqrt(d2));
    if (cosL <= 0) return 0;
    const double denom = cosL * area;
    return d2 / denom;
  }
  RGB Le(const Vec3& d) const override { return dot(cross(u_, v_), d) < 0 ? radiance_ : RGB(0.0); }

  RGB power(const BoundingSphere&) const override { return radiance_ * (kPi * length(cross(u_, v_))); }
  bool emit(double u1, double u2, double u3, double u4, RNG&, MediaContext&, const BoundingSphere& scene, double sel,
            PhotonRay* out) const override {
    out->flux = power(scene) / sel;
    const Vec3 n = normalize(cross(u_, v_));
    const Vec3 local = sampleCosineHemisphere(u3, u4);
    const Vec3 p = corner_ + u_ * u1 + v_ * u2;
    const Vec3 d = Frame(n).toWorld(local);
    out->ray = Ray{p + n * (1e-6 * (1 + length(p))), d};
    return true;
  }
  bool emitTowards(const std::vector<BoundingSphere>& targets, const BoundingSphere&, double sel, RNG& rng,
                   MediaContext&, PhotonRay* out) const override {
    const Vec3 nc = cross(u_, v_);
    const double area = length(nc);
    const Vec3 n = nc / area;
    const Vec3 x = corner_ + u_ * rng.uniform() + v_ * rng.uniform();
    const Vec3 w = sampleCone(targets, x, rng);
    const double cosL = dot(n, w);
    if (cosL <= 0) return false;  // the back is black: this emission carries nothing
    out->ray = Ray{x + n * (1e-6 * (1 + length(x))), w};
    out->flux = radiance_ * (cosL * area / (sel * coneMixturePdf(targets, x, w)));
    return true;
  }

  double importance(const LightSampleContext& ctx) const override { return bounds_.importance(ctx); }
  double unoccludedProxy(const Vec3& x) const override {
    // A point at the centre, but softened so that it stays positive
    // beside the quad and finite next to it (a quad lights its own plane).
    const Vec3 c = corner_ + (u_ + v_) * 0.5;
    const Vec3 nc = cross(u_, v_);
    const double area = length(nc);
    const double d2 = std::max(1e-12, length2(c - x));
    const double cosL = dot(nc, x - c) / (area * std::sqrt(d2));
    return radiance_.luminance() * area * 0.5 * (1 + cosL) / std::max(d2, area);
  }

 private:
  Vec3 corner_, u_, v_;
  RGB radiance_;
  LightBounds bounds_;
};

}  // namespace

std::unique_ptr<Light> makeQuadLight(const LightDesc& d) { return std::make_unique<QuadLight>(d); }

}  // namespace murk
