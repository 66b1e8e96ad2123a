// View-direction volume radiance cache: the volume radiance estimate of a
// photon map towards a fixed eye point, evaluated with the true phase
// function on a lattice and interpolated trilinearly.
//
// The estimate at x for the outgoing direction wo (Jensen & Christensen
// 1998, eq. 10),
//   L(x, wo) = sum_p p(w_p . wo) dPhi_p / V(x),
// depends on wo through the phase function, which for HG or Schlick with
// |g| = 0.9 has a lobe ~0.1 rad wide: no low-order basis in wo holds it (two
// SH bands carry only g_1, the two-band cache's known bias; HG needs g^l
// small, l ~ 40 bands at g = 0.9). But camera rays from a pinhole at e see
// x only along wo(x) = (e - x) / |e - x|, a smooth field. So each lattice
// point q stores L(q, wo(q)), summed photon by photon with the phase
// function(s) of the scene, and a camera ray's lookup interpolates it: the
// directional part is exact, and the only approximation is spatial, the
// kernel and the lattice's interpolation (plus the change of wo(q) across a
// cell, h / |e - q| rad). The interpolation is trilinear with a curvature
// term from the points' second differences, exact for quadratic fields, so
// inside the medium its bias is of higher order in h and the kernel's
// (r^2/10) d2L/dx^2 is the estimate's leading bias, as with exact gathers
// (where kernels cross the medium's boundary the term is left out and the
// lookup is trilinear).
//
// Consistency (progressive passes, photons/progressive.h): the cache is
// rebuilt every pass from that pass's photons with that pass's kernel radius
// r_i(q), and the spacing h_i shrinks with r_i (h_i / r_i constant). The
// interpolated estimate is then a kernel estimate of support ~ r_i + h_i,
// whose bias is O((r_i + h_i)^2) and vanishes as r_i does (Knaus & Zwicker
// 2011's conditions hold for any kernel of shrinking support). Near the eye
// (|e - q| < kEyeCells h) and where the kernel is under a third of the
// spacing, the lattice cannot hold the estimate: eval returns false and the
// caller gathers exactly.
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

class ViewRadianceCache {
 public:
  ViewRadianceCache();
  ~ViewRadianceCache();
  ViewRadianceCache(ViewRadianceCache&&) noexcept;
  ViewRadianceCache& operator=(ViewRadianceCache&&) noexcept;

  // The kernel's support in the ball (x, r) given the weight caps' floor
  // (as VolumeRadianceCache::SupportFn); null = the whole ball.
  using SupportFn = std::function<KernelSupport(const Vec3& x, double r, double floor)>;
  // The pass's fixed kernel radius r_i(x) > 0 (progressive passes after the
  // first); null = k-NN (k photons within maxRadius, (k-1)/k boundary
  // factor), as the first pass gathers. Both called from worker threads.
  using RadiusFn = std::function<double(const Vec3& x)>;

  struct Settings {
    Vec3 eye;            // the camera's pinhole
    double spacing = 0;  // h > 0
    int k = 64;
    double maxRadius = 0;
    std::vector<const PhaseFunction*> phases;  // the scene's phase functions (media order)
  };
  void build(const PhotonMap& map, const Settings& s, const RadiusFn& fixedRadius, const SupportFn& support);

  bool empty() const { return points_ == 0; }
  size_t points() const { return points_; }
  double spacing() const { return h_; }
  size_t memoryBytes() const;

  // L(x, wo) / (sigma_s-free) for the phase function ph (one of
  // Settings::phases, matched by address or by type and g), false (the
  // caller gathers exactly) unless wo points at the eye within ~5e-5 rad,
  // or next to a lattice point that cannot represent the estimate.
  // Thread-safe.
  bool eval(const Vec3& x, const Vec3& wo, const PhaseFunction& ph, RGB* out) const;

  // Lattice cells within which the eye makes wo(q) turn too fast. Farther
  // out, wo(q) is smooth and nearly linear across a cell, which trilinear
  // interpolation reproduces: the error is second order in h / |e - q|.
  static constexpr double kEyeCells = 8;
  // Distinct phase functions one cache holds (the rest gather exactly).
  static constexpr int kMaxPhases = 4;

 private:
  int slot(const PhaseFunction& ph) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  size_t points_ = 0;
  double h_ = 1;
  Vec3 eye_;
  int slots_ = 0;
  std::vector<PhaseFunction> phases_;
  std::vector<const PhaseFunction*> phasePtrs_;
  std::vector<int> ptrSlots_;  // slot of phasePtrs_[i], -1 = not held
};

}  // namespace murk
