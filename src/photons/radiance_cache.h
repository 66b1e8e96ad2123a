// Volume radiance cache: the volume radiance estimate of a photon map,
// evaluated once at the points of a sparse lattice around the photons and
// interpolated trilinearly by the camera pass. A k-NN gather per march step
// (~6 us) becomes 8 tree reads.
//
// Each lattice point keeps the first two spherical-harmonic bands of the
// gathered photon flux, F0 = sum dPhi_p and F1 = sum dPhi_p w_p (over the
// kernel volume). For a phase function with Legendre coefficients g_l, the
// estimate sum_p p(w_p . wo) dPhi_p is (F0 + 3 g_1 F1 . wo) / (4 pi) plus
// bands l >= 2, which the cache drops: exact for isotropic media, and for
// anisotropic ones it keeps the mean-cosine part of multiple-scattered light
// (which is what the map holds when single scattering is explicit).
// Christensen (1999, "Faster photon map global illumination") precomputes
// surface irradiance at photon positions the same way.
//
// A map of beams (the volume caustic map: light that left a specular surface
// and scattered once) is direction-peaked, where two bands are far off (a
// beam seen at 90 degrees through HG g = 0.4 comes out 86% too bright). Such
// a cache evaluates the mixture that has the same first moment, a beam along
// F1/|F1| with weight a = |F1|/F0 plus an isotropic rest:
// F0 (a p(w . wo) + (1 - a) / (4 pi)), exact for one beam and for isotropic
// light.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "core/math.h"
#include "media/phase.h"
#include "photons/kernel_support.h"

namespace murk {

class PhotonMap;
struct Neighbors;

// Volume photons carry flux / sigma_s(x_p), so the density estimate of
// fluence is unbiased but heavy-tailed: a photon that scattered where the
// medium is thin carries a huge weight into every kernel that reaches it (in
// the default cloud the largest weighed 6000x the median, 2% of the map, and
// showed as a bright blob). Within one kernel, photons stored at sigma_s
// under 1/kVolumeWeightRatio of the kernel's median sigma_s weigh as if
// stored there: inside a thin region the median is thin too and nothing
// changes; only across a steep density step does the kernel lose the tail
// (ratio 10 darkened the cloud by 2%, 100 by 0.5%, within seed noise).
constexpr double kVolumeWeightRatio = 100;
// Per found photon, the factor min(1, sigma_p / floor), floor = median sigma /
// ratio (returned in *floor when given; 0 without photons); `scratch` is a
// buffer the caller owns.
void volumeWeightCaps(const PhotonMap& map, const Neighbors& nb, std::vector<float>& scratch, std::vector<float>* caps,
                      double* floor = nullptr);

class VolumeRadianceCache {
 public:
  VolumeRadianceCache();
  ~VolumeRadianceCache();
  VolumeRadianceCache(VolumeRadianceCache&&) noexcept;
  VolumeRadianceCache& operator=(VolumeRadianceCache&&) noexcept;

  // The kernel's support in the ball (x, r) given the weight caps' floor
  // (photons/kernel_support.h); called from worker threads. The estimate
  // weighs each photon by its factor and divides by its measure.
  using SupportFn = std::function<KernelSupport(const Vec3& x, double r, double floor)>;

  // Lattice spacing h; points within two cells of any photon get the k-NN
  // estimate (k photons within maxRadius; (k-1)/k when the k-th sets r).
  void build(const PhotonMap& map, int k, double maxRadius, double h, const SupportFn& support, bool beams = false);
  // A spacing from the map: the median k-NN radius at a deterministic
  // sample of photon positions (the estimate varies on that scale).
  static double suggestSpacing(const PhotonMap& map, int k, double maxRadius);

  bool empty() const { return points_ == 0; }
  size_t points() const { return points_; }
  double spacing() const { return h_; }
  size_t memoryBytes() const;

  // sum_p p(w_p . wo) dPhi_p / V at x for the phase function ph; wo is
  // the direction light leaves in (towards the viewer). False where the
  // lattice cannot represent the estimate: next to a lattice point whose
  // kernel is smaller than half the spacing (the estimate varies faster
  // than the lattice, as near a light inside a medium); the caller then
  // gathers exactly. Thread-safe.
  bool eval(const Vec3& x, const Vec3& wo, const PhaseFunction& ph, RGB* out) const;
  // The k-NN kernel radius at x, interpolated like the estimate (the first
  // pass's r_1(x) for progressive passes); false where eval would be, or
  // where a lattice point is missing. Thread-safe.
  bool evalRadius(const Vec3& x, double* radius) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  size_t points_ = 0;
  double h_ = 1;
  bool beams_ = false;
};

}  // namespace murk
