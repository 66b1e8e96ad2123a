#include "photons/irradiance_cache.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "photons/kernel.h"

namespace murk {

void SurfaceIrradianceCache::build(const PhotonMap& map, int k, double maxRadius, int stride) {
  buildImpl(map, k, nullptr, maxRadius, stride);
}

void SurfaceIrradianceCache::build(const PhotonMap& map, const std::function<double(const Vec3&)>& radius,
                                   double maxRadius, int stride) {
  buildImpl(map, 1, &radius, maxRadius, stride);
}

void SurfaceIrradianceCache::buildImpl(const PhotonMap& map, int k, const std::function<double(const Vec3&)>* radius,
                                       double maxRadius, int stride) {
  if (stride < 1) fail("SurfaceIrradianceCache: the stride must be at least 1, got ", stride);
  points_ = PhotonMap();
  radius_ = maxRadius;
  fixed_ = radius != nullptr;
  if (map.empty() || k < 1 || !(maxRadius > 0)) return;
  // Map order is cell order, so every stride-th photon samples the surfaces
  // in proportion to photon density (as Christensen's every fourth photon).
  const size_t n = (map.size() + size_t(stride) - 1) / size_t(stride);
  std::vector<Photon> pts(n);
  tbb::parallel_for(size_t(0), n, [&](size_t j) {
    thread_local Neighbors nb;
    const Photon& src = map[j * size_t(stride)];
    Vec3 nrm = src.surfaceNormal();
    if (dot(src.direction(), nrm) > 0) nrm = -nrm;  // the side the photon arrived on
    double rFixed = 0;
    if (radius) {
      rFixed = (*radius)(src.position());
      map.radius(src.position(), rFixed, &nb);
    } else {
      map.knn(src.position(), k, maxRadius, &nb);
    }
    RGB sum(0.0);
    for (size_t i = 0; i < nb.size(); ++i) {
      const Photon& p = map[nb.index[i]];
      if (dot(p.direction(), nrm) < 0) sum += p.flux();
    }
    const double r2 = radius          ? rFixed * rFixed
                      : nb.size() > 0 ? PhotonKernel::knnRadius2(nb.size(), k, double(nb.dist2.back()), maxRadius)
                                      : maxRadius * maxRadius;
    const double scale =
        r2 > 0 ? PhotonKernel::disc(PhotonKernel::boundaryFactor(nb.size(), k, radius != nullptr), r2) : 0.0;
    Photon& q = pts[j];
    for (int c = 0; c < 3; ++c) {
      q.p[c] = src.p[c];
      q.power[c] = float(sum[c] * scale);
      q.dir[c] = float(nrm[c]);
    }
    q.sigma = float(rFixed);
  });
  // Cells sized so a cell holds about kLookup points: the map's cell size
  // scaled by the thinning, clamped to the search radius.
  const double h = std::min(maxRadius, map.cellSize() * std::sqrt(double(stride)));
  points_.build(std::move(pts), h);
}

bool SurfaceIrradianceCache::eval(const Vec3& x, const Vec3& n, RGB* E) const {
  *E = RGB(0.0);
  if (points_.empty()) return false;
  thread_local Neighbors nb;
  points_.knn(x, kLookup, radius_, &nb);
  if (nb.size() == 0) return false;
  const double R2 = (int(nb.size()) >= kLookup ? double(nb.dist2.back()) : radius_ * radius_) * (1 + 1e-6);
  RGB sum(0.0);
  double wsum = 0;
  for (size_t i = 0; i < nb.size(); ++i) {
    const Photon& q = points_[nb.index[i]];
    if (dot(q.direction(), n) < kMinCos) continue;
    double w = 1 - double(nb.dist2[i]) / R2;
    if (fixed_) w *= 1 - double(nb.dist2[i]) / sqr(double(q.sigma));  // only within the point's own r_i
    if (!(w > 0)) continue;
    sum += q.flux() * w;
    wsum += w;
  }
  if (!(wsum > 0)) return false;
  *E = sum / wsum;
  return true;
}

}  // namespace murk
