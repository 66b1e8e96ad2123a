#include "media/vdb_medium.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <openvdb/openvdb.h>
#include <openvdb/tools/Count.h>
#include <openvdb/tools/Interpolation.h>

#include "core/error.h"
#include "core/limits.h"
#include "media/blackbody.h"
#include "media/emission_line_pdf.h"

namespace murk {

void initVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

PhaseFunction makePhase(const PhaseDesc& d) {
  switch (d.type) {
    case PhaseDesc::Type::Isotropic: return PhaseFunction::isotropic();
    case PhaseDesc::Type::HenyeyGreenstein: return PhaseFunction::hg(d.param);
    case PhaseDesc::Type::Schlick: return PhaseFunction::schlick(d.param);
  }
  return PhaseFunction::isotropic();
}

namespace {

// Coarse majorant cells span kCell^3 voxels, aligned with VDB leaf nodes.
constexpr int kCellLog2 = 3;
constexpr int kCell = 1 << kCellLog2;

inline int floorDiv(int a) { return a >> kCellLog2; }  // arithmetic shift floors

// OpenVDB maps transform row vectors (p * M); murk's Affine maps columns.
Affine affineFromVdb(const openvdb::math::Transform& xf, const std::string& where) {
  if (!xf.isLinear()) fail(where, ": grid transform is not linear (frustum maps are not supported)");
  const openvdb::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
  Affine a;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) a.m[i][j] = m(j, i);
  return a;
}

struct VdbThreadState final : MediumThreadState {
  openvdb::FloatGrid::ConstAccessor density;
  openvdb::FloatGrid::ConstAccessor majorant;
  // Format 1.1 grids, present when the medium has them.
  std::optional<openvdb::FloatGrid::ConstAccessor> emission, temperature;
  std::optional<openvdb::Vec3fGrid::ConstAccessor> velocity;
  std::optional<openvdb::FloatGrid::ConstAccessor> emissionPdf;
  VdbThreadState(const openvdb::FloatGrid& d, const openvdb::FloatGrid& m)
      : density(d.getConstAccessor()), majorant(m.getConstAccessor()) {}
};

}  // namespace

// The format 1.1 parts of a vdb medium: emission (a scalar grid G, and a
// temperature grid T for blackbody colours) and velocity. The emission and
// temperature grids share the density grid's index space (checked at load).
struct VdbExtras {
  openvdb::FloatGrid::Ptr emission, temperature;
  double emissionScale = 1;
  RGB color{1.0};
  bool blackbody = false, physical = false;
  double temperatureScale = 1, temperatureOffset = 0;
  openvdb::Vec3fGrid::Ptr velocity;
  bool staggered = false;
  double velocityScale = 1;
  Affine worldToVelocityIndex;  // scene world -> velocity grid index
  Affine velocityToIndex;       // file velocity -> density index space (linear)
  double maxAbsTime = 0;        // max(|open|, |close|) of the camera shutter
  bool escapeSampler = false;   // render.emission_sampler "escape": visibility in the voxel weights
};

namespace {

class VdbMedium final : public Medium {
 public:
  VdbMedium(openvdb::FloatGrid::Ptr density, const Affine& indexToWorld, const RGB& sigmaA, const RGB& sigmaS,
            const PhaseFunction& phase, std::string name, VdbExtras extras)
      : Medium(phase),
        density_(std::move(density)),
        indexToWorld_(indexToWorld),
        worldToIndex_(indexToWorld.inverse()),
        sigmaA_(sigmaA),
        sigmaS_(sigmaS),
        name_(std::move(name)),
        x_(std::move(extras)) {
    sigmaTMax_ = (sigmaA_ + sigmaS_).maxComponent();
    emissive_ = bool(x_.emission) && x_.emissionScale > 0 && (x_.blackbody || x_.color.maxComponent() > 0);
    moving_ = bool(x_.velocity) && x_.velocityScale != 0;
    if (emissive_) checkEmissiveVoxels();
    buildMajorant();
    if (emissive_) buildEmissionSampler();
  }

  // NEE towards emission: voxel i is chosen with probability w_i / W, w_i =
  // e_i V_i: e_i the largest channel of eps at the voxel (G_i scale b(T'_i)
  // or G_i scale color), V_i its escape visibility (escapeFactors; 1 with
  // render.emission_sampler "emission" or a box over kMaxDensePdfVoxels),
  // then a point uniformly in its dual cell [i - 1/2, i + 1/2]^3.
  // Points near the grid's edge where eps > 0 but no voxel was chosen have
  // pdf 0; there the free-flight pick-up takes the full MIS weight.
  double emissionPower() const override { return emissionPower_; }
  bool sampleEmissionPoint(double u0, double u1, double u2, double u3, Vec3* x, double* pdfV) const override {
    if (emitVoxels_.empty()) return false;
    const size_t i = std::min(emitVoxels_.size() - 1,
                              size_t(std::upper_bound(emitCdf_.begin(), emitCdf_.end(), u0) - emitCdf_.begin()));
    const double p = emitCdf_[i] - (i ? emitCdf_[i - 1] : 0.0);
    if (!(p > 0)) return false;
    const auto& c = emitVoxels_[i];
    const Vec3 q(c[0] + u1 - 0.5, c[1] + u2 - 0.5, c[2] + u3 - 0.5);
    *x = indexToWorld_.point(q);
    *pdfV = double(pdfGridValue(c)) / voxelVolume_;
    return *pdfV > 0;
  }
  double emissionPointPdf(const Vec3& x, MediumThreadState* mts) const override {
    if (!pdfGrid_) return 0;
    const Vec3 q = worldToIndex_.point(x);
    if (!sampleable(q)) return 0;
    const openvdb::Coord c(int(std::floor(q.x + 0.5)), int(std::floor(q.y + 0.5)), int(std::floor(q.z + 0.5)));
    return double(static_cast<VdbThreadState*>(mts)->emissionPdf->getValue(c)) / voxelVolume_;
  }
  double emissionLinePdf(const Vec3& p, const Vec3& w, MediumThreadState* mts) const override {
    if (!pdfGrid_) return 0;
    const Vec3 q = worldToIndex_.point(p), d = worldToIndex_.vector(w);
    if (!densePdf_.empty()) {  // the walk's lookups are most of its cost: an array where the box is small
      const int nx = emitHi_[0] - emitLo_[0] + 1, ny = emitHi_[1] - emitLo_[1] + 1;
      return dualCellLineIntegralS2(
                 q, d, emitLo_, emitHi_,
                 [&](int x, int y, int z) {
                   return double(
                       densePdf_[(size_t(z - emitLo_[2]) * ny + size_t(y - emitLo_[1])) * nx + size_t(x - emitLo_[0])]);
                 }) /
             voxelVolume_;
    }
    auto& acc = *static_cast<VdbThreadState*>(mts)->emissionPdf;
    return dualCellLineIntegralS2(q, d, emitLo_, emitHi_,
                                  [&](int x, int y, int z) { return double(acc.getValue(openvdb::Coord(x, y, z))); }) /
           voxelVolume_;
  }
  // Photon emission: voxel i with probability w_i / W (as for NEE, escape
  // factor included: fewer photons start in a core they would not leave), then a
  // point x = i + t with t drawn from the trilinear tent B(t) = prod
  // (1 - |t_a|) on [-1, 1]^3. eps(x) is the trilinear interpolation sum_i
  // G_i B(x - i) (times the colour or blackbody), so the density
  // pdf(x) = sum_i (w_i / W) B(x - i) / V_voxel is > 0 wherever eps(x) > 0
  // (unlike the dual-cell NEE density, which misses the outer half voxel)
  // and the flux 4 pi eps(x) / pdf(x) is exact for every draw of a colour
  // emission. Moving media: the time-t emission is eps_t(x) = eps(L(x)),
  // L(x) = x - t s V(x) the format's lookup (index space). The point q is
  // drawn at time 0 and carried to the x with L(x) = q (fixed-point
  // iteration x <- q + t s V(x)), whose density is pdf(q) |det dL/dx|, so
  // the flux is 4 pi eps_t(x) / (pdf(q) |det dL/dx|): its mean is the
  // time-t power the camera sees. Taking the Jacobian as 1 gave a divergent
  // field the power of time 0, and the fireball's photons read +1.7% against
  // path with its shutter (docs/status.md). Where t s V folds space over
  // (|t s grad V| >= 1: L has several preimages) the iteration may not
  // converge and the estimate is no longer exact.
  bool sampleEmittedPhoton(double u0, double u1, double u2, double u3, MediumThreadState* mts, Vec3* x,
                           RGB* flux) const override {
    if (emitVoxels_.empty()) return false;
    auto* ts = static_cast<VdbThreadState*>(mts);
    const size_t i = std::min(emitVoxels_.size() - 1,
                              size_t(std::upper_bound(emitCdf_.begin(), emitCdf_.end(), u0) - emitCdf_.begin()));
    auto tent = [](double u) { return u < 0.5 ? std::sqrt(2 * u) - 1 : 1 - std::sqrt(2 * (1 - u)); };
    const auto& c = emitVoxels_[i];
    const Vec3 q(c[0] + tent(u1), c[1] + tent(u2), c[2] + tent(u3));
    const openvdb::Coord base(int(std::floor(q.x)), int(std::floor(q.y)), int(std::floor(q.z)));
    double pdf = 0;
    for (int k = 0; k < 8; ++k) {
      const openvdb::Coord v = base.offsetBy(k & 1, (k >> 1) & 1, (k >> 2) & 1);
      const double b = (1 - std::abs(q.x - v.x())) * (1 - std::abs(q.y - v.y())) * (1 - std::abs(q.z - v.z()));
      if (b > 0) pdf += b * double(ts->emissionPdf->getValue(v));
    }
    pdf /= voxelVolume_;
    if (!(pdf > 0)) return false;
    const Vec3 y = indexToWorld_.point(q);
    if (!moving_ || ts->time == 0) {
      *flux = emission(y, ts) * (4 * kPi / pdf);
      *x = y;
      return !flux->isBlack();
    }
    auto lookup = [&](const Vec3& a) { return lookupPoint(indexToWorld_.point(a), ts); };
    Vec3 xi = q;
    for (int it = 0; it < 64; ++it) {  // contracts by |t s grad V| < 1 per step
      const Vec3 next = q + (xi - lookup(xi));
      const bool done = length2(next - xi) < 1e-12;
      xi = next;
      if (done) break;
    }
    // dL/dx by central differences over half a voxel.
    constexpr double kH = 0.25;
    Vec3 col[3];
    for (int a = 0; a < 3; ++a) {
      Vec3 e(0, 0, 0);
      e[a] = kH;
      col[a] = (lookup(xi + e) - lookup(xi - e)) / (2 * kH);
    }
    const double det = std::abs(dot(col[0], cross(col[1], col[2])));
    if (!(det > 1e-6)) return false;
    *x = indexToWorld_.point(xi);
    *flux = emission(*x, ts) * (4 * kPi / (pdf * det));
    return !flux->isBlack();
  }

  double majorantAt(const Vec3& p, MediumThreadState* mts) const override {
    if (empty_) return 0;
    const Vec3 q = worldToIndex_.point(p);
    for (int a = 0; a < 3; ++a)
      if (!(q[a] >= indexClip_.lo[a] && q[a] <= indexClip_.hi[a])) return 0;
    openvdb::Coord c;
    for (int a = 0; a < 3; ++a) c[a] = std::max(cellLo_[a], std::min(cellHi_[a], int(std::floor(q[a] / kCell))));
    const float maj = static_cast<VdbThreadState*>(mts)->majorant.getValue(c);
    return maj > 0 ? double(maj) * sigmaTMax_ : -double(maj);
  }

  BBox bounds() const override { return worldBounds_; }
  BBox emissionBounds() const override { return emissionBounds_; }

  std::unique_ptr<MediumThreadState> makeThreadState() const override {
    auto ts = std::make_unique<VdbThreadState>(*density_, *majorant_);
    if (x_.emission) ts->emission.emplace(x_.emission->getConstAccessor());
    if (x_.temperature) ts->temperature.emplace(x_.temperature->getConstAccessor());
    if (x_.velocity) ts->velocity.emplace(x_.velocity->getConstAccessor());
    if (pdfGrid_) ts->emissionPdf.emplace(pdfGrid_->getConstAccessor());
    return ts;
  }

  // The index-space point whose stored values are seen at p at the thread's
  // time: q - t * scale * V(x) (first-order Eulerian advection, format 1.1).
  Vec3 lookupPoint(const Vec3& p, VdbThreadState* ts) const {
    const Vec3 q = worldToIndex_.point(p);
    if (!moving_ || ts->time == 0 || !sampleable(q)) return q;
    const Vec3 qv = x_.worldToVelocityIndex.point(p);
    const openvdb::Vec3R c(qv.x, qv.y, qv.z);
    openvdb::Vec3f v = x_.velocity->background();
    if (sampleable(qv))
      v = x_.staggered ? openvdb::tools::StaggeredBoxSampler::sample(*ts->velocity, c)
                       : openvdb::tools::BoxSampler::sample(*ts->velocity, c);
    const Vec3 d = x_.velocityToIndex.vector(Vec3(v.x(), v.y(), v.z()));
    return q - d * (ts->time * x_.velocityScale);
  }

  // OpenVDB's samplers floor the index point to int: a point past int's
  // range (far outside the grid; the fuzzer found world points that map to
  // 2.8e11) is undefined behaviour there, and reads the background (0) here.
  static bool sampleable(const Vec3& q) {
    constexpr double kMax = 2147475456.0;  // 2^31 - 2^13: room for the sampler's +1
    return std::abs(q.x) < kMax && std::abs(q.y) < kMax && std::abs(q.z) < kMax;  // false for NaN
  }

  void coefficients(const Vec3& p, MediumThreadState* mts, RGB* sa, RGB* ss) const override {
    auto* ts = static_cast<VdbThreadState*>(mts);
    const Vec3 q = lookupPoint(p, ts);
    const double d =
        sampleable(q) ? openvdb::tools::BoxSampler::sample(ts->density, openvdb::Vec3R(q.x, q.y, q.z)) : 0.0;
    *sa = sigmaA_ * d;
    *ss = sigmaS_ * d;
  }

  bool emissive() const override { return emissive_; }
  bool moves() const override { return moving_; }

  // eps(x) = G(x) * scale * color, or G(x) * scale * b(T(x) * s + o).
  RGB emission(const Vec3& p, MediumThreadState* mts) const override {
    if (!emissive_) return RGB(0.0);
    auto* ts = static_cast<VdbThreadState*>(mts);
    const Vec3 q = lookupPoint(p, ts);
    if (!sampleable(q)) return RGB(0.0);
    const openvdb::Vec3R c(q.x, q.y, q.z);
    const double G = openvdb::tools::BoxSampler::sample(*ts->emission, c);
    if (!(G > 0)) return RGB(0.0);
    if (!x_.blackbody) return x_.color * (G * x_.emissionScale);
    const double T = openvdb::tools::BoxSampler::sample(*ts->temperature, c);
    const double Tp = T * x_.temperatureScale + x_.temperatureOffset;
    return Blackbody::instance().eval(Tp, x_.physical) * (G * x_.emissionScale);
  }

  void beginSegments(const Ray& r, double tMin, double tMax, SegmentCursor* c) const override {
    c->done = true;
    if (empty_ || (sigmaTMax_ <= 0 && !emissive_)) return;
    Ray ri{worldToIndex_.point(r.o), worldToIndex_.vector(r.d)};
    double t0 = tMin, t1 = tMax;
    if (!indexClip_.intersect(ri, t0, t1) || !(t0 < t1)) return;
    c->ray = ri;
    c->t = t0;
    c->tEnd = t1;
    c->done = false;
    const Vec3 p = ri.at(t0);
    for (int a = 0; a < 3; ++a) {
      int cell = int(std::floor(p[a] / kCell));
      cell = std::max(cellLo_[a], std::min(cellHi_[a], cell));
      c->cell[a] = cell;
      const double da = ri.d[a];
      if (da > 0) {
        c->step[a] = 1;
        c->tNext[a] = t0 + ((cell + 1) * double(kCell) - p[a]) / da;
        c->tDelta[a] = kCell / da;
      } else if (da < 0) {
        c->step[a] = -1;
        c->tNext[a] = t0 + (cell * double(kCell) - p[a]) / da;
        c->tDelta[a] = -kCell / da;
      } else {
        c->step[a] = 0;
        c->tNext[a] = kInfinity;
        c->tDelta[a] = kInfinity;
      }
    }
  }

  // Amanatides & Woo DDA over the coarse cells. Empty cells yield nothing:
  // the caller treats gaps between segments as zero majorant. A cell's value
  // is its largest density; emissive cells store minus their majorant
  // extinction (see buildMajorant), so cold cells read exactly as before.
  // An empty cell held by a tile or outside the tree lies in an empty block
  // of 8^3, 128^3 or 4096^3 cells that is crossed in one go, so the cost of a
  // ray follows the tree's nodes, not the bounding box (a fuzzed grid with
  // two voxels 2^30 apart took minutes a ray).
  bool nextSegment(SegmentCursor* c, MediumThreadState* ts, MajorantSegment* out) const override {
    auto& acc = static_cast<VdbThreadState*>(ts)->majorant;
    while (!c->done) {
      const openvdb::Coord cc(c->cell[0], c->cell[1], c->cell[2]);
      const float maj = acc.getValue(cc);
      if (maj == 0) {
        using Root = openvdb::FloatTree::RootNodeType;
        using Upper = Root::ChildNodeType;
        using Lower = Upper::ChildNodeType;
        // getValueDepth: -1 background, 0 a root tile, 1 and 2 internal tiles, 3 a leaf voxel.
        const int depth = acc.getValueDepth(cc);
        const int log2 = depth <= 0   ? Upper::TOTAL
                         : depth == 1 ? Lower::TOTAL
                         : depth == 2 ? Lower::ChildNodeType::TOTAL
                                      : 0;
        if (log2 > 0) {
          skipEmptyBlock(c, log2);
          continue;
        }
      }
      const int axis =
          (c->tNext[0] < c->tNext[1]) ? (c->tNext[0] < c->tNext[2] ? 0 : 2) : (c->tNext[1] < c->tNext[2] ? 1 : 2);
      const double tEntry = c->t;
      const double tExit = std::min(c->tNext[axis], c->tEnd);
      c->t = tExit;
      c->cell[axis] += c->step[axis];
      c->tNext[axis] += c->tDelta[axis];
      if (tExit >= c->tEnd || c->cell[axis] < cellLo_[axis] || c->cell[axis] > cellHi_[axis]) c->done = true;
      if (maj != 0 && tExit > tEntry) {
        out->t0 = tEntry;
        out->t1 = tExit;
        out->exact = false;
        out->sigmaT = RGB(0.0);
        if (maj > 0) {
          out->sigmaMaj = double(maj) * sigmaTMax_;
          out->emissive = false;
        } else {
          out->sigmaMaj = -double(maj);
          out->emissive = true;
        }
        return true;
      }
    }
    return false;
  }

  // t + n * dt, summed one step at a time for short runs so that crossing a
  // small block lands on exactly the values the cell-by-cell walk reaches.
  static double advanceT(double t, double dt, int64_t n) {
    if (n > 64) return t + double(n) * dt;
    for (int64_t i = 0; i < n; ++i) t += dt;
    return t;
  }

  // Moves the cursor out of the empty block of 2^log2 cells a side that holds
  // its cell: the axis whose block face the ray meets first steps out, the
  // others take the cell steps they cross before that.
  void skipEmptyBlock(SegmentCursor* c, int log2) const {
    const int64_t dim = int64_t(1) << log2;
    int64_t steps[3] = {0, 0, 0};
    int exitAxis = -1;
    double tBlock = kInfinity;
    for (int a = 0; a < 3; ++a) {
      if (c->step[a] == 0) continue;
      const int64_t lo = int64_t(c->cell[a]) & ~(dim - 1);  // floors negatives too (two's complement)
      steps[a] = c->step[a] > 0 ? lo + dim - c->cell[a] : c->cell[a] - lo + 1;
      const double t = advanceT(c->tNext[a], c->tDelta[a], steps[a] - 1);
      if (t < tBlock) tBlock = t, exitAxis = a;
    }
    if (exitAxis < 0) {
      c->done = true;
      return;
    }
    for (int a = 0; a < 3; ++a) {
      if (c->step[a] == 0) continue;
      int64_t m = steps[a];
      if (a != exitAxis) {
        // The faces of axis a crossed before tBlock, at most up to its own block face.
        const double x = (tBlock - c->tNext[a]) / c->tDelta[a];
        m = x <= 0 ? 0 : std::min<int64_t>(steps[a] - 1, int64_t(std::ceil(std::min(x, 1e18))));
        if (m <= 64) {
          m = 0;
          while (m < steps[a] - 1 && c->tNext[a] < tBlock) c->tNext[a] += c->tDelta[a], ++m;
        } else {
          c->tNext[a] += double(m) * c->tDelta[a];
        }
      } else {
        c->tNext[a] = advanceT(c->tNext[a], c->tDelta[a], m);
      }
      const int64_t cell = int64_t(c->cell[a]) + c->step[a] * m;
      c->cell[a] = int(std::max<int64_t>(cellLo_[a] - 1, std::min<int64_t>(cellHi_[a] + 1, cell)));
      if (c->cell[a] < cellLo_[a] || c->cell[a] > cellHi_[a]) c->done = true;
    }
    c->t = std::min(tBlock, c->tEnd);
    if (tBlock >= c->tEnd) c->done = true;
  }

  std::string describe() const override {
    std::string s = strCat("vdb ", name_, " (", density_->activeVoxelCount(), " active voxels, ",
                           majorant_->activeVoxelCount(), " majorant cells");
    if (emissive_)
      s += strCat(", emission \"", x_.emission->getName(), "\"",
                  x_.blackbody ? strCat(" blackbody \"", x_.temperature->getName(), "\"") : std::string(), ", ",
                  emissiveCells_, " emissive cells");
    if (x_.velocity)
      s += strCat(", velocity \"", x_.velocity->getName(), "\"", x_.staggered ? " (staggered)" : "",
                  ", max displacement ", maxDisplacement_, " voxels");
    return s + ")";
  }
  size_t memoryBytes() const override {
    size_t b = density_->memUsage() + majorant_->memUsage();
    if (x_.emission) b += x_.emission->memUsage();
    if (x_.temperature) b += x_.temperature->memUsage();
    if (x_.velocity) b += x_.velocity->memUsage();
    b += emitVoxels_.capacity() * sizeof(emitVoxels_[0]) + emitCdf_.capacity() * sizeof(double);
    b += densePdf_.capacity() * sizeof(float);
    if (pdfGrid_) b += pdfGrid_->memUsage();
    return b;
  }
  double featureSize() const override {
    double h = kInfinity;
    for (int a = 0; a < 3; ++a) {
      Vec3 e(0.0);
      e[a] = 1;
      h = std::min(h, length(indexToWorld_.vector(e)));
    }
    return h;
  }

 private:
  // The coarse cells that a trilinear sample can see voxel box b from: voxel
  // i influences points in (i-1, i+1), cells floor((i-1)/8) .. floor(i/8).
  static openvdb::CoordBBox cellBox(const openvdb::CoordBBox& b) {
    return openvdb::CoordBBox(
        openvdb::Coord(floorDiv(b.min().x() - 1), floorDiv(b.min().y() - 1), floorDiv(b.min().z() - 1)),
        openvdb::Coord(floorDiv(b.max().x()), floorDiv(b.max().y()), floorDiv(b.max().z())));
  }
  // Raises every cell of box b to at least v.
  static void splat(openvdb::FloatGrid::Accessor& cells, const openvdb::CoordBBox& b, float v) {
    for (int x = b.min().x(); x <= b.max().x(); ++x)
      for (int y = b.min().y(); y <= b.max().y(); ++y)
        for (int z = b.min().z(); z <= b.max().z(); ++z) {
          const openvdb::Coord cc(x, y, z);
          if (cells.getValue(cc) < v) cells.setValue(cc, v);
        }
  }
  // A grid holding g's positive active tiles, each filled over box(tile's
  // bbox) in increasing value, so that where boxes overlap the largest wins.
  template <class BoxOf>
  static openvdb::FloatGrid::Ptr fillTileBoxes(const openvdb::FloatGrid& g, BoxOf box) {
    auto out = openvdb::FloatGrid::create(0.0f);
    std::vector<std::pair<float, openvdb::CoordBBox>> tiles;
    for (auto it = g.tree().cbeginValueOn(); it; ++it)
      if (*it > 0 && it.isTileValue()) tiles.emplace_back(*it, box(it.getBoundingBox()));
    std::stable_sort(tiles.begin(), tiles.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [v, b] : tiles) out->tree().fill(b, v, true);
    return out;
  }
  // out(c) = max over the positive active values of g whose box(value's
  // bbox) holds c. Tiles (a constant region: 8^3 to 4096^3 voxels) are
  // filled box by box in increasing value, as tiles where a box covers whole
  // nodes, so each cell ends with the largest tile value over it and a tile
  // costs its boundary, not its volume; voxels then raise the few cells they
  // touch.
  template <class BoxOf>
  static openvdb::FloatGrid::Ptr maxOverBoxes(const openvdb::FloatGrid& g, BoxOf box) {
    auto out = fillTileBoxes(g, box);
    auto acc = out->getAccessor();
    for (auto it = g.tree().cbeginValueOn(); it; ++it)
      if (*it > 0 && it.isVoxelValue()) splat(acc, box(it.getBoundingBox()), *it);
    return out;
  }
  // Largest value per coarse cell, over the voxels a trilinear sample in
  // the cell can see.
  // Cell maxima of g, refused before the work when g's active tiles would
  // make them large: a tile's cell box is filled as tiles inside and voxel
  // leaves along its faces, so a 4096^3 tile costs ~30 MB however few bytes
  // it takes in the file (a 1 KB file of 32 such tiles took 1 GB).
  static openvdb::FloatGrid::Ptr cellMaxima(const openvdb::FloatGrid& g, const std::string& what) {
    double leaves = 0, tiles = 0;
    auto it = g.tree().cbeginValueOn();
    it.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);  // tiles only, not voxels
    for (; it; ++it)
      if (*it > 0 && it.isTileValue()) {
        leaves += boundaryLeaves(cellBox(it.getBoundingBox()));
        tiles += 1;
      }
    if (leaves > limits::kMaxMajorantTileLeaves)
      fail(what, ": its ", tiles, " active tiles would make a majorant of about ", leaves, " leaf nodes of 8^3 cells (",
           leaves *
               double(openvdb::FloatTree::LeafNodeType::SIZE * sizeof(float) +
                      sizeof(openvdb::FloatTree::LeafNodeType)) /
               double(1 << 30),
           " GiB), more than ", limits::kMaxMajorantTileLeaves,
           "; store the grid's constant regions as voxels or fewer, larger tiles");
    return maxOverBoxes(g, cellBox);
  }
  // Leaf nodes (8^3 cells) that a fill of box b allocates: those it covers
  // only in part (an upper bound where boxes overlap).
  static double boundaryLeaves(const openvdb::CoordBBox& b) {
    double all = 1, inside = 1;
    for (int a = 0; a < 3; ++a) {
      const int64_t lo = b.min()[a], hi = b.max()[a];
      const int64_t l0 = lo >> 3, l1 = hi >> 3;                    // leaves it touches
      const int64_t i0 = (lo + 7) >> 3, i1 = ((hi + 1) >> 3) - 1;  // leaves it covers whole
      all *= double(l1 - l0 + 1);
      inside *= double(std::max<int64_t>(0, i1 - i0 + 1));
    }
    return all - inside;
  }
  // Max filter over +-r cells along each axis in turn (separable). Tiles
  // are filled as boxes widened by r (maxOverBoxes); voxels are swept line
  // by line (dilateVoxelsAlong), so a pass costs the cells it writes, not
  // (2r + 1) per voxel: a sparse grid under a long shutter was (2r + 1)^3
  // per voxel (fuzzing: seconds, and minutes under ASan).
  static openvdb::FloatGrid::Ptr dilateMax(const openvdb::FloatGrid::Ptr& g, int r) {
    openvdb::FloatGrid::Ptr cur = g;
    for (int axis = 0; axis < 3 && r > 0; ++axis) {
      auto out = fillTileBoxes(*cur, [&](openvdb::CoordBBox b) {
        b.min()[axis] -= r;
        b.max()[axis] += r;
        return b;
      });
      dilateVoxelsAlong(*cur, axis, r, *out);
      cur = out;
    }
    return cur;
  }
  // out(c) = max(out(c), max of g's positive active voxels within r of c
  // along axis): the voxels sorted into lines, each line swept once with a
  // sliding-window maximum over the union of the windows [p - r, p + r].
  static void dilateVoxelsAlong(const openvdb::FloatGrid& g, int axis, int r, openvdb::FloatGrid& out) {
    const int u = (axis + 1) % 3, w = (axis + 2) % 3;
    struct Entry {
      int cu, cw, p;
      float v;
    };
    std::vector<Entry> e;
    for (auto it = g.tree().cbeginValueOn(); it; ++it)
      if (*it > 0 && it.isVoxelValue()) {
        const openvdb::Coord c = it.getCoord();
        e.push_back({c[u], c[w], c[axis], *it});
      }
    std::sort(e.begin(), e.end(), [](const Entry& a, const Entry& b) {
      return a.cu != b.cu ? a.cu < b.cu : a.cw != b.cw ? a.cw < b.cw : a.p < b.p;
    });
    auto acc = out.getAccessor();
    std::vector<size_t> window;  // indices into e with decreasing values (monotonic deque)
    for (size_t lo = 0; lo < e.size();) {
      size_t hi = lo;
      while (hi < e.size() && e[hi].cu == e[lo].cu && e[hi].cw == e[lo].cw) ++hi;
      // Line [lo, hi): cells x with some p in [x - r, x + r].
      window.clear();
      size_t head = 0, next = lo;
      int64_t x = int64_t(e[lo].p) - r;
      while (next < hi || head < window.size()) {
        if (head == window.size() && next < hi) x = std::max(x, int64_t(e[next].p) - r);  // gap: jump
        while (next < hi && int64_t(e[next].p) - r <= x) {
          while (window.size() > head && e[window.back()].v <= e[next].v) window.pop_back();
          window.push_back(next++);
        }
        while (head < window.size() && int64_t(e[window[head]].p) + r < x) ++head;
        if (head == window.size()) continue;
        openvdb::Coord c;
        c[axis] = int(x);
        c[u] = e[lo].cu;
        c[w] = e[lo].cw;
        const float v = e[window[head]].v;
        if (acc.getValue(c) < v) acc.setValue(c, v);
        ++x;
      }
      lo = hi;
    }
  }

  void buildMajorant() {
    openvdb::CoordBBox ibox;
    const bool hasDensity = density_->tree().evalActiveVoxelBoundingBox(ibox) && density_->activeVoxelCount() > 0;
    openvdb::CoordBBox ebox;
    const bool hasEmission = emissive_ && x_.emission->tree().evalActiveVoxelBoundingBox(ebox);
    if (hasDensity) checkIndexRange(ibox, density_->getName());
    if (hasEmission) checkIndexRange(ebox, x_.emission->getName());
    majorant_ = cellMaxima(*density_, name_);  // largest density per coarse cell
    empty_ = !hasDensity && !hasEmission;
    if (empty_) return;
    if (!hasDensity)
      ibox = ebox;
    else if (hasEmission)
      ibox.expand(ebox);

    // Displacement bound over the shutter, in density voxels per axis:
    // |(A^-1 V)_a| <= sum_b |A^-1_ab| max|V_b|, since interpolated velocity
    // components stay within the range of the voxels' components.
    double disp[3] = {0, 0, 0};
    if (moving_ && x_.maxAbsTime > 0) {
      // Inactive velocity voxels read as the background.
      double vmax[3] = {std::abs(double(x_.velocity->background()[0])), std::abs(double(x_.velocity->background()[1])),
                        std::abs(double(x_.velocity->background()[2]))};
      for (auto it = x_.velocity->tree().cbeginValueOn(); it; ++it)
        for (int b = 0; b < 3; ++b) vmax[b] = std::max(vmax[b], double(std::abs((*it)[b])));
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) disp[a] += std::abs(x_.velocityToIndex.m[a][b]) * vmax[b];
        disp[a] *= std::abs(x_.velocityScale) * x_.maxAbsTime;
        maxDisplacement_ = std::max(maxDisplacement_, disp[a]);
      }
    }
    if (!(maxDisplacement_ <= limits::kMaxDisplacementVoxels))
      fail(name_, ": velocity \"", x_.velocity->getName(), "\": the largest displacement over the shutter is ",
           maxDisplacement_, " voxels (max |V| x velocity.scale x max(|open|, |close|)), more than ",
           limits::kMaxDisplacementVoxels, "; lower velocity.scale or the shutter");
    const int dilate = int(std::ceil(maxDisplacement_ / kCell));
    if (dilate > 0) {  // before the work: the widened majorant's cells
      double box = 1;
      for (int a = 0; a < 3; ++a) box *= double(floorDiv(ibox.max()[a]) - floorDiv(ibox.min()[a] - 1) + 1 + 2 * dilate);
      double active = double(majorant_->activeVoxelCount());
      if (emissive_) active += double(x_.emission->activeVoxelCount());
      const double cells = std::min(box, active * std::pow(2.0 * dilate + 1, 3));
      if (cells > limits::kMaxDilatedMajorantCells)
        fail(name_, ": velocity \"", x_.velocity->getName(), "\": the displacement over the shutter (",
             maxDisplacement_, " voxels) widens the majorant to about ", cells, " cells of ", kCell,
             "^3 voxels, more than ", limits::kMaxDilatedMajorantCells, "; lower velocity.scale or the shutter");
    }

    // Emission bound per cell: max eps component <= max G * scale * max b(T')
    // over the cell's temperature range [0, max T] (T >= 0, background 0).
    if (emissive_) {
      auto gmax = cellMaxima(*x_.emission, strCat(name_, ": emission grid \"", x_.emission->getName(), "\""));
      // Cell by cell below (the temperature bound varies inside a tile);
      // bounded, as the emissive voxels are (checked before this).
      gmax->tree().voxelizeActiveTiles();
      openvdb::FloatGrid::Ptr tmax =
          x_.blackbody
              ? cellMaxima(*x_.temperature, strCat(name_, ": temperature grid \"", x_.temperature->getName(), "\""))
              : nullptr;
      // Where a cell emits, its majorant extinction is at least a floor of
      // kEmissiveCollisionsPerVoxel tentative collisions per voxel edge, so
      // tracking samples emission where sigma_t is 0 (any floor > 0 is
      // unbiased; this one sets the cost and variance of the pick-up).
      const double floorMaj = kEmissiveCollisionsPerVoxel / featureSize();
      auto tacc = tmax ? std::optional<openvdb::FloatGrid::ConstAccessor>(tmax->getConstAccessor()) : std::nullopt;
      auto eBound = openvdb::FloatGrid::create(0.0f);
      auto eacc = eBound->getAccessor();
      for (auto it = gmax->tree().cbeginValueOn(); it; ++it) {
        double bound = *it * x_.emissionScale;
        if (x_.blackbody) {
          const double T = tacc->getValue(it.getCoord());
          const double a = x_.temperatureOffset, b = T * x_.temperatureScale + x_.temperatureOffset;
          bound *= Blackbody::instance().maxComponentBound(std::min(a, b), std::max(a, b), x_.physical);
        } else {
          bound *= x_.color.maxComponent();
        }
        if (bound > 0) eacc.setValue(it.getCoord(), float(floorMaj));
      }
      // eps > 0 only inside the open index box (min - 1, max + 1) of the
      // emission grid's active voxels, widened by the displacement.
      emissionBounds_ = BBox();
      for (int i = 0; i < 8 && hasEmission; ++i) {
        Vec3 q;
        for (int a = 0; a < 3; ++a) q[a] = (i >> a) & 1 ? ebox.max()[a] + 1 + disp[a] : ebox.min()[a] - 1 - disp[a];
        emissionBounds_.expand(indexToWorld_.point(q));
      }
      eBound = dilateMax(eBound, dilate);
      eBound->tree().voxelizeActiveTiles();
      majorant_ = dilateMax(majorant_, dilate);
      // Encode: emissive cells hold -max(sigma_maj, floor) (an extinction),
      // the others +max density as before.
      auto macc = majorant_->getAccessor();
      for (auto it = eBound->tree().cbeginValueOn(); it; ++it) {
        const double sig = std::max(double(macc.getValue(it.getCoord())) * sigmaTMax_, double(*it));
        macc.setValue(it.getCoord(), -float(sig) * (1 + 1e-6f));
        ++emissiveCells_;
      }
    } else {
      majorant_ = dilateMax(majorant_, dilate);
    }

    // Values are non-zero only inside the open index box (min-1, max+1),
    // widened by the displacement over the shutter.
    for (int a = 0; a < 3; ++a) {
      indexClip_.lo[a] = ibox.min()[a] - 1 - disp[a];
      indexClip_.hi[a] = ibox.max()[a] + 1 + disp[a];
      cellLo_[a] = floorDiv(ibox.min()[a] - 1) - dilate;
      cellHi_[a] = floorDiv(ibox.max()[a]) + dilate;
    }
    worldBounds_ = BBox();
    for (int i = 0; i < 8; ++i) {
      const Vec3 q((i & 1) ? indexClip_.hi.x : indexClip_.lo.x, (i & 2) ? indexClip_.hi.y : indexClip_.lo.y,
                   (i & 4) ? indexClip_.hi.z : indexClip_.lo.z);
      worldBounds_.expand(indexToWorld_.point(q));
    }
  }

  // Before any box arithmetic (int): active voxels within +-kMaxIndexCoordinate.
  void checkIndexRange(const openvdb::CoordBBox& b, const std::string& grid) const {
    for (int a = 0; a < 3; ++a)
      if (b.min()[a] < -limits::kMaxIndexCoordinate || b.max()[a] > limits::kMaxIndexCoordinate)
        fail(name_, ": grid \"", grid, "\" has active voxels or tiles from index (", b.min().x(), ", ", b.min().y(),
             ", ", b.min().z(), ") to (", b.max().x(), ", ", b.max().y(), ", ", b.max().z(), "), beyond +-",
             limits::kMaxIndexCoordinate, " on axis ", "xyz"[a],
             "; murk takes index coordinates within that range (move the grid's voxels and its transform's origin)");
  }

  static constexpr double kEmissiveCollisionsPerVoxel = 0.5;

  float pdfGridValue(const std::array<int, 3>& c) const {
    return pdfGrid_->tree().getValue(openvdb::Coord(c[0], c[1], c[2]));
  }

  // One sampler entry per emitting voxel (tiles expanded): bounded up front,
  // as a constant tile of a huge grid would otherwise allocate without end
  // (the emission's majorant cells are bounded by it too).
  void checkEmissiveVoxels() const {
    const uint64_t nActive = x_.emission->activeVoxelCount();
    if (nActive > limits::kMaxEmissiveVoxels)
      fail(name_, ": emission grid \"", x_.emission->getName(), "\" has ", nActive,
           " active voxels; the emissive-voxel sampler takes at most ", limits::kMaxEmissiveVoxels);
  }

  void buildEmissionSampler() {
    auto eacc = x_.emission->getConstAccessor();
    std::optional<openvdb::FloatGrid::ConstAccessor> tacc;
    if (x_.temperature) tacc.emplace(x_.temperature->getConstAccessor());
    std::vector<double> w;
    auto add = [&](const openvdb::Coord& c, double G) {
      if (!(G > 0)) return;
      double e = G * x_.emissionScale;
      if (x_.blackbody) {
        const double T = tacc->getValue(c) * x_.temperatureScale + x_.temperatureOffset;
        e *= Blackbody::instance().eval(T, x_.physical).maxComponent();
      } else {
        e *= x_.color.maxComponent();
      }
      if (!(e > 0)) return;
      emitVoxels_.push_back({c.x(), c.y(), c.z()});
      w.push_back(e);
    };
    for (auto it = x_.emission->tree().cbeginValueOn(); it; ++it) {
      if (it.isVoxelValue()) {
        add(it.getCoord(), *it);
      } else {  // a tile: every voxel of it
        const openvdb::CoordBBox b = it.getBoundingBox();
        for (auto c = b.begin(); c; ++c) add(*c, *it);
      }
    }
    double W = 0;
    for (double v : w) W += v;
    voxelVolume_ = std::abs(indexToWorld_.determinant());
    if (!(W > 0)) {
      emitVoxels_.clear();
      return;
    }
    // The light's power (light selection, photon counts) is the raw one;
    // only the sampling weights below take the escape factor.
    emissionPower_ = 4 * kPi * W * voxelVolume_;  // isotropic emission: 4 pi eps per unit volume
    emitCdf_.resize(w.size());
    pdfGrid_ = openvdb::FloatGrid::create(0.0f);
    auto pacc = pdfGrid_->getAccessor();
    for (int a = 0; a < 3; ++a) {
      emitLo_[a] = emitVoxels_[0][a];
      emitHi_[a] = emitVoxels_[0][a];
    }
    for (const auto& c : emitVoxels_)
      for (int a = 0; a < 3; ++a) {
        emitLo_[a] = std::min(emitLo_[a], c[a]);
        emitHi_[a] = std::max(emitHi_[a], c[a]);
      }
    const size_t nx = size_t(emitHi_[0] - emitLo_[0] + 1), ny = size_t(emitHi_[1] - emitLo_[1] + 1);
    const uint64_t boxVoxels = uint64_t(nx) * uint64_t(ny) * uint64_t(emitHi_[2] - emitLo_[2] + 1);
    // Voxel c's index in the box's arrays (x fastest).
    auto boxIndex = [&](const std::array<int, 3>& c) {
      return (size_t(c[2] - emitLo_[2]) * ny + size_t(c[1] - emitLo_[1])) * nx + size_t(c[0] - emitLo_[0]);
    };
    if (x_.escapeSampler && sigmaTMax_ > 0 && boxVoxels <= kMaxDensePdfVoxels) {
      const std::vector<float> V = escapeFactors();
      W = 0;
      for (size_t i = 0; i < w.size(); ++i) {
        w[i] *= double(V[boxIndex(emitVoxels_[i])]);
        W += w[i];
      }
    }
    double cum = 0;
    for (size_t i = 0; i < w.size(); ++i) {
      cum += w[i] / W;
      emitCdf_[i] = cum;
      pacc.setValue(openvdb::Coord(emitVoxels_[i][0], emitVoxels_[i][1], emitVoxels_[i][2]), float(w[i] / W));
    }
    emitCdf_.back() = 1.0;
    if (boxVoxels <= kMaxDensePdfVoxels) {
      densePdf_.assign(boxVoxels, 0.0f);
      for (size_t i = 0; i < w.size(); ++i) densePdf_[boxIndex(emitVoxels_[i])] = float(w[i] / W);
    }
  }

  // Escape visibility of the voxels of the emission's index box (x
  // fastest): V_i = max(kEscapeFloor, 1/6 sum over the six axis directions
  // of exp(-tau)), tau the optical depth sigma_t,max sum rho ds from voxel
  // i's centre to the box's face (rho at voxel centres, the voxel's own half
  // included: a midpoint rule), by prefix sums along each axis line,
  // O(6 x box voxels). The medium's own extinction hides the core of a
  // dense fire: NEE aimed there returns little light after the transmittance,
  // while the voxels an outside point sees (the edge) are what matter; the
  // weights w_i = e_i V_i draw towards those, and the floor keeps a core
  // seen through a thin spot from being starved. At the density's time 0
  // (moving media too: only the sampling weights change, so any V > 0 is
  // unbiased).
  std::vector<float> escapeFactors() const {
    const int n[3] = {emitHi_[0] - emitLo_[0] + 1, emitHi_[1] - emitLo_[1] + 1, emitHi_[2] - emitLo_[2] + 1};
    const size_t total = size_t(n[0]) * size_t(n[1]) * size_t(n[2]);
    std::vector<float> rho(total), V(total, 0.0f);
    auto dacc = density_->getConstAccessor();
    size_t k = 0;
    for (int z = 0; z < n[2]; ++z)
      for (int y = 0; y < n[1]; ++y)
        for (int x = 0; x < n[0]; ++x)
          rho[k++] = dacc.getValue(openvdb::Coord(emitLo_[0] + x, emitLo_[1] + y, emitLo_[2] + z));
    const size_t stride[3] = {1, size_t(n[0]), size_t(n[0]) * size_t(n[1])};
    std::vector<double> line;
    for (int a = 0; a < 3; ++a) {
      // Extinction per index step along axis a: sigma_t,max times the world length of the step.
      const double sig =
          sigmaTMax_ * std::sqrt(sqr(indexToWorld_.m[0][a]) + sqr(indexToWorld_.m[1][a]) + sqr(indexToWorld_.m[2][a]));
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      line.resize(size_t(n[a]) + 1);
      for (int iv = 0; iv < n[v]; ++iv)
        for (int iu = 0; iu < n[u]; ++iu) {
          const size_t base = size_t(iu) * stride[u] + size_t(iv) * stride[v];
          line[0] = 0;
          for (int j = 0; j < n[a]; ++j) line[j + 1] = line[j] + double(rho[base + size_t(j) * stride[a]]);
          for (int j = 0; j < n[a]; ++j) {
            const size_t i = base + size_t(j) * stride[a];
            const double half = 0.5 * double(rho[i]);
            const double tauLo = sig * (line[j] + half), tauHi = sig * (line[n[a]] - line[j + 1] + half);
            V[i] += float((std::exp(-tauLo) + std::exp(-tauHi)) / 6);
          }
        }
    }
    for (float& x : V) x = std::max(x, float(kEscapeFloor));
    return V;
  }
  static constexpr double kEscapeFloor = 0.05;

  std::vector<std::array<int, 3>> emitVoxels_;
  std::vector<double> emitCdf_;
  openvdb::FloatGrid::Ptr pdfGrid_;                       // w_i / W at the emitting voxels
  int emitLo_[3] = {0, 0, 0}, emitHi_[3] = {-1, -1, -1};  // index box of the emitting voxels
  std::vector<float> densePdf_;  // w_i / W over that box, when it has at most kMaxDensePdfVoxels
  static constexpr uint64_t kMaxDensePdfVoxels = uint64_t(1) << 22;
  double emissionPower_ = 0, voxelVolume_ = 1;

  openvdb::FloatGrid::Ptr density_, majorant_;
  Affine indexToWorld_, worldToIndex_;
  RGB sigmaA_, sigmaS_;
  double sigmaTMax_ = 0;
  std::string name_;
  VdbExtras x_;
  bool emissive_ = false, moving_ = false;
  bool empty_ = true;
  double maxDisplacement_ = 0;
  uint64_t emissiveCells_ = 0;
  BBox indexClip_, worldBounds_, emissionBounds_;
  int cellLo_[3] = {0, 0, 0}, cellHi_[3] = {-1, -1, -1};
};

// OpenVDB's messages may quote raw bytes of a corrupt file: keep a line of
// printable text.
std::string cleanMessage(const std::string& m) {
  std::string out;
  for (char ch : m) {
    if (out.size() >= 200) {
      out += "...";
      break;
    }
    const unsigned char c = static_cast<unsigned char>(ch);
    out += c >= 0x20 && c < 0x7f ? ch : '?';
  }
  return out;
}

// Refuses what is not a VDB file before OpenVDB reads it: a file shorter
// than a header, or without the magic number ("murk info" on a 4-byte file
// used to list 0 grids).
void checkVdbHeader(const std::string& path, const std::string& where) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(where, ": cannot open VDB file \"", path, "\"");
  unsigned char magic[8] = {0};
  in.read(reinterpret_cast<char*>(magic), 8);
  // OPENVDB_MAGIC 0x56444220 ("VDB "), an int64 in little-endian order.
  const unsigned char expected[8] = {0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0};
  if (in.gcount() < 8)
    fail(where, ": \"", path, "\" is not a VDB file (", in.gcount(), " bytes, shorter than a header)");
  if (!std::equal(magic, magic + 8, expected)) fail(where, ": \"", path, "\" is not a VDB file (no VDB magic number)");
}

// OpenVDB 10 overruns a heap buffer in bloscFromStream (readCompressedValues)
// on some corrupt files, and allocates without bound on corrupt counts in a
// header: murk must not die with the farm job. So the file is first read by
// another process, with CPU and address-space limits; if it crashes or runs
// out, the parent reports the file as corrupt and never reads it itself.
// That process is murk-vdb-read, started fresh (fork + exec), when it is
// found next to the running binary or library; a bare fork of a process with
// running TBB workers (Python after a render) can deadlock in OpenVDB's
// parallel code, since the child has none of the workers TBB's state lists.
// Without the reader, a forked child reads, watched for that deadlock.
// MURK_VDB_CHILD=0 skips this (trusted files; the cost is one extra read),
// MURK_VDB_CHILD=fork forces the forked child, MURK_VDB_READER names the
// reader.

// Where this code's own binary or shared object lives.
std::string ownDirectory() {
  Dl_info info;
  if (!::dladdr(reinterpret_cast<void*>(&ownDirectory), &info) || !info.dli_fname) return {};
  char resolved[PATH_MAX];
  if (!::realpath(info.dli_fname, resolved)) return {};
  std::string p(resolved);
  const size_t slash = p.rfind('/');
  return slash == std::string::npos ? std::string(".") : p.substr(0, slash);
}

const std::string& vdbReaderPath() {
  static const std::string path = [] {
    if (const char* e = std::getenv("MURK_VDB_READER"); e && *e) return std::string(e);
    const std::string dir = ownDirectory();
    if (dir.empty()) return std::string();
    // Beside murk or the Python module (which gets a copy); from a build's
    // tests/ or python/murk/, the build's tools/.
    for (const std::string& c :
         {dir + "/murk-vdb-read", dir + "/../tools/murk-vdb-read", dir + "/../../tools/murk-vdb-read"})
      if (::access(c.c_str(), X_OK) == 0) return c;
    return std::string();
  }();
  return path;
}

// Reads what args name in this process, as the isolated reader does: exit
// status 0 read, 2 murk's own error (the caller repeats the read and raises
// it with its context), 1 OpenVDB's error with its message in *msg.
int readReporting(const std::function<void()>& read, std::string* msg) {
  try {
    read();
    return 0;
  } catch (const Error&) {
    return 2;
  } catch (const std::bad_alloc&) {
    *msg = "OpenVDB ran out of memory reading it (a corrupt size in the file?)";
  } catch (const std::exception& e) {
    *msg = e.what();
  } catch (...) {
    *msg = "unknown error";
  }
  return 1;
}

void readInChildFirst(const std::string& path, const std::string& where, const std::vector<std::string>& readerArgs,
                      const std::function<void()>& read) {
  const char* mode = std::getenv("MURK_VDB_CHILD");
  if (mode && std::string(mode) == "0") return;
  const bool forkOnly = mode && std::string(mode) == "fork";
  const std::string& reader = forkOnly ? std::string() : vdbReaderPath();
  // Everything the child needs, made before the fork: after it, a child of
  // a threaded process may only make async-signal-safe calls before exec.
  std::vector<std::string> args;
  std::vector<char*> argv;
  if (!reader.empty()) {
    args.push_back(reader);
    args.insert(args.end(), readerArgs.begin(), readerArgs.end());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
  }
  rlimit ra = {RLIM_INFINITY, RLIM_INFINITY};
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) ra.rlim_cur = ra.rlim_max = rlim_t(0.75 * double(pages) * double(page));
  const rlimit rc = {300, 300};  // CPU seconds
  int fds[2];
  if (::pipe(fds) != 0) return;  // cannot isolate: read in process
  const int devnull = ::open("/dev/null", O_WRONLY);
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    if (devnull >= 0) ::close(devnull);
    return;
  }
  if (pid == 0) {
    ::close(fds[0]);
    // Not the parent's interrupt handlers (they only set a flag that no one
    // polls here), and never outlive the parent.
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    // glibc's "malloc(): corrupted top size" and the like: the parent reports.
    if (devnull >= 0) ::dup2(devnull, STDERR_FILENO);
    ::setrlimit(RLIMIT_CPU, &rc);
    if (ra.rlim_cur != RLIM_INFINITY) ::setrlimit(RLIMIT_AS, &ra);
    if (!argv.empty()) {
      ::dup2(fds[1], STDOUT_FILENO);  // the reader's message
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    std::string msg;
    const int code = readReporting(read, &msg);
    if (code == 1) [[maybe_unused]]
      const ssize_t n = ::write(fds[1], msg.data(), std::min<size_t>(msg.size(), 2000));
    ::_exit(code);
  }
  ::close(fds[1]);
  if (devnull >= 0) ::close(devnull);
  std::string msg;
  char buf[512];
  // A forked child that deadlocked (above) uses no CPU: one idle for 10 s
  // is killed and the file is read in process (unisolated, as with
  // MURK_VDB_CHILD=0) instead of hanging.
  auto cpuTicks = [pid] {
    std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
    std::string st((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const size_t close = st.rfind(')');
    if (close == std::string::npos) return -1LL;
    std::istringstream rest(st.substr(close + 2));
    std::string field;
    long long ticks = 0;
    for (int i = 3; i <= 15 && rest >> field; ++i)
      if (i >= 14) ticks += std::atoll(field.c_str());
    return ticks;
  };
  long long lastTicks = -2;
  int idleSeconds = 0;
  for (;;) {
    struct pollfd pfd = {fds[0], POLLIN, 0};
    const int r = ::poll(&pfd, 1, 1000);
    if (r < 0 && errno == EINTR) continue;
    if (r > 0) {
      const ssize_t n = ::read(fds[0], buf, sizeof buf);
      if (n > 0) {
        if (msg.size() < 4000) msg.append(buf, size_t(n));
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      break;  // EOF: the child exited
    }
    if (r < 0) break;
    const long long t = cpuTicks();
    idleSeconds = t == lastTicks ? idleSeconds + 1 : 0;
    lastTicks = t;
    if (argv.empty() && idleSeconds >= 10) {
      ::kill(pid, SIGKILL);
      while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {}
      ::close(fds[0]);
      return;
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    fail(where, ": OpenVDB failed reading \"", path, "\" (", sig == SIGXCPU ? "out of CPU time" : strsignal(sig),
         " in the reading process): the file is corrupt or not a VDB file");
  }
  if (!WIFEXITED(status)) return;
  const int code = WEXITSTATUS(status);
  if (code == 0 || code == 2) return;  // read, or murk's own error: the caller's read raises it with context
  if (code == 1) fail(where, ": cannot read VDB file \"", path, "\": ", cleanMessage(msg));
  // 127: the reader could not be started (exec failed): read in process.
}

openvdb::GridBase::Ptr readGridUnchecked(const std::string& path, const std::string& gridName,
                                         const std::string& where);

openvdb::GridBase::Ptr readGrid(const std::string& path, const std::string& gridName, const std::string& where) {
  initVdb();
  checkVdbHeader(path, where);
  readInChildFirst(path, strCat(where, " grid \"", gridName, "\""), {"grid", path, gridName, where},
                   [&] { readGridUnchecked(path, gridName, where); });
  return readGridUnchecked(path, gridName, where);
}

openvdb::GridBase::Ptr readGridUnchecked(const std::string& path, const std::string& gridName,
                                         const std::string& where) {
  openvdb::io::File file(path);
  try {
    file.open(false);
  } catch (const std::exception& e) {
    fail(where, ": cannot open VDB file \"", path, "\": ", cleanMessage(e.what()));
  }
  if (!file.hasGrid(gridName)) {
    std::string names;
    for (auto it = file.beginName(); it != file.endName(); ++it) names += (names.empty() ? "" : ", ") + it.gridName();
    file.close();
    fail(where, ": VDB file \"", path, "\" has no grid named \"", gridName,
         "\"; it has: ", names.empty() ? "(no grids)" : names);
  }
  openvdb::GridBase::Ptr g;
  try {
    g = file.readGrid(gridName);
  } catch (const std::exception& e) {
    fail(where, ": failed to read grid \"", gridName, "\" from \"", path, "\": ", cleanMessage(e.what()));
  }
  file.close();
  return g;
}

// Converts a scalar grid to float, checks its values and makes inactive
// voxels read as the background (0), as the scene format requires.
template <typename GridT>
openvdb::FloatGrid::Ptr toCheckedFloat(const GridT& g, const std::string& where, double* maxValue,
                                       const std::string& what = "density") {
  *maxValue = 0;
  const double bg = double(g.background());
  if (bg != 0.0) fail(where, ": grid background is ", bg, ", must be 0 (is this a level set?)");
  for (auto it = g.tree().cbeginValueOn(); it; ++it) {
    const double v = double(*it);
    if (!std::isfinite(v) || v < 0) {
      const openvdb::Coord c = it.getCoord();
      fail(where, ": ", it.isVoxelValue() ? "voxel " : "tile at ", "(", c.x(), ", ", c.y(), ", ", c.z(), ") has ", what,
           " ", v, "; ", what == "density" ? "densities" : what + " values", " must be finite and >= 0");
    }
    *maxValue = std::max(*maxValue, v);
  }
  // Deep copy; for double grids the converting constructor narrows values.
  openvdb::FloatGrid::Ptr out = openvdb::FloatGrid::create(openvdb::FloatTree::Ptr(new openvdb::FloatTree(g.tree())));
  out->setTransform(g.transform().copy());
  out->setName(g.getName());
  for (auto it = out->tree().beginValueOff(); it; ++it)
    if (*it != 0.0f) it.setValue(0.0f);
  return out;
}

}  // namespace

namespace {

// A scalar grid of the medium's file, converted to float and checked (what
// names the role in messages: "density", "emission", "temperature"); its
// largest value goes to *maxValue.
openvdb::FloatGrid::Ptr readScalarGrid(const std::string& file, const std::string& grid, const std::string& what,
                                       const std::string& context, const std::string& jsonPath,
                                       const std::string& gridKeyPath, double* maxValue) {
  const std::string where = strCat(context, ": ", gridKeyPath, ": \"", file, "\" grid \"", grid, "\"");
  openvdb::GridBase::Ptr base = readGrid(file, grid, strCat(context, ": ", gridKeyPath));
  if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) return toCheckedFloat(*fg, where, maxValue, what);
  if (auto dg = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) return toCheckedFloat(*dg, where, maxValue, what);
  const std::string type = base->valueType();
  if (type.rfind("vec3", 0) == 0)
    fail(where, ": grid is a vector grid (", type, "); ", what,
         " must be a scalar grid (float, double or half); vec3 grids are taken only by \"velocity\"");
  fail(where, ": grid type is ", type, ", expected a scalar grid (float, double or half)");
}

template <typename VecGridT>
openvdb::Vec3fGrid::Ptr toCheckedVec3f(const VecGridT& g, const std::string& where) {
  const auto bg = g.background();
  if (!std::isfinite(double(bg[0])) || !std::isfinite(double(bg[1])) || !std::isfinite(double(bg[2])))
    fail(where, ": grid background is not finite");
  for (auto it = g.tree().cbeginValueOn(); it; ++it) {
    const auto v = *it;
    if (!std::isfinite(double(v[0])) || !std::isfinite(double(v[1])) || !std::isfinite(double(v[2]))) {
      const openvdb::Coord c = it.getCoord();
      fail(where, ": ", it.isVoxelValue() ? "voxel " : "tile at ", "(", c.x(), ", ", c.y(), ", ", c.z(),
           ") has velocity (", v[0], ", ", v[1], ", ", v[2], "); velocities must be finite");
    }
  }
  openvdb::Vec3fGrid::Ptr out = openvdb::Vec3fGrid::create(openvdb::Vec3fTree::Ptr(new openvdb::Vec3fTree(g.tree())));
  out->setTransform(g.transform().copy());
  out->setName(g.getName());
  out->setGridClass(g.getGridClass());
  return out;
}

}  // namespace

std::unique_ptr<Medium> loadVdbMedium(const MediumDesc& desc, const std::string& context, double maxAbsTime,
                                      bool escapeSampler) {
  const std::string where = strCat(context, ": ", desc.jsonPath, ": \"", desc.file, "\" grid \"", desc.grid, "\"");
  // The scene parser refuses these too; checked again here because the
  // emissive majorant cells are encoded by sign (a negative scale turned
  // them into negative majorants: fuzzing, session 9).
  auto nonNegative = [&](const std::string& key, double v) {
    if (!(v >= 0) || !std::isfinite(v))
      fail(context, ": ", desc.jsonPath, ".", key, ": expected a finite number >= 0, got ", v);
  };
  for (int c = 0; c < 3; ++c) {
    nonNegative("sigma_a", desc.sigmaA[c]);
    nonNegative("sigma_s", desc.sigmaS[c]);
    if (desc.emission.enabled) nonNegative("emission.color", desc.emission.color[c]);
  }
  nonNegative("density_scale", desc.densityScale);
  if (desc.emission.enabled) nonNegative("emission.scale", desc.emission.scale);
  double maxDensity = 0;
  openvdb::FloatGrid::Ptr density =
      readScalarGrid(desc.file, desc.grid, "density", context, desc.jsonPath, desc.jsonPath, &maxDensity);
  const Affine fileIndexToWorld = affineFromVdb(density->transform(), where);
  const Affine indexToWorld = desc.transform * fileIndexToWorld;
  if (std::abs(indexToWorld.determinant()) < 1e-300) fail(where, ": index-to-world transform is singular");
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      if (!(std::abs(indexToWorld.m[i][j]) <= limits::kMaxCoordinate))
        fail(where, ": index-to-world transform entry ", indexToWorld.m[i][j], " (row ", i, ", column ", j,
             ") is beyond +-", limits::kMaxCoordinate);

  VdbExtras x;
  x.maxAbsTime = maxAbsTime;
  x.escapeSampler = escapeSampler;
  // Emission and temperature grids are sampled in the density grid's index
  // space, so they must share its transform.
  auto sameSpace = [&](const openvdb::FloatGrid::Ptr& g, const std::string& keyPath, const std::string& name) {
    if (g->transform() != density->transform())
      fail(context, ": ", keyPath, ": \"", desc.file, "\" grid \"", name, "\" has a different transform (voxel size ",
           g->voxelSize()[0], ") from the density grid \"", desc.grid, "\" (voxel size ", density->voxelSize()[0],
           "); murk samples them in one index space: resample it onto the density grid's transform");
  };
  if (desc.emission.enabled) {
    const EmissionDesc& e = desc.emission;
    const std::string ePath = desc.jsonPath + ".emission.grid";
    double maxEmission = 0;
    x.emission = readScalarGrid(desc.file, e.grid, "emission", context, desc.jsonPath, ePath, &maxEmission);
    sameSpace(x.emission, ePath, e.grid);
    x.emissionScale = e.scale;
    x.color = e.color;
    if (e.blackbody) {
      const std::string tPath = desc.jsonPath + ".emission.blackbody.grid";
      double maxTemperature = 0;
      x.temperature =
          readScalarGrid(desc.file, e.temperatureGrid, "temperature", context, desc.jsonPath, tPath, &maxTemperature);
      sameSpace(x.temperature, tPath, e.temperatureGrid);
      x.blackbody = true;
      x.physical = e.physical;
      x.temperatureScale = e.temperatureScale;
      x.temperatureOffset = e.temperatureOffset;
    }
  }
  if (desc.velocity.enabled) {
    const std::string vPath = desc.jsonPath + ".velocity.grid";
    const std::string vWhere = strCat(context, ": ", vPath, ": \"", desc.file, "\" grid \"", desc.velocity.grid, "\"");
    openvdb::GridBase::Ptr base = readGrid(desc.file, desc.velocity.grid, strCat(context, ": ", vPath));
    if (auto vf = openvdb::gridPtrCast<openvdb::Vec3SGrid>(base))
      x.velocity = toCheckedVec3f(*vf, vWhere);
    else if (auto vd = openvdb::gridPtrCast<openvdb::Vec3DGrid>(base))
      x.velocity = toCheckedVec3f(*vd, vWhere);
    else
      fail(vWhere, ": grid type is ", base->valueType(), ", expected a vec3 grid (vec3s or vec3d) of velocities");
    x.staggered = x.velocity->getGridClass() == openvdb::GRID_STAGGERED;
    x.velocityScale = desc.velocity.scale;
    const Affine velIndexToWorld = desc.transform * affineFromVdb(x.velocity->transform(), vWhere);
    x.worldToVelocityIndex = velIndexToWorld.inverse();
    // Scene velocity = L * V (L: the linear part of `transform`); in density
    // index space (L A)^-1 L V = A^-1 V.
    x.velocityToIndex = fileIndexToWorld.inverse();
  }
  const double s = desc.densityScale;
  auto medium = std::make_unique<VdbMedium>(density, indexToWorld, desc.sigmaA * s, desc.sigmaS * s,
                                            makePhase(desc.phase), strCat(desc.file, ":", desc.grid), std::move(x));
  // Free-flight sampling takes about (optical depth) steps through the grid.
  const BBox b = medium->bounds();
  const double diag = b.empty() ? 0 : length(b.diagonal());
  const double sigmaT = (desc.sigmaA + desc.sigmaS).maxComponent() * s * maxDensity;
  if (!std::isfinite(diag) || !(diag <= 2 * limits::kMaxCoordinate))
    fail(where, ": the grid's world bounds (extent ", diag, ") reach beyond +-", limits::kMaxCoordinate);
  if (!(sigmaT * diag <= limits::kMaxOpticalDepth))
    fail(where, ": the optical depth across the grid (max sigma_t ", sigmaT, " = (sigma_a + sigma_s) x density_scale x",
         " max density ", maxDensity, ", times extent ", diag, ") is ", sigmaT * diag, ", more than ",
         limits::kMaxOpticalDepth, " (free-flight sampling would not finish)");
  return medium;
}

std::vector<VdbGridInfo> inspectVdbFileUnchecked(const std::string& path);

namespace {
template <typename VecGridT>
void magnitudeRange(const VecGridT& g, VdbGridInfo* info) {
  info->background = double(g.background().length());
  for (auto it = g.tree().cbeginValueOn(); it; ++it) {
    const double m = double((*it).length());
    if (!info->hasMagnitude) info->minMagnitude = info->maxMagnitude = m;
    info->hasMagnitude = true;
    info->minMagnitude = std::min(info->minMagnitude, m);
    info->maxMagnitude = std::max(info->maxMagnitude, m);
  }
}
}  // namespace

std::vector<VdbGridInfo> inspectVdbFile(const std::string& path) {
  try {
    initVdb();
    checkVdbHeader(path, path);
    readInChildFirst(path, path, {"inspect", path}, [&] { inspectVdbFileUnchecked(path); });
    return inspectVdbFileUnchecked(path);
  } catch (const Error& e) {
    throw;
  } catch (const std::exception& e) {
    // OpenVDB's reading errors name neither the file nor the grid.
    fail(path, ": cannot read VDB file: ", cleanMessage(e.what()));
  }
}

std::vector<VdbGridInfo> inspectVdbFileUnchecked(const std::string& path) {
  initVdb();
  checkVdbHeader(path, path);
  openvdb::io::File file(path);
  try {
    file.open(false);
  } catch (const std::exception& e) {
    fail(path, ": cannot open VDB file: ", cleanMessage(e.what()));
  }
  std::vector<VdbGridInfo> out;
  // Grid by grid, so that an error names the grid it is in.
  std::vector<std::string> names;
  try {
    for (auto it = file.beginName(); it != file.endName(); ++it) names.push_back(it.gridName());
  } catch (const std::exception& e) {
    fail(path, ": cannot read the grid names: ", cleanMessage(e.what()));
  }
  std::vector<openvdb::GridBase::Ptr> grids;
  for (const std::string& name : names) {
    try {
      grids.push_back(file.readGrid(name));
    } catch (const std::exception& e) {
      fail(path, ": grid \"", cleanMessage(name), "\": ", cleanMessage(e.what()));
    }
  }
  file.close();
  for (const auto& g : grids) {
    VdbGridInfo info;
    info.name = g->getName();
    info.type = g->valueType();
    if (g->saveFloatAsHalf() && info.type == "float") info.type = "float (half on disk)";
    info.gridClass = openvdb::GridBase::gridClassToString(g->getGridClass());
    info.activeVoxels = g->activeVoxelCount();
    const openvdb::CoordBBox b = g->evalActiveVoxelBoundingBox();
    for (int a = 0; a < 3; ++a) {
      info.indexMin[a] = b.min()[a];
      info.indexMax[a] = b.max()[a];
    }
    const openvdb::Vec3d vs = g->voxelSize();
    info.voxelSize = Vec3(vs.x(), vs.y(), vs.z());
    if (!b.empty()) {
      const openvdb::BBoxd wb = g->transform().indexToWorld(b);
      info.worldMin = Vec3(wb.min().x(), wb.min().y(), wb.min().z());
      info.worldMax = Vec3(wb.max().x(), wb.max().y(), wb.max().z());
    }
    info.memoryBytes = g->memUsage();
    if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) {
      info.background = fg->background();
      if (info.activeVoxels) {
        auto mm = openvdb::tools::minMax(fg->tree());
        info.hasRange = true;
        info.minValue = mm.min();
        info.maxValue = mm.max();
      }
    } else if (auto dg = openvdb::gridPtrCast<openvdb::DoubleGrid>(g)) {
      info.background = dg->background();
      if (info.activeVoxels) {
        auto mm = openvdb::tools::minMax(dg->tree());
        info.hasRange = true;
        info.minValue = mm.min();
        info.maxValue = mm.max();
      }
    } else if (auto vs = openvdb::gridPtrCast<openvdb::Vec3SGrid>(g)) {
      magnitudeRange(*vs, &info);
    } else if (auto vd = openvdb::gridPtrCast<openvdb::Vec3DGrid>(g)) {
      magnitudeRange(*vd, &info);
    }
    out.push_back(info);
  }
  return out;
}

DenseGrid readVdbDense(const std::string& path, const std::string& gridName) {
  openvdb::GridBase::Ptr base = readGrid(path, gridName, path);
  openvdb::FloatGrid::Ptr g;
  if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(base))
    g = fg;
  else if (auto dg = openvdb::gridPtrCast<openvdb::DoubleGrid>(base))
    g = openvdb::FloatGrid::create(openvdb::FloatTree::Ptr(new openvdb::FloatTree(dg->tree())));
  else
    fail(path, ": grid \"", gridName, "\" is ", base->valueType(), ", expected a scalar grid");
  DenseGrid out;
  out.indexToWorld = affineFromVdb(base->transform(), path);
  openvdb::CoordBBox b;
  if (!g->tree().evalActiveVoxelBoundingBox(b)) return out;
  const size_t n = size_t(b.dim().x()) * b.dim().y() * b.dim().z();
  if (n > (size_t(1) << 31)) fail(path, ": grid \"", gridName, "\" is too large to read densely (", n, " voxels)");
  for (int a = 0; a < 3; ++a) {
    out.indexMin[a] = b.min()[a];
    out.dims[a] = b.dim()[a];
  }
  out.values.assign(n, 0.0f);
  auto acc = g->getConstAccessor();
  for (int z = 0; z < out.dims[2]; ++z)
    for (int y = 0; y < out.dims[1]; ++y)
      for (int x = 0; x < out.dims[0]; ++x) {
        const openvdb::Coord c(b.min().x() + x, b.min().y() + y, b.min().z() + z);
        out.values[(size_t(z) * out.dims[1] + y) * out.dims[0] + x] = acc.isValueOn(c) ? acc.getValue(c) : 0.0f;
      }
  return out;
}

void writeDenseAsVdb(const std::string& path, const std::string& gridName, const float* data, int nx, int ny, int nz,
                     double voxelSize, const Vec3& origin, bool saveAsHalf) {
  initVdb();
  auto grid = openvdb::FloatGrid::create(0.0f);
  auto acc = grid->getAccessor();
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const float v = data[(size_t(z) * ny + y) * nx + x];
        if (v != 0.0f) acc.setValue(openvdb::Coord(x, y, z), v);
      }
  grid->setName(gridName);
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto xf = openvdb::math::Transform::createLinearTransform(voxelSize);
  xf->postTranslate(openvdb::Vec3d(origin.x, origin.y, origin.z));
  grid->setTransform(xf);
  grid->setSaveFloatAsHalf(saveAsHalf);
  const std::string tmp = path + ".tmp";
  {
    openvdb::io::File f(tmp);
    f.write({grid});
    f.close();
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail(path, ": cannot rename temporary file");
}

int vdbReadChildMain(int argc, char** argv) {
  const std::string op = argc > 1 ? argv[1] : "";
  std::function<void()> read;
  if (op == "inspect" && argc == 3) {
    read = [&] { inspectVdbFileUnchecked(argv[2]); };
  } else if (op == "grid" && argc == 5) {
    read = [&] { readGridUnchecked(argv[2], argv[3], argv[4]); };
  } else {
    std::fprintf(stderr, "usage: murk-vdb-read inspect FILE | grid FILE GRID WHERE\n");
    return 64;
  }
  initVdb();
  std::string msg;
  const int code = readReporting(read, &msg);
  if (code == 1) std::fwrite(msg.data(), 1, std::min<size_t>(msg.size(), 2000), stdout);
  std::fflush(stdout);
  return code;
}

}  // namespace murk
