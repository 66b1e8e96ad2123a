#include "photons/radiance_cache.h"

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

namespace murk {

namespace {

using IndexTree = openvdb::tree::Tree4<int32_t, 5, 4, 3>::Type;  // lattice point -> record, -1 = none

// F0 (RGB) and F1 (RGB x xyz), already divided by the kernel volume.
struct Record {
  float f0[3];
  float f1[3][3];
  bool fine;     // the kernel here is under half the spacing: not interpolable
  float radius;  // the kernel radius (progressive passes' r_1, evalRadius)
};

}  // namespace

struct VolumeRadianceCache::Impl {
  IndexTree tree{-1};
  std::vector<Record> records;
};

void volumeWeightCaps(const PhotonMap& map, const Neighbors& nb, std::vector<float>& scratch, std::vector<float>* caps,
                      double* floorOut) {
  const size_t n = nb.size();
  scratch.resize(n);
  for (size_t i = 0; i < n; ++i) scratch[i] = map[nb.index[i]].sigma;
  caps->assign(n, 1.0f);
  if (floorOut) *floorOut = 0;
  if (n == 0) return;
  std::nth_element(scratch.begin(), scratch.begin() + n / 2, scratch.end());
  const double floor = scratch[n / 2] / kVolumeWeightRatio;
  if (floorOut) *floorOut = floor;
  for (size_t i = 0; i < n; ++i) {
    const double s = map[nb.index[i]].sigma;
    if (s < floor) (*caps)[i] = float(s / floor);
  }
}

VolumeRadianceCache::VolumeRadianceCache() = default;
VolumeRadianceCache::~VolumeRadianceCache() = default;
VolumeRadianceCache::VolumeRadianceCache(VolumeRadianceCache&&) noexcept = default;
VolumeRadianceCache& VolumeRadianceCache::operator=(VolumeRadianceCache&&) noexcept = default;

double VolumeRadianceCache::suggestSpacing(const PhotonMap& map, int k, double maxRadius) {
  if (map.empty()) return maxRadius;
  const size_t n = map.size(), samples = std::min<size_t>(n, 1024);
  std::vector<double> radii(samples);
  tbb::parallel_for(size_t(0), samples, [&](size_t i) {
    thread_local Neighbors nb;
    map.knn(map[i * n / samples].position(), k, maxRadius, &nb);
    radii[i] = int(nb.size()) >= k ? std::sqrt(double(nb.dist2.back())) : maxRadius;
  });
  std::nth_element(radii.begin(), radii.begin() + samples / 2, radii.end());
  return std::max(1.5 * radii[samples / 2], 1e-6 * maxRadius);
}

void VolumeRadianceCache::build(const PhotonMap& map, int k, double maxRadius, double h, const SupportFn& support,
                                bool beams) {
  if (!(h > 0) || !std::isfinite(h)) fail("VolumeRadianceCache: the spacing must be positive, got ", h);
  impl_ = std::make_unique<Impl>();
  points_ = 0;
  h_ = h;
  beams_ = beams;
  if (map.empty()) return;
  // Lattice points around every photon's cell, dilated so that any x within
  // a cell of the photons has all eight corners.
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
  if (coords.size() >= size_t(INT32_MAX)) fail("VolumeRadianceCache: ", coords.size(), " lattice points is too many");
  {
    openvdb::tree::ValueAccessor<IndexTree> acc(impl_->tree);
    for (size_t i = 0; i < coords.size(); ++i) acc.setValueOn(coords[i], int32_t(i));
  }
  impl_->records.resize(coords.size());
  tbb::parallel_for(size_t(0), coords.size(), [&](size_t i) {
    thread_local Neighbors nb;
    thread_local std::vector<float> scratch, caps;
    const Vec3 x(coords[i].x() * h, coords[i].y() * h, coords[i].z() * h);
    map.knn(x, k, maxRadius, &nb);
    double floor = 0;
    volumeWeightCaps(map, nb, scratch, &caps, &floor);
    Record& r = impl_->records[i];
    double f0[3] = {0, 0, 0}, f1[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    r.fine = false;
    r.radius = float(maxRadius);
    if (nb.size() > 0) {
      const double r2 = PhotonKernel::knnRadius2(nb.size(), k, double(nb.dist2.back()), maxRadius);
      r.radius = float(std::sqrt(r2));
      r.fine = 9 * r2 < h * h;
      // Same kernel as PhotonIntegrator::volumeEstimate (photons/kernel.h).
      const KernelSupport sup = support ? support(x, std::sqrt(r2), floor) : KernelSupport();
      const double scale = PhotonKernel::ball(PhotonKernel::boundaryFactor(nb.size(), k), r2, sup.measure);
      for (size_t j = 0; j < nb.size(); ++j) {
        const Photon& p = map[nb.index[j]];
        const double fj = caps[j] * sup.factor(p.position() - x);
        for (int c = 0; c < 3; ++c) {
          const double w = double(p.power[c]) * fj;
          f0[c] += w;
          for (int a = 0; a < 3; ++a) f1[c][a] += w * p.dir[a];
        }
      }
      // The boundary fit's negative factors can take a channel below 0 by noise.
      for (int c = 0; c < 3; ++c)
        if (!(f0[c] > 0)) f0[c] = 0, std::fill(f1[c], f1[c] + 3, 0.0);
      if (!(r2 > 0))
        std::fill(f0, f0 + 3, 0.0), std::fill(&f1[0][0], &f1[0][0] + 9, 0.0);
      else {
        for (double& v : f0) v *= scale;
        for (auto& row : f1)
          for (double& v : row) v *= scale;
      }
    }
    for (int c = 0; c < 3; ++c) {
      r.f0[c] = float(f0[c]);
      for (int a = 0; a < 3; ++a) r.f1[c][a] = float(f1[c][a]);
    }
  });
  points_ = coords.size();
}

size_t VolumeRadianceCache::memoryBytes() const {
  return impl_ ? impl_->records.capacity() * sizeof(Record) + impl_->tree.memUsage() : 0;
}

bool VolumeRadianceCache::eval(const Vec3& x, const Vec3& wo, const PhaseFunction& ph, RGB* result) const {
  *result = RGB(0.0);
  if (points_ == 0) return true;
  LatticeCell cell;
  if (!cell.locate(x, h_)) return true;
  const int* i0 = cell.i0;
  const double* f = cell.f;
  // Unregistered: a registered accessor costs a hash-map insert and erase.
  openvdb::tree::ValueAccessor<const IndexTree, false> acc(impl_->tree);
  double f0[3] = {0, 0, 0}, f1[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};  // interpolated
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const int32_t idx = acc.getValue(openvdb::Coord(i0[0] + dx, i0[1] + dy, i0[2] + dz));
    if (idx < 0) continue;
    const double w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
    const Record& r = impl_->records[size_t(idx)];
    if (r.fine) return false;
    for (int c = 0; c < 3; ++c) {
      f0[c] += w * r.f0[c];
      for (int a = 0; a < 3; ++a) f1[c][a] += w * r.f1[c][a];
    }
  }
  for (int c = 0; c < 3; ++c) {
    const Vec3 F1(f1[c][0], f1[c][1], f1[c][2]);
    double v = 0;
    if (beams_) {
      const double len = length(F1);
      const double a = f0[c] > 0 ? std::min(1.0, len / f0[c]) : 0.0;
      v = f0[c] * ((1 - a) * kInv4Pi + (len > 0 ? a * ph.eval(dot(F1, wo) / len) : 0.0));
    } else {
      v = (f0[c] + 3 * ph.g1 * dot(F1, wo)) * kInv4Pi;
    }
    (*result)[c] = std::max(0.0, v);
  }
  return true;
}

bool VolumeRadianceCache::evalRadius(const Vec3& x, double* radius) const {
  if (points_ == 0) return false;
  LatticeCell cell;
  if (!cell.locate(x, h_)) return false;
  const int* i0 = cell.i0;
  const double* f = cell.f;
  openvdb::tree::ValueAccessor<const IndexTree, false> acc(impl_->tree);
  double r = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const int32_t idx = acc.getValue(openvdb::Coord(i0[0] + dx, i0[1] + dy, i0[2] + dz));
    if (idx < 0) return false;
    const Record& rec = impl_->records[size_t(idx)];
    if (rec.fine) return false;
    r += (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]) * rec.radius;
  }
  *radius = r;
  return r > 0;
}

}  // namespace murk
