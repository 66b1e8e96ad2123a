// Surface irradiance cache (Christensen 1999, "Faster photon map global
// illumination"): the irradiance estimate of a surface photon map is
// precomputed at about one photon in `stride` (a random thinning, marked by
// a hash of the photon), from the other photons only, each point keeping the
// normal of the side its photon arrived on, and a lookup interpolates the
// points near x that face the viewer's side. A k = 64 photon gather per
// camera ray becomes a lookup of a few points (in the Cornell smoke that
// gather was 38% of the camera pass).
//
// Interpolation weights are (1 - d^2 / a^2), a = kSupport r with r the exact
// gather's radius (from the points' spacing, not their photons), so a point entering or leaving
// the set has weight 0 and the result is continuous (Christensen used the
// single nearest point, whose Voronoi cells show when the map is viewed
// directly, as murk does without final gathering). The points' own kernels
// are narrower than the exact gather's (rho^2 = kShrink r^2) by what the
// interpolation smooths, so the two have the same leading-order bias
// (irradiance_cache.cpp, eval).
#pragma once

#include <cstddef>
#include <functional>

#include "core/math.h"
#include "photons/photon_map.h"

namespace murk {

class SurfaceIrradianceCache {
 public:
  // k photons within maxRadius per precomputed estimate, (k-1)/k when the
  // k-th sets the radius (as PhotonIntegrator::surfaceEstimate), from the
  // photons that are not points, times stride / (stride - 1). stride >= 2.
  void build(const PhotonMap& map, int k, double maxRadius, int stride = 4);
  // Progressive passes after the first (photons/progressive.h): each point's
  // estimate gathers every photon within the pass's radius r_i(q) (no
  // boundary factor) at sqrt(kShrink) r_i(q), and a lookup at x interpolates
  // only points q with |x - q| < kSupport r_i(q). The interpolated estimate's
  // support is then under 1.5 r_i, so its bias vanishes with the radius, as
  // the exact gather's does, and its leading term is the exact gather's. Called from worker
  // threads: radius(q) > 0.
  void build(const PhotonMap& map, const std::function<double(const Vec3&)>& radius, double maxRadius, int stride = 4);

  bool empty() const { return points_.empty(); }
  size_t points() const { return points_.size(); }
  size_t memoryBytes() const { return points_.memoryBytes() + rest_.memoryBytes(); }

  // Irradiance (W/m^2) arriving at x on the side the unit normal n faces.
  // False when no precomputed point within the gather radius faces that
  // way; the caller then gathers exactly with gatherRest. Thread-safe.
  bool eval(const Vec3& x, const Vec3& n, RGB* E) const;
  // The exact gather's irradiance at x (photons arriving on the side
  // dot(d, ng) * side < 0) over the photons that are not points, times
  // stride / (stride - 1): k (stride - 1) / stride nearest (fixedRadius = 0)
  // or all within fixedRadius > 0. *found: the photons gathered.
  RGB gatherRest(const Vec3& x, const Vec3& ng, double side, double fixedRadius, size_t* found) const;

  // The interpolation's support as a fraction of r(q), the points' kernel
  // area as a fraction of the exact gather's (1 - (2/3) kSupport^2), and the
  // normal agreement a point needs (cos 25 degrees).
  static constexpr double kSupport = 0.6;
  static constexpr double kShrink = 1 - 2.0 / 3.0 * kSupport * kSupport;
  static constexpr double kMinCos = 0.9;

  // Whether photon p is a cache point: probability 1 / stride, from a hash
  // of its position and direction bits (independent of the other photons).
  static bool isPoint(const Photon& p, int stride);

 private:
  void buildImpl(const PhotonMap& map, int k, const std::function<double(const Vec3&)>* radius, double maxRadius,
                 int stride);
  PhotonMap points_;  // p: position, power: irradiance E, dir: oriented normal, sigma: the exact gather's r(q)
  PhotonMap rest_;    // the photons that are not points (their estimates and the fallback gather)
  double thin_ = 1;   // stride / (stride - 1)
  int kRest_ = 1;     // k-NN: k (stride - 1) / stride
  double radius_ = 0;
  bool fixed_ = false;    // r(q) = r_i(q), stored per point; else k-NN
  int lookupPoints_ = 1;  // k-NN: k / stride, the points k photons span
};

}  // namespace murk
