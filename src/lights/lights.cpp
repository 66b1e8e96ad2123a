#include "lights/lights.h"

#include "core/sampling.h"

namespace murk {

std::unique_ptr<Light> makeLight(const LightDesc& l) {
  switch (l.type) {
    case LightDesc::Type::Point: return makePointLight(l);
    case LightDesc::Type::Quad: return makeQuadLight(l);
    case LightDesc::Type::Directional: return makeDirectionalLight(l);
    case LightDesc::Type::Environment: return makeEnvironmentLight(l);
  }
  return nullptr;
}

Lights::Lights(const std::vector<LightDesc>& lights, const BBox& bounds) {
  if (!bounds.empty()) {
    sphere_.center = bounds.center();
    sphere_.radius = std::max(1e-6, 0.5 * length(bounds.diagonal()));
  }
  for (const LightDesc& l : lights) {
    if (l.type == LightDesc::Type::Environment) {
      envRadiance_ += l.radiance;
      if (envIndex_ >= 0) continue;  // merged
      envIndex_ = int(descs_.size());
    }
    descs_.push_back(l);
  }
  if (envIndex_ >= 0) descs_[envIndex_].radiance = envRadiance_;
  for (const LightDesc& l : descs_) lights_.push_back(makeLight(l));
  std::vector<double> power;
  double total = 0;
  for (const auto& l : lights_) {
    power.push_back(l->power(sphere_).average());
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

void Lights::addVolumeLight(std::unique_ptr<Light> l) {
  volumeIndex_ = int(lights_.size());
  descs_.push_back(LightDesc{});
  lights_.push_back(std::move(l));
}

int Lights::select(double u) const {
  int li = 0;
  while (li + 1 < int(cdf_.size()) && u >= cdf_[li]) ++li;
  return li;
}

bool Lights::sample(const Vec3& p, double uSelect, double u1, double u2, LightSample* s) const {
  if (prob_.empty()) return false;
  const int li = select(uSelect);
  const double sel = prob_[li];
  if (sel <= 0 || !sampleLight(li, p, u1, u2, s)) return false;
  s->pdf *= sel;
  return true;
}

bool Lights::sampleLight(int li, const Vec3& p, double u1, double u2, LightSample* s) const {
  s->light = li;
  return lights_[size_t(li)]->sampleLi(p, u1, u2, s);
}

double Lights::unoccludedProxy(const Vec3& x) const {
  double e = 0;
  for (size_t i = 0; i < prob_.size(); ++i) e += lights_[i]->unoccludedProxy(x);
  return e;
}

RGB Lights::totalPower() const {
  RGB p(0.0);
  for (size_t i = 0; i < prob_.size(); ++i) p += lights_[i]->power(sphere_);
  return p;
}

bool Lights::emitPhoton(double uSel, double u1, double u2, double u3, double u4, PhotonRay* out) const {
  if (prob_.empty()) return false;
  const int li = select(uSel);
  const double sel = prob_[li];
  if (sel <= 0) return false;
  out->light = li;
  return lights_[size_t(li)]->emit(u1, u2, u3, u4, sphere_, sel, out);
}

bool Lights::emitTowards(const std::vector<BoundingSphere>& targets, RNG& rng, PhotonRay* out) const {
  if (prob_.empty()) return false;
  const int li = select(rng.uniform());
  const double sel = prob_[li];
  if (sel <= 0) return false;
  out->light = li;
  return lights_[size_t(li)]->emitTowards(targets, sphere_, sel, rng, out);
}

double Lights::quadPdf(int li, const Vec3& p, const Vec3& q) const { return prob_[li] * quadSolidAnglePdf(li, p, q); }

double Lights::environmentPdf() const { return envIndex_ >= 0 ? prob_[envIndex_] * uniformSpherePdf() : 0.0; }

}  // namespace murk
