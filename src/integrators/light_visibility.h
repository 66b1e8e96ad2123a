// Occlusion-aware light selection for the path tracer's next-event
// estimation (issue 12 item 4).
//
// LightSampler picks light i at x by its unoccluded importance I_i(x) (pbrt-v4
// light bounds). Inside a medium that shadows itself, the light that is
// brightest unoccluded is often the one the medium hides (a smoke's underside
// under a quad light), so NEE spends its samples where they carry nothing.
// This keeps a sparse lattice of visibility estimates over the media's
// bounds: at lattice point q, for each light i,
//   T_i(q) = sum_k c_k T_k / sum_k c_k,   c_k = lum(L_k) / pdf_k,
// the transmittance (media and surfaces) of M light samples from q weighted
// by their unoccluded contribution. Selection then uses
//   I_i(x) * phi_i(x),   phi_i(x) = delta + (1 - delta) * T_i~(x),
// with T_i~ the trilinear interpolation of the lattice values. phi is a
// deterministic function of x (the lattice point's values depend only on
// the point: a stream of its own, a fresh media context at the shutter's
// midpoint), used identically when sampling and in the MIS pmf, and
// phi >= delta > 0 wherever I_i > 0, so the estimator stays unbiased; only
// the variance changes. Lattice points are filled lazily, so memory follows
// the regions paths reach, never the whole bounding box.
#pragma once

#include <memory>

#include "core/math.h"

namespace murk {

struct Scene;

class LightVisibility {
 public:
  static constexpr int kMaxLights = 8;   // more lights: no hint (phi = 1)
  static constexpr int kSamples = 4;     // M light samples per lattice point and light
  static constexpr double kDelta = 0.1;  // defensive floor of phi

  explicit LightVisibility(const Scene& scene);
  ~LightVisibility();
  LightVisibility(const LightVisibility&) = delete;
  LightVisibility& operator=(const LightVisibility&) = delete;

  // Active for scenes with media and 2..kMaxLights lights; otherwise
  // factors() returns nullptr and selection is unchanged (bit-identical).
  bool active() const { return impl_ != nullptr; }
  // phi_i(x) for every light into phi[0..lights), or nullptr when inactive
  // (x outside the lattice's domain also gives phi = 1).
  const double* factors(const Vec3& x, double* phi) const;
  // Lattice points filled so far (statistics, tests).
  size_t points() const;
  double spacing() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace murk
