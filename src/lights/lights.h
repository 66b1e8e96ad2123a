// The scene's lights (light.h, one class per type) as one collection: the
// power-proportional choice that photon emission uses, and the lookups
// integrators make by light index (a quad light hit, the environment).
#pragma once

#include <memory>
#include <vector>

#include "core/math.h"
#include "lights/light.h"
#include "scene/scene_desc.h"

namespace murk {

class Lights {
 public:
  // bounds: the finite region that matters (surfaces, media, camera), used
  // for the power of directional and environment lights.
  Lights(const std::vector<LightDesc>& lights, const BBox& bounds);

  bool empty() const { return lights_.empty(); }
  size_t size() const { return lights_.size(); }  // with the volume lights
  // Appends a light spread through a volume (Light::isVolume; the emissive
  // media, world/medium_light.h) after the described lights. Next-event
  // estimation selects it like any other light (LightSampler); the
  // power-proportional photon choice (select, emitPhoton, emitTowards,
  // selectionProbability, totalPower, unoccludedProxy) covers the described
  // lights only.
  void addVolumeLight(std::unique_ptr<Light> l);
  // The volume light's index (-1 without one).
  int volumeLightIndex() const { return volumeIndex_; }
  // The described lights (photon emission's choice); the volume light follows them.
  size_t describedLights() const { return prob_.size(); }
  const Light& light(size_t i) const { return *lights_[i]; }
  // The description light i was built from (environment lights merged).
  const LightDesc& desc(size_t i) const { return descs_[i]; }

  bool sample(const Vec3& p, double uSelect, double u1, double u2, LightSample* s) const;
  // The same for light li alone: pdf without the selection probability.
  bool sampleLight(int li, const Vec3& p, double u1, double u2, LightSample* s) const;

  // Radiance seen along a ray that hits quad light li, travelling d.
  RGB quadEmission(int li, const Vec3& d) const { return lights_[size_t(li)]->Le(d); }
  // pdf (solid angle, with selection) that sample() picks the point q of
  // quad light li from p.
  double quadPdf(int li, const Vec3& p, const Vec3& q) const;
  // The same without the selection probability (the light's own solid-angle pdf).
  double quadSolidAnglePdf(int li, const Vec3& p, const Vec3& q) const {
    return lights_[size_t(li)]->pdfLi(p, normalize(q - p), q);
  }

  bool hasEnvironment() const { return envIndex_ >= 0; }
  int environmentIndex() const { return envIndex_; }  // -1 without one
  RGB environmentRadiance() const { return envRadiance_; }
  double environmentPdf() const;  // solid angle, with selection
  double selectionProbability(int li) const { return size_t(li) < prob_.size() ? prob_[size_t(li)] : 0.0; }
  int select(double u) const;  // light index in proportion to power, from u in [0, 1)
  // Scene bounding sphere used for directional and environment power.
  Vec3 sceneCenter() const { return sphere_.center; }
  double sceneRadius() const { return sphere_.radius; }
  const BoundingSphere& sceneSphere() const { return sphere_; }
  // Samples a photon in proportion to the lights' power (Light::emit).
  bool emitPhoton(double uSel, double u1, double u2, double u3, double u4, PhotonRay* out) const;
  // A photon aimed at the targets (Light::emitTowards), the light chosen by power.
  bool emitTowards(const std::vector<BoundingSphere>& targets, RNG& rng, PhotonRay* out) const;
  // Sum of Light::unoccludedProxy: lets step control see the 1/r^2 falloff
  // near lights without the noise of shadow rays.
  double unoccludedProxy(const Vec3& x) const;
  // Total emitted power, per channel (W), as emitPhoton distributes it.
  RGB totalPower() const;

 private:
  std::vector<LightDesc> descs_;
  std::vector<std::unique_ptr<Light>> lights_;
  std::vector<double> prob_, cdf_;
  int envIndex_ = -1;  // all environment lights merge into this one
  int volumeIndex_ = -1;
  RGB envRadiance_;
  BoundingSphere sphere_{Vec3(0.0), 1};
};

}  // namespace murk
