// Surface irradiance cache (Christensen 1999, "Faster photon map global
// illumination"): the irradiance estimate of a surface photon map is
// precomputed at every `stride`-th photon, each point keeping the normal of
// the side its photon arrived on, and a lookup interpolates the nearest
// points that face the viewer's side. A k = 64 photon gather per camera ray
// becomes an 8-point one (in the Cornell smoke that gather was 38% of the
// camera pass).
//
// Interpolation weights are (1 - d^2 / R^2) with R the distance of the last
// point found, so a point entering or leaving the set has weight ~0 and the
// result is continuous (Christensen used the single nearest point, whose
// Voronoi cells show when the map is viewed directly, as murk does without
// final gathering).
#pragma once

#include <cstddef>
#include <functional>

#include "core/math.h"
#include "photons/photon_map.h"

namespace murk {

class SurfaceIrradianceCache {
 public:
  // k photons within maxRadius per precomputed estimate, (k-1)/k when the
  // k-th sets the radius (as PhotonIntegrator::surfaceEstimate).
  void build(const PhotonMap& map, int k, double maxRadius, int stride = 4);
  // Progressive passes after the first (photons/progressive.h): each point's
  // estimate gathers every photon within the pass's radius r_i(q) (no
  // boundary factor), and a lookup at x interpolates only points q with
  // |x - q| < r_i(q), weighted by (1 - d^2/R^2)(1 - d^2/r_i(q)^2). The
  // interpolated estimate's support is then under 2 r_i, so its bias
  // vanishes with the radius, as the exact gather's does. Called from worker
  // threads: radius(q) > 0.
  void build(const PhotonMap& map, const std::function<double(const Vec3&)>& radius, double maxRadius, int stride = 4);

  bool empty() const { return points_.empty(); }
  size_t points() const { return points_.size(); }
  size_t memoryBytes() const { return points_.memoryBytes(); }

  // Irradiance (W/m^2) arriving at x on the side the unit normal n faces.
  // False when no precomputed point within the gather radius faces that
  // way; the caller then gathers exactly. Thread-safe.
  bool eval(const Vec3& x, const Vec3& n, RGB* E) const;

  // Points per lookup and the normal agreement they need (cos 25 degrees).
  static constexpr int kLookup = 8;
  static constexpr double kMinCos = 0.9;

 private:
  void buildImpl(const PhotonMap& map, int k, const std::function<double(const Vec3&)>* radius, double maxRadius,
                 int stride);
  PhotonMap points_;  // p: position, power: irradiance E, dir: oriented normal, sigma: r_i(q) (fixed radii)
  double radius_ = 0;
  bool fixed_ = false;
};

}  // namespace murk
