#include "photons/irradiance_cache.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "photons/kernel.h"

namespace murk {

void SurfaceIrradianceCache::build(const PhotonMap& map, int k, double maxRadius, int stride) {
  buildImpl(map, k, nullptr, maxRadius, stride);
}

void SurfaceIrradianceCache::build(const PhotonMap& map, const std::function<double(const Vec3&)>& radius,
                                   double maxRadius, int stride) {
  buildImpl(map, 1, &radius, maxRadius, stride);
}

// Cache points and the photons their estimates gather are two independent
// thinnings of the map: a photon is a point with probability 1/stride,
// decided by a hash of its own position and direction (a mark of the photon
// alone, independent of the others), and the points' estimates gather the
// rest only, scaled by stride / (stride - 1). Independent marking splits a
// Poisson process into two independent Poisson processes of intensities
// lambda / stride and lambda (stride - 1) / stride, so given the points the
// estimating photons are the same process as without them: each point's
// estimate, and a lookup's weighted mean of them (weights from the points'
// positions alone), has the exact gather's expectation. Estimating from the
// photons the points are taken from read high by its own photon (1 / (k - 2)
// with k-NN, 1 / N with a fixed radius holding N photons, so it grew as
// progressive passes shrank the radius) and low by the points' deficit around
// a lookup (-3..-4%; tests/test_irradiance_cache_bias.cpp has both).
bool SurfaceIrradianceCache::isPoint(const Photon& p, int stride) {
  uint32_t bits[6];
  std::memcpy(bits, p.p, sizeof p.p);
  std::memcpy(bits + 3, p.dir, sizeof p.dir);
  uint64_t h = 0x69727261646361ULL;  // "irradca"
  for (uint32_t b : bits) h = hashValues(h, b);
  return h % uint64_t(stride) == 0;
}

void SurfaceIrradianceCache::buildImpl(const PhotonMap& map, int k, const std::function<double(const Vec3&)>* radius,
                                       double maxRadius, int stride) {
  if (stride < 2) fail("SurfaceIrradianceCache: the stride must be at least 2, got ", stride);
  points_ = PhotonMap();
  rest_ = PhotonMap();
  radius_ = maxRadius;
  fixed_ = radius != nullptr;
  lookupPoints_ = std::max(1, int(std::lround(double(k) / stride)));
  if (map.empty() || k < 1 || !(maxRadius > 0)) return;
  std::vector<Photon> pts, rest;
  pts.reserve(map.size() / size_t(stride) + 16);
  rest.reserve(map.size());
  for (const Photon& p : map.photons()) (isPoint(p, stride) ? pts : rest).push_back(p);  // map order: deterministic
  if (pts.empty() || rest.empty()) return;
  // The estimating photons fill cells as the map did, at (stride - 1) / stride of its density.
  const double thin = double(stride) / double(stride - 1);
  rest_ = PhotonMap();
  thin_ = thin;
  PhotonMap& others = rest_;
  // k-NN: the k (stride - 1) / stride nearest of the rest span the disc that
  // k photons of the whole map would (the exact gather's kernel, radius r);
  // a point's own kernel takes kShrink of them (radius rho, rho^2 = kShrink
  // r^2), so that with the lookup's interpolation it smooths as the exact
  // gather does (eval below).
  const int kRest = std::max(2, int(std::lround(k / thin)));
  kRest_ = kRest;
  const int kPoint = std::max(2, int(std::lround(kRest * kShrink)));
  const double shrink = double(kPoint) / double(kRest);  // rho^2 / r^2 as taken
  others.build(std::move(rest), map.cellSize() * std::sqrt(thin));
  tbb::parallel_for(size_t(0), pts.size(), [&](size_t j) {
    thread_local Neighbors nb;
    Photon& q = pts[j];
    const Vec3 x = q.position();
    Vec3 nrm = q.surfaceNormal();
    if (dot(q.direction(), nrm) > 0) nrm = -nrm;  // the side the photon arrived on
    double r2 = 0, nominal = 0;                   // the point's kernel radius^2 and the exact gather's radius r(q)
    if (radius) {
      nominal = (*radius)(x);
      r2 = kShrink * nominal * nominal;
      others.radius(x, std::sqrt(r2), &nb);
    } else {
      others.knn(x, kPoint, maxRadius, &nb);
      r2 = nb.size() > 0 ? PhotonKernel::knnRadius2(nb.size(), kPoint, double(nb.dist2.back()), maxRadius)
                         : maxRadius * maxRadius;
      nominal = std::min(maxRadius, std::sqrt(r2 / shrink));
    }
    RGB sum(0.0);
    for (size_t i = 0; i < nb.size(); ++i) {
      const Photon& p = others[nb.index[i]];
      if (dot(p.direction(), nrm) < 0) sum += p.flux();
    }
    const double scale =
        r2 > 0 ? PhotonKernel::disc(thin * PhotonKernel::boundaryFactor(nb.size(), kPoint, radius != nullptr), r2)
               : 0.0;
    for (int c = 0; c < 3; ++c) {
      q.power[c] = float(sum[c] * scale);
      q.dir[c] = float(nrm[c]);
    }
    q.sigma = float(nominal);
  });
  // Cells sized so a cell holds as many points as the map's did photons: the
  // map's cell size scaled by the thinning, clamped to the search radius.
  const double h = std::min(maxRadius, map.cellSize() * std::sqrt(double(stride)));
  points_.build(std::move(pts), h);
}

// A lookup at x is the weighted mean of the points q within a of x,
// w = 1 - |x - q|^2 / a^2 (continuous: a point enters with weight 0), a =
// kSupport r, r the exact gather's radius: with fixed radii r(q) = r_i(q),
// known before any photon; with k-NN the distance from x to its (k /
// stride)-th nearest point, where k photons of the map would reach. Neither
// depends on the photons the points' estimates gather (taking a from a
// point's own k-NN radius made points with few photons, low estimates, cover
// more lookups: -17% at k = 8 on the uniform plane). The lookup's
// expectation is the points' estimate smoothed once more, by the density w of
// the displacement x - q, whose second moment per axis is a^2 / 6
// (int_0^a (1 - s^2/a^2) s^3 ds / int_0^a (1 - s^2/a^2) s ds = a^2 / 3,
// halved per axis); the points' disc of radius rho adds rho^2 / 4, the exact
// gather's disc of radius r has r^2 / 4. Second moments add under
// convolution, and a symmetric kernel's leading bias is half its second
// moment times the Laplacian, so rho^2 = r^2 - (2/3) a^2 = kShrink r^2 gives
// the cache the exact gather's leading bias (sharper points, then the
// interpolation's smoothing): its difference from exact gathers is of higher
// order in r and vanishes with it. The 8 nearest points (R ~ 0.7 r) at the
// full radius smoothed 33% more than the exact gather.
bool SurfaceIrradianceCache::eval(const Vec3& x, const Vec3& n, RGB* E) const {
  *E = RGB(0.0);
  if (points_.empty()) return false;
  thread_local Neighbors nb;
  double A = 0;  // the search radius: every point with w > 0 lies within it
  if (fixed_) {
    // The nearest point's r sets it; a point whose a(q) reaches beyond (r(q)
    // over 1.5 times the nearest's) is cut there, with weight 0 at the edge.
    points_.knn(x, 1, radius_, &nb);
    if (nb.size() == 0) return false;
    A = std::min(radius_, 1.5 * kSupport * double(points_[nb.index[0]].sigma));
    if (!(A > 0) || double(nb.dist2[0]) >= A * A) return false;
    points_.radius(x, A, &nb);
  } else {
    points_.knn(x, lookupPoints_, radius_, &nb);
    if (nb.size() == 0) return false;
    A = kSupport * (int(nb.size()) >= lookupPoints_ ? std::sqrt(double(nb.dist2.back())) : radius_);
  }
  RGB sum(0.0);
  double wsum = 0;
  for (size_t i = 0; i < nb.size(); ++i) {
    const Photon& q = points_[nb.index[i]];
    if (dot(q.direction(), n) < kMinCos) continue;
    const double a = fixed_ ? std::min(A, kSupport * double(q.sigma)) : A;
    const double w = 1 - double(nb.dist2[i]) / (a * a);
    if (!(w > 0)) continue;
    sum += q.flux() * w;
    wsum += w;
  }
  if (!(wsum > 0)) return false;
  *E = sum / wsum;
  return true;
}

// Where no point answers, the caller's exact gather must not see the points'
// photons either: whether a point lies near x depends on the points alone,
// and a gather over the whole map where none does reads low (its disc holds
// no point photon within kSupport r, one of every stride photons missing
// near x; -0.2..-1.3% in ViewCache.SurfaceIrradianceCacheAgreesOverPasses,
// where most lookups fell back). Over the other photons it is independent of
// the points, so the cache's answer and the fallback are both unbiased.
RGB SurfaceIrradianceCache::gatherRest(const Vec3& x, const Vec3& ng, double side, double fixedRadius,
                                       size_t* found) const {
  thread_local Neighbors nb;
  *found = 0;
  if (rest_.empty()) return RGB(0.0);
  double r2 = 0;
  if (fixedRadius > 0) {
    rest_.radius(x, fixedRadius, &nb);
    r2 = fixedRadius * fixedRadius;
  } else {
    rest_.knn(x, kRest_, radius_, &nb);
    if (nb.size() == 0) return RGB(0.0);
    r2 = PhotonKernel::knnRadius2(nb.size(), kRest_, double(nb.dist2.back()), radius_);
  }
  *found = nb.size();
  if (nb.size() == 0 || !(r2 > 0)) return RGB(0.0);
  RGB sum(0.0);
  for (size_t i = 0; i < nb.size(); ++i) {
    const Photon& p = rest_[nb.index[i]];
    if (dot(p.direction(), ng) * side < 0) sum += p.flux();  // arrived on the viewer's side
  }
  return sum * PhotonKernel::disc(thin_ * PhotonKernel::boundaryFactor(nb.size(), kRest_, fixedRadius > 0), r2);
}

}  // namespace murk
