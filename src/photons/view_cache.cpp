#include "photons/view_cache.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Morphology.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "photons/kernel.h"
#include "photons/lattice.h"
#include "photons/photon_map.h"
#include "photons/radiance_cache.h"

namespace murk {

namespace {
using IndexTree = openvdb::tree::Tree4<int32_t, 5, 4, 3>::Type;  // lattice point -> record, -1 = none

bool samePhase(const PhaseFunction& a, const PhaseFunction& b) { return a.type == b.type && a.g == b.g; }
}  // namespace

struct ViewRadianceCache::Impl {
  IndexTree tree{-1};
  std::vector<float> values;  // per point: slots x RGB, already divided by the kernel volume
  std::vector<float> curv;    // per point: slots x axes x RGB, the second differences (see eval)
  std::vector<uint8_t> fine;  // 1: the lattice cannot represent the estimate here
  std::vector<uint8_t> edge;  // 1: the kernel reaches past the medium (its support < 1)
};

ViewRadianceCache::ViewRadianceCache() = default;
ViewRadianceCache::~ViewRadianceCache() = default;
ViewRadianceCache::ViewRadianceCache(ViewRadianceCache&&) noexcept = default;
ViewRadianceCache& ViewRadianceCache::operator=(ViewRadianceCache&&) noexcept = default;

int ViewRadianceCache::slot(const PhaseFunction& ph) const {
  for (size_t i = 0; i < phasePtrs_.size(); ++i)
    if (phasePtrs_[i] == &ph) return ptrSlots_[i];
  for (int i = 0; i < slots_; ++i)
    if (samePhase(phases_[size_t(i)], ph)) return i;
  return -1;
}

void ViewRadianceCache::build(const PhotonMap& map, const Settings& s, const RadiusFn& fixedRadius,
                              const SupportFn& support) {
  const double h = s.spacing;
  if (!(h > 0) || !std::isfinite(h)) fail("ViewRadianceCache: the spacing must be positive, got ", h);
  impl_ = std::make_unique<Impl>();
  points_ = 0;
  h_ = h;
  eye_ = s.eye;
  // Distinct phase functions, in media order; a pointer maps to its slot.
  phases_.clear();
  phasePtrs_ = s.phases;
  ptrSlots_.clear();
  for (const PhaseFunction* p : s.phases) {
    int found = -1;
    for (size_t i = 0; i < phases_.size(); ++i)
      if (samePhase(phases_[i], *p)) found = int(i);
    if (found < 0 && int(phases_.size()) < kMaxPhases) {
      found = int(phases_.size());
      phases_.push_back(*p);
    }
    ptrSlots_.push_back(found);
  }
  slots_ = int(phases_.size());
  if (map.empty() || slots_ == 0) return;
  // Lattice points around every photon's cell, dilated twice (as VolumeRadianceCache).
  openvdb::BoolTree mask(false);
  {
    openvdb::tree::ValueAccessor<openvdb::BoolTree> acc(mask);
    for (const Photon& p : map.photons())
      acc.setValueOn(
          openvdb::Coord(int(std::floor(p.p[0] / h)), int(std::floor(p.p[1] / h)), int(std::floor(p.p[2] / h))));
  }
  openvdb::tools::dilateActiveValues(mask, 2, openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);
  std::vector<openvdb::Coord> coords;
  coords.reserve(mask.activeVoxelCount());
  for (auto it = mask.cbeginValueOn(); it; ++it) coords.push_back(it.getCoord());  // tree order: deterministic
  if (coords.size() >= size_t(INT32_MAX)) fail("ViewRadianceCache: ", coords.size(), " lattice points is too many");
  {
    openvdb::tree::ValueAccessor<IndexTree> acc(impl_->tree);
    for (size_t i = 0; i < coords.size(); ++i) acc.setValueOn(coords[i], int32_t(i));
  }
  const size_t S = size_t(slots_);
  impl_->values.assign(coords.size() * S * 3, 0.0f);
  impl_->fine.assign(coords.size(), 0);
  impl_->edge.assign(coords.size(), 0);
  tbb::parallel_for(size_t(0), coords.size(), [&](size_t i) {
    thread_local Neighbors nb;
    thread_local std::vector<float> scratch, caps;
    const Vec3 q(coords[i].x() * h, coords[i].y() * h, coords[i].z() * h);
    const Vec3 toEye = s.eye - q;
    const double dist = length(toEye);
    if (!(dist > kEyeCells * h)) {
      impl_->fine[i] = 1;
      return;
    }
    const Vec3 wo = toEye / dist;
    double r2 = 0;
    bool fixed = false;
    if (fixedRadius) {
      const double r = fixedRadius(q);
      map.radius(q, r, &nb);
      r2 = r * r;
      fixed = true;
    } else {
      map.knn(q, s.k, s.maxRadius, &nb);
      if (nb.size() > 0) r2 = PhotonKernel::knnRadius2(nb.size(), s.k, double(nb.dist2.back()), s.maxRadius);
    }
    if (9 * r2 < h * h && nb.size() > 0) {
      impl_->fine[i] = 1;
      return;
    }
    if (nb.size() == 0 || !(r2 > 0)) return;
    double floor = 0;
    volumeWeightCaps(map, nb, scratch, &caps, &floor);
    const KernelSupport sup = support ? support(q, std::sqrt(r2), floor) : KernelSupport();
    impl_->edge[i] = sup.measure < 1;
    const double scale = PhotonKernel::ball(PhotonKernel::boundaryFactor(nb.size(), s.k, fixed), r2, sup.measure);
    // Each photon's boundary factor (photons/kernel_support.h), once for every slot.
    thread_local std::vector<double> factor;
    factor.resize(nb.size());
    for (size_t j = 0; j < nb.size(); ++j) factor[j] = caps[j] * sup.factor(map[nb.index[j]].position() - q);
    float* out = &impl_->values[i * S * 3];
    for (size_t sl = 0; sl < S; ++sl) {
      double sum[3] = {0, 0, 0};
      for (size_t j = 0; j < nb.size(); ++j) {
        const Photon& p = map[nb.index[j]];
        const double w = factor[j] * phases_[sl].eval(dot(p.direction(), wo));
        for (int c = 0; c < 3; ++c) sum[c] += double(p.power[c]) * w;
      }
      for (int c = 0; c < 3; ++c) out[sl * 3 + size_t(c)] = float(std::max(0.0, sum[c] * scale));
    }
  });
  // Second differences along each axis, for eval's curvature term. Left out
  // (0) where the kernel reaches past the medium (at a point or a neighbour):
  // the support fraction's estimate has a first-order bias at a boundary
  // (photons/kernel_support.h), not a curvature: a quadratic model there
  // raised the HG 0.9 furnace's 16-pass mean from 1.003 to 1.024, both
  // measured without the marcher's clamp of a ray's total. Also
  // left out on an axis whose neighbour is missing (beyond the photons: 0
  // there would make a kink of the lattice's own) or cannot represent the
  // estimate.
  impl_->curv.assign(coords.size() * S * 9, 0.0f);
  tbb::parallel_for(size_t(0), coords.size(), [&](size_t i) {
    if (impl_->fine[i] || impl_->edge[i]) return;
    openvdb::tree::ValueAccessor<const IndexTree, false> acc(impl_->tree);
    for (int a = 0; a < 3; ++a) {
      openvdb::Coord lo = coords[i], hi = coords[i];
      lo[a] -= 1, hi[a] += 1;
      const int32_t il = acc.getValue(lo), ih = acc.getValue(hi);
      if (il < 0 || ih < 0 || impl_->fine[size_t(il)] || impl_->fine[size_t(ih)] || impl_->edge[size_t(il)] ||
          impl_->edge[size_t(ih)])
        continue;
      for (size_t sl = 0; sl < S; ++sl)
        for (int c = 0; c < 3; ++c) {
          const size_t at = sl * 3 + size_t(c);
          const double l = impl_->values[size_t(il) * S * 3 + at], u = impl_->values[size_t(ih) * S * 3 + at];
          impl_->curv[(i * S + sl) * 9 + size_t(a) * 3 + size_t(c)] =
              float(l + u - 2.0 * impl_->values[i * S * 3 + at]);
        }
    }
  });
  points_ = coords.size();
}

size_t ViewRadianceCache::memoryBytes() const {
  return impl_ ? (impl_->values.capacity() + impl_->curv.capacity()) * sizeof(float) + impl_->fine.capacity() +
                     impl_->edge.capacity() + impl_->tree.memUsage()
               : 0;
}

bool ViewRadianceCache::eval(const Vec3& x, const Vec3& wo, const PhaseFunction& ph, RGB* result) const {
  *result = RGB(0.0);
  if (points_ == 0) return false;
  // Only the eye's direction field is stored: wo must point at the eye.
  const Vec3 toEye = eye_ - x;
  const double dist = length(toEye);
  if (!(dot(toEye, wo) > dist * (1 - 1e-9))) return false;
  const int sl = slot(ph);
  if (sl < 0) return false;
  LatticeCell cell;
  if (!cell.locate(x, h_)) return false;
  const int* i0 = cell.i0;
  const double* f = cell.f;
  openvdb::tree::ValueAccessor<const IndexTree, false> acc(impl_->tree);
  const size_t S = size_t(slots_);
  // Trilinear interpolation exceeds a curved field by (1/2) f (1 - f) h^2
  // d2L/dx^2 per axis (h^2/12 of it on average: at h = 1.5 r nearly twice
  // the ball kernel's own smoothing, r^2/10). Subtracting that term with the
  // corners' second differences makes the lookup exact for quadratics, so
  // the lattice adds no second-order smoothing to the kernel's.
  const double bend[3] = {0.5 * f[0] * (1 - f[0]), 0.5 * f[1] * (1 - f[1]), 0.5 * f[2] * (1 - f[2])};
  double v[3] = {0, 0, 0};
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const int32_t idx = acc.getValue(openvdb::Coord(i0[0] + dx, i0[1] + dy, i0[2] + dz));
    if (idx < 0) continue;  // more than two cells from every photon: no light here
    if (impl_->fine[size_t(idx)]) return false;
    const double w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
    const float* rec = &impl_->values[(size_t(idx) * S + size_t(sl)) * 3];
    const float* d2 = &impl_->curv[(size_t(idx) * S + size_t(sl)) * 9];
    for (int c = 0; c < 3; ++c) v[c] += w * (rec[c] - bend[0] * d2[c] - bend[1] * d2[3 + c] - bend[2] * d2[6 + c]);
  }
  // Not clamped at 0: the lookup is linear in the points' values, so it stays
  // unbiased over the photons' noise (before the boundary rule above,
  // clamping the term's negative lobes read the HG 0.9 furnace 1.43 at one
  // pass and 1.12 at 16, against 1.33 and 1.02 unclamped; the truth is 1); a
  // step's estimate can be slightly negative where the noise is large, and
  // PhotonIntegrator::march clamps a camera ray's total instead.
  *result = RGB(v[0], v[1], v[2]);
  return true;
}

}  // namespace murk
