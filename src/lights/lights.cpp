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

namespace {

// prob[i] = P_i / sum P over the lights i < n that `include` takes (uniform
// over them if they carry no power; 0 for the others), P_i the average over
// channels of Light::power; cdf the running sum, exactly 1 from the last
// included light on. Empty when no light is included.
template <typename Include>
void powerDistribution(const std::vector<std::unique_ptr<Light>>& lights, size_t n, const BoundingSphere& sphere,
                       Include include, std::vector<double>* prob, std::vector<double>* cdf) {
  prob->clear();
  cdf->clear();
  std::vector<double> power;
  double total = 0;
  size_t count = 0, last = 0;
  for (size_t i = 0; i < n; ++i) {
    const bool in = include(*lights[i]);
    power.push_back(in ? lights[i]->power(sphere).average() : 0.0);
    total += power.back();
    if (in) ++count, last = i;
  }
  if (count == 0) return;
  double acc = 0;
  for (size_t i = 0; i < n; ++i) {
    const bool in = include(*lights[i]);
    prob->push_back(!in ? 0.0 : total > 0 ? power[i] / total : 1.0 / double(count));
    acc += prob->back();
    cdf->push_back(i >= last ? 1.0 : acc);
  }
}

// The index whose cdf interval holds u in [0, 1).
int selectFrom(const std::vector<double>& cdf, double u) {
  int li = 0;
  while (li + 1 < int(cdf.size()) && u >= cdf[size_t(li)]) ++li;
  return li;
}

}  // namespace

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
  powerDistribution(
      lights_, lights_.size(), sphere_, [](const Light&) { return true; }, &prob_, &cdf_);
  buildEmission();
}

void Lights::buildEmission() {
  powerDistribution(
      lights_, lights_.size(), sphere_, [](const Light&) { return true; }, &emitProb_, &emitCdf_);
  Distribution& all = aim_[int(Aimed::kAllLights)];
  Distribution& outside = aim_[int(Aimed::kLightsOutsideMedia)];
  powerDistribution(
      lights_, lights_.size(), sphere_, [](const Light& l) { return l.canAim(); }, &all.prob, &all.cdf);
  powerDistribution(
      lights_, lights_.size(), sphere_, [](const Light& l) { return l.canAim() && !l.isVolume(); }, &outside.prob,
      &outside.cdf);
}

void Lights::addVolumeLight(std::unique_ptr<Light> l) {
  volumeIndex_ = int(lights_.size());
  descs_.push_back(LightDesc{});
  lights_.push_back(std::move(l));
  buildEmission();
}

int Lights::select(double u) const { return selectFrom(cdf_, u); }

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
  for (const auto& l : lights_) p += l->power(sphere_);
  return p;
}

bool Lights::emitPhoton(double uSel, double u1, double u2, double u3, double u4, RNG& rng, MediaContext& ctx,
                        PhotonRay* out) const {
  if (emitCdf_.empty()) return false;
  const int li = selectFrom(emitCdf_, uSel);
  const double sel = emitProb_[size_t(li)];
  if (sel <= 0) return false;
  out->light = li;
  return lights_[size_t(li)]->emit(u1, u2, u3, u4, rng, ctx, sphere_, sel, out);
}

bool Lights::emitTowards(const std::vector<BoundingSphere>& targets, Aimed set, RNG& rng, MediaContext& ctx,
                         PhotonRay* out) const {
  const Distribution& d = aim_[int(set)];
  if (d.cdf.empty()) return false;
  const int li = selectFrom(d.cdf, rng.uniform());
  const double sel = d.prob[size_t(li)];
  if (sel <= 0 || !lights_[size_t(li)]->canAim()) return false;
  out->light = li;
  return lights_[size_t(li)]->emitTowards(targets, sphere_, sel, rng, ctx, out);
}

double Lights::quadPdf(int li, const Vec3& p, const Vec3& q) const { return prob_[li] * quadSolidAnglePdf(li, p, q); }

double Lights::environmentPdf() const { return envIndex_ >= 0 ? prob_[envIndex_] * uniformSpherePdf() : 0.0; }

}  // namespace murk
