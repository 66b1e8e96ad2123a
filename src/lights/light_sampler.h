// Light selection for next-event estimation that looks at the shading point.
//
// Light i is chosen at a point x with probability
//   P(i | x) = I_i(x) / sum_j I_j(x),
// where I_i(x) is the importance of pbrt-v4's light bounds (Pharr, Jakob and
// Humphreys, "Physically Based Rendering", 4th ed., section 12.6.3,
// LightBounds::Importance): a bound of the light's unoccluded irradiance at
// x from its bounding sphere, its emission cone and, at surfaces, the
// receiver's cosine. Lights at infinity have a constant importance in the
// same units: the environment pi L at a surface (the cosine-weighted
// hemisphere) and 4 pi L in a medium (the fluence, as a phase function
// weighs every direction); a directional light its irradiance E (times the
// receiver's cosine at a surface). Power-proportional selection
// (Lights::select) made a dim environment's share grow with the scene's
// bounding sphere and starved the other lights wherever they were close.
//
// Every light is evaluated at every point (no BVH over the lights: scenes
// here have a handful). Each light type gives its own importance
// (Light::importance, light.h); a bounded one through a LightBounds (a
// bounding sphere, a scale phi and an emission cone).
#pragma once

#include <vector>

#include "lights/lights.h"

namespace murk {

class LightSampler {
 public:
  explicit LightSampler(const Lights& lights);

  size_t size() const { return lights_.size(); }
  // Unnormalised importance I_i(x) of light li at ctx (>= 0; > 0 wherever
  // the light can light ctx).
  double importance(int li, const LightSampleContext& ctx) const;
  // P(li | ctx). With a single light it is exactly 1 everywhere. phi, when
  // given, holds a factor > 0 per light that multiplies its importance (the
  // path tracer's visibility estimate, integrators/light_visibility.h); it
  // must be the same function of ctx.p when sampling and in the MIS pmf.
  double pmf(const LightSampleContext& ctx, int li, const double* phi = nullptr) const;
  // Picks a light from u in [0, 1) with probability P(i | ctx), written to
  // *pmf; -1 when no light can contribute at ctx.
  int select(const LightSampleContext& ctx, double u, double* pmf, const double* phi = nullptr) const;
  // Next-event estimation: select, then Lights::sampleLight; s->pdf is the
  // light's solid-angle pdf times P(i | ctx) (for delta lights just P).
  bool sample(const LightSampleContext& ctx, double uSelect, double u1, double u2, LightSample* s,
              const double* phi = nullptr) const;

 private:
  const Lights& lights_;
};

}  // namespace murk
