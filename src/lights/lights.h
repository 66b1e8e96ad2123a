// The scene's lights for next-event estimation and emission lookups. Lights
// are chosen in proportion to an estimate of their power.
#pragma once

#include <vector>

#include "core/math.h"
#include "scene/scene_desc.h"

namespace murk {

struct LightSample {
  Vec3 wi;              // unit direction from the shading point to the light
  double dist = kInfinity;
  RGB Li;               // incident radiance (or irradiance for delta lights)
  double pdf = 0;       // solid-angle pdf times the selection probability;
                        // for delta lights just the selection probability
  bool isDelta = false;
  int light = -1;
};

// A photon leaving a light: flux is the light's power divided by its
// selection probability (divide by the number emitted to get per-photon flux).
struct PhotonRay {
  Ray ray;
  RGB flux;
  int light = -1;
};

class Lights {
 public:
  // bounds: the finite region that matters (surfaces, media, camera), used
  // for the power of directional and environment lights.
  Lights(const std::vector<LightDesc>& lights, const BBox& bounds);

  bool empty() const { return lights_.empty(); }
  size_t size() const { return lights_.size(); }
  const LightDesc& desc(size_t i) const { return lights_[i]; }

  bool sample(const Vec3& p, double uSelect, double u1, double u2, LightSample* s) const;
  // The same for light li alone: pdf without the selection probability.
  bool sampleLight(int li, const Vec3& p, double u1, double u2, LightSample* s) const;

  // Radiance seen along a ray that hits quad light li at q, travelling d.
  RGB quadEmission(int li, const Vec3& d) const;
  // pdf (solid angle, with selection) that sample() picks the point q of
  // quad light li from p.
  double quadPdf(int li, const Vec3& p, const Vec3& q) const;
  // The same without the selection probability (the light's own solid-angle pdf).
  double quadSolidAnglePdf(int li, const Vec3& p, const Vec3& q) const;

  bool hasEnvironment() const { return envIndex_ >= 0; }
  int environmentIndex() const { return envIndex_; }  // -1 without one
  RGB environmentRadiance() const { return envRadiance_; }
  double environmentPdf() const;  // solid angle, with selection
  double selectionProbability(int li) const { return prob_[li]; }
  int select(double u) const;  // light index in proportion to power, from u in [0, 1)
  // Scene bounding sphere used for directional and environment power.
  Vec3 sceneCenter() const { return center_; }
  double sceneRadius() const { return radius_; }
  // Samples a photon in proportion to the lights' power (point: uniform
  // directions; quad: uniform area, cosine directions; directional and
  // environment: a disk covering the scene's bounding sphere).
  bool emitPhoton(double uSel, double u1, double u2, double u3, double u4, PhotonRay* out) const;
  // A smooth, deterministic stand-in for the light arriving at x, ignoring
  // visibility (quad lights as points at their centre): lets step control
  // see the 1/r^2 falloff near lights without the noise of shadow rays.
  double unoccludedProxy(const Vec3& x) const;
  // Total emitted power, per channel (W), as emitPhoton distributes it.
  RGB totalPower() const;


 private:
  std::vector<LightDesc> lights_;
  std::vector<double> prob_, cdf_;
  int envIndex_ = -1;  // all environment lights merge into this one
  RGB envRadiance_;
  Vec3 center_;
  double radius_ = 1;
};

}  // namespace murk
