// The scene's lights (light.h, one class per type) as one collection: the
// power-proportional choices that photon emission uses, and the lookups
// integrators make by light index (a quad light hit, the environment).
#pragma once

#include <array>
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
  // estimation selects it like any other light (LightSampler) and photon
  // emission by its power like any other light (emitPhoton,
  // emissionProbability, totalPower); the power choice of point-sampled
  // lights (select, sample, selectionProbability: the photon integrator's
  // direct estimate) and unoccludedProxy cover the described lights only.
  void addVolumeLight(std::unique_ptr<Light> l);
  // The volume light's index (-1 without one).
  int volumeLightIndex() const { return volumeIndex_; }
  // The described lights (select's choice); the volume light follows them.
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
  // The power choice among the described lights (point-sampled: the photon
  // integrator's direct estimate).
  double selectionProbability(int li) const { return size_t(li) < prob_.size() ? prob_[size_t(li)] : 0.0; }
  int select(double u) const;  // described light index in proportion to power, from u in [0, 1)
  // Scene bounding sphere used for directional and environment power.
  Vec3 sceneCenter() const { return sphere_.center; }
  double sceneRadius() const { return sphere_.radius; }
  const BoundingSphere& sceneSphere() const { return sphere_; }
  // Photon emission's choice: every light, the volume light too, in
  // proportion to Light::power (the average over channels); without a
  // volume light the same as selectionProbability.
  double emissionProbability(int li) const { return size_t(li) < emitProb_.size() ? emitProb_[size_t(li)] : 0.0; }
  // A photon from light li chosen by emissionProbability from uSel
  // (Light::emit with u1..u4, rng and ctx; out->light = li).
  bool emitPhoton(double uSel, double u1, double u2, double u3, double u4, RNG& rng, MediaContext& ctx,
                  PhotonRay* out) const;
  // Which lights a targeted photon pass aims: at specular shapes every
  // light (the emissive media's volume light too: its light through glass
  // into fog, photons/photon_tracer.cpp); at the media only the lights
  // outside them (a volume light's photons start inside, so aiming would
  // change nothing but their stratum).
  enum class Aimed { kAllLights, kLightsOutsideMedia };
  // Whether any light of the set aims (Light::canAim).
  bool canAim(Aimed set) const { return !aim_[int(set)].cdf.empty(); }
  // A photon aimed at the targets (Light::emitTowards) from one light of
  // the set, chosen in proportion to power among them (aimProbability);
  // false when none aims.
  bool emitTowards(const std::vector<BoundingSphere>& targets, Aimed set, RNG& rng, MediaContext& ctx,
                   PhotonRay* out) const;
  double aimProbability(int li, Aimed set) const {
    const std::vector<double>& p = aim_[int(set)].prob;
    return size_t(li) < p.size() ? p[size_t(li)] : 0.0;
  }
  // Sum of Light::unoccludedProxy: lets step control see the 1/r^2 falloff
  // near lights without the noise of shadow rays.
  double unoccludedProxy(const Vec3& x) const;
  // Total emitted power, per channel (W), as emitPhoton distributes it (the
  // volume light's included).
  RGB totalPower() const;

 private:
  void buildEmission();  // emitProb_ and aim_ over lights_

  std::vector<LightDesc> descs_;
  std::vector<std::unique_ptr<Light>> lights_;
  std::vector<double> prob_, cdf_;          // described lights by power (select)
  std::vector<double> emitProb_, emitCdf_;  // every light by power (emitPhoton)
  struct Distribution {
    std::vector<double> prob, cdf;
  };
  std::array<Distribution, 2> aim_;  // by Aimed: the lights of each set that aim, by power (emitTowards)
  int envIndex_ = -1;                // all environment lights merge into this one
  int volumeIndex_ = -1;
  RGB envRadiance_;
  BoundingSphere sphere_{Vec3(0.0), 1};
};

}  // namespace murk
