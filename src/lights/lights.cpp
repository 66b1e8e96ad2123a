#include "lights/lights.h"

#include "core/sampling.h"

namespace murk {

namespace {
RGB lightPower(const LightDesc& l, double radius) {
  const double disk = kPi * radius * radius;
  switch (l.type) {
    case LightDesc::Type::Point: return l.intensity * (4 * kPi);
    case LightDesc::Type::Quad: return l.radiance * (kPi * length(cross(l.u, l.v)));
    case LightDesc::Type::Directional: return l.irradiance * disk;
    case LightDesc::Type::Environment: return l.radiance * (4 * kPi * disk);
  }
  return RGB(0.0);
}
}  // namespace

Lights::Lights(const std::vector<LightDesc>& lights, const BBox& bounds) {
  if (!bounds.empty()) {
    center_ = bounds.center();
    radius_ = std::max(1e-6, 0.5 * length(bounds.diagonal()));
  }
  for (const LightDesc& l : lights) {
    if (l.type == LightDesc::Type::Environment) {
      envRadiance_ += l.radiance;
      if (envIndex_ >= 0) continue;  // merged
      envIndex_ = int(lights_.size());
    }
    lights_.push_back(l);
  }
  if (envIndex_ >= 0) lights_[envIndex_].radiance = envRadiance_;
  std::vector<double> power;
  double total = 0;
  for (const LightDesc& l : lights_) {
    power.push_back(lightPower(l, radius_).average());
    total += power.back();
  }
  double acc = 0;
  for (size_t i = 0; i < lights_.size(); ++i) {
    prob_.push_back(total > 0 ? power[i] / total : 1.0 / lights_.size());
    acc += prob_.back();
    cdf_.push_back(acc);
  }
  if (!cdf_.empty()) cdf_.back() = 1.0;
}

int Lights::select(double u) const {
  int li = 0;
  while (li + 1 < int(cdf_.size()) && u >= cdf_[li]) ++li;
  return li;
}

bool Lights::sample(const Vec3& p, double uSelect, double u1, double u2, LightSample* s) const {
  if (lights_.empty()) return false;
  const int li = select(uSelect);
  const double sel = prob_[li];
  if (sel <= 0 || !sampleLight(li, p, u1, u2, s)) return false;
  s->pdf *= sel;
  return true;
}

bool Lights::sampleLight(int li, const Vec3& p, double u1, double u2, LightSample* s) const {
  const LightDesc& l = lights_[li];
  s->light = li;
  switch (l.type) {
    case LightDesc::Type::Point: {
      const Vec3 d = l.position - p;
      const double d2 = length2(d);
      s->dist = std::sqrt(d2);
      s->wi = d / s->dist;
      s->Li = l.intensity / d2;
      s->pdf = 1;  // delta: no density
      s->isDelta = true;
      return true;
    }
    case LightDesc::Type::Directional:
      s->wi = -l.direction;
      s->dist = kInfinity;
      s->Li = l.irradiance;
      s->pdf = 1;  // delta: no density
      s->isDelta = true;
      return true;
    case LightDesc::Type::Environment:
      s->wi = sampleUniformSphere(u1, u2);
      s->dist = kInfinity;
      s->Li = l.radiance;
      s->pdf = uniformSpherePdf();
      s->isDelta = false;
      return true;
    case LightDesc::Type::Quad: {
      const Vec3 q = l.corner + l.u * u1 + l.v * u2;
      const Vec3 nc = cross(l.u, l.v);
      const double area = length(nc);
      const Vec3 n = nc / area;
      const Vec3 d = q - p;
      const double d2 = length2(d);
      s->dist = std::sqrt(d2);
      s->wi = d / s->dist;
      const double cosL = -dot(n, s->wi);
      if (cosL <= 0 || d2 == 0) return false;  // back side is black
      s->Li = l.radiance;
      s->pdf = d2 / (cosL * area);
      s->isDelta = false;
      return true;
    }
  }
  return false;
}


double Lights::unoccludedProxy(const Vec3& x) const {
  double e = 0;
  for (const LightDesc& l : lights_) {
    switch (l.type) {
      case LightDesc::Type::Point: e += l.intensity.luminance() / std::max(1e-12, length2(l.position - x)); break;
      case LightDesc::Type::Quad: {
        // A point at the centre, but softened so that it stays positive
        // beside the quad and finite next to it (a quad lights its own plane).
        const Vec3 c = l.corner + (l.u + l.v) * 0.5;
        const Vec3 nc = cross(l.u, l.v);
        const double area = length(nc);
        const double d2 = std::max(1e-12, length2(c - x));
        const double cosL = dot(nc, x - c) / (area * std::sqrt(d2));
        e += l.radiance.luminance() * area * 0.5 * (1 + cosL) / std::max(d2, area);
        break;
      }
      case LightDesc::Type::Directional: e += l.irradiance.luminance(); break;
      case LightDesc::Type::Environment: e += 4 * kPi * l.radiance.luminance(); break;
    }
  }
  return e;
}

RGB Lights::totalPower() const {
  RGB p(0.0);
  for (const LightDesc& l : lights_) p += lightPower(l, radius_);
  return p;
}

bool Lights::emitPhoton(double uSel, double u1, double u2, double u3, double u4, PhotonRay* out) const {
  if (lights_.empty()) return false;
  const int li = select(uSel);
  const LightDesc& l = lights_[li];
  const double sel = prob_[li];
  if (sel <= 0) return false;
  out->light = li;
  out->flux = lightPower(l, radius_) / sel;
  switch (l.type) {
    case LightDesc::Type::Point:
      out->ray = Ray{l.position, sampleUniformSphere(u1, u2)};
      return true;
    case LightDesc::Type::Quad: {
      const Vec3 n = normalize(cross(l.u, l.v));
      const Vec3 local = sampleCosineHemisphere(u3, u4);
      const Vec3 p = l.corner + l.u * u1 + l.v * u2;
      const Vec3 d = Frame(n).toWorld(local);
      out->ray = Ray{p + n * (1e-6 * (1 + length(p))), d};
      return true;
    }
    case LightDesc::Type::Directional:
    case LightDesc::Type::Environment: {
      // Environment photons travel along uniform directions; both start on a
      // disk of the bounding sphere's radius, just outside it.
      const Vec3 d = l.type == LightDesc::Type::Directional ? l.direction : sampleUniformSphere(u3, u4);
      const Frame f(d);
      const double r = radius_ * std::sqrt(u1), phi = 2 * kPi * u2;
      const Vec3 o = center_ - d * (radius_ * 1.001) + f.s * (r * std::cos(phi)) + f.t * (r * std::sin(phi));
      out->ray = Ray{o, d};
      return true;
    }
  }
  return false;
}

RGB Lights::quadEmission(int li, const Vec3& d) const {
  const LightDesc& l = lights_[li];
  return dot(cross(l.u, l.v), d) < 0 ? l.radiance : RGB(0.0);
}

namespace {
// Area-to-solid-angle terms of a point q on quad light l seen from p:
// *d2 = |q - p|^2, *denom = cos(theta_l) x area; false when q faces away.
bool quadSolidAngleTerms(const LightDesc& l, const Vec3& p, const Vec3& q, double* d2, double* denom) {
  const Vec3 nc = cross(l.u, l.v);
  const double area = length(nc);
  const Vec3 d = q - p;
  *d2 = length2(d);
  const double cosL = -dot(nc / area, d / std::sqrt(*d2));
  if (cosL <= 0) return false;
  *denom = cosL * area;
  return true;
}
}  // namespace

double Lights::quadPdf(int li, const Vec3& p, const Vec3& q) const {
  double d2, denom;
  if (!quadSolidAngleTerms(lights_[li], p, q, &d2, &denom)) return 0;
  return prob_[li] * d2 / denom;
}

double Lights::quadSolidAnglePdf(int li, const Vec3& p, const Vec3& q) const {
  double d2, denom;
  if (!quadSolidAngleTerms(lights_[li], p, q, &d2, &denom)) return 0;
  return d2 / denom;
}

double Lights::environmentPdf() const {
  return envIndex_ >= 0 ? prob_[envIndex_] * uniformSpherePdf() : 0.0;
}

}  // namespace murk
