// Sparse VDB-indexed photon map.
//
// Build: every photon gets the cell floor(p / cellSize); photons are sorted by
// (cell, original index) in "leaf-major" order (the 8^3 block of the cell
// first, then the voxel offset inside the block), so the cells of one VDB leaf
// are contiguous and a LeafNode can be filled and handed to the tree in one
// go. The sort key is a packed 64-bit integer sorted by a stable LSD radix
// sort (a comparison sort gives the same order when the cells span too many
// blocks to pack); the order is a strict total order, so it cannot depend on
// threads.
//
// Queries walk the tree top-down over a box of cells, descending only into
// occupied children whose distance lower bound is within the current search
// bound, and reading occupied cells from the leaf masks a row (8 bits) at a
// time. k-NN visits Chebyshev shells of cells around the query cell (in bands
// that widen once shells get large) and stops when nothing outside the shells
// visited so far can be nearer than the current k-th candidate. No ValueAccessor
// is used, so concurrent const queries share no mutable state.
#include "photons/photon_map.h"

#include <openvdb/tree/Tree.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "core/error.h"

namespace murk {

namespace {

using CellTree = openvdb::tree::Tree4<int32_t, 5, 4, 3>::Type;  // value = cell id
using RootT = CellTree::RootNodeType;
using UpperT = RootT::ChildNodeType;   // 4096^3 cells
using LeafT = CellTree::LeafNodeType;  // 8^3 cells
using openvdb::Coord;
using openvdb::CoordBBox;

// Cell coordinates stay within +-2^30 so that Coord arithmetic (node origins,
// +-1 neighbours) never overflows int32.
constexpr double kMaxCell = double(1 << 30);

// Cell-space coordinate of a position. Build and queries use this same
// expression, so a photon stored in cell i has i <= cellSpace(p) < i + 1.
inline double cellSpace(float p, double h) { return double(p) / h; }

inline Coord cellOf(const Photon& ph, double h) {
  return Coord(int32_t(std::floor(cellSpace(ph.p[0], h))), int32_t(std::floor(cellSpace(ph.p[1], h))),
               int32_t(std::floor(cellSpace(ph.p[2], h))));
}

// Squared distance as the brute-force reference in the tests computes it.
inline double distance2(const Photon& ph, const Vec3& x) {
  const double dx = double(ph.p[0]) - x.x, dy = double(ph.p[1]) - x.y, dz = double(ph.p[2]) - x.z;
  return dx * dx + dy * dy + dz * dz;
}

int bitWidth(uint64_t v) {
  int b = 0;
  while (v) ++b, v >>= 1;
  return b;
}

// Stable LSD radix sort of (keys, vals) by the low `bits` bits of the keys.
void radixSort(std::vector<uint64_t>& keys, std::vector<uint32_t>& vals, int bits) {
  const size_t n = keys.size();
  const int passes = std::max(1, (bits + 10) / 11);
  const int digit = (bits + passes - 1) / passes;
  const size_t radix = size_t(1) << digit;
  const uint64_t mask = radix - 1;
  std::vector<size_t> hist(size_t(passes) * radix, 0);
  for (uint64_t k : keys)
    for (int p = 0; p < passes; ++p) ++hist[p * radix + ((k >> (p * digit)) & mask)];
  std::vector<uint64_t> keys2(n);
  std::vector<uint32_t> vals2(n);
  for (int p = 0; p < passes; ++p) {
    size_t* h = &hist[p * radix];
    if (std::any_of(h, h + radix, [n](size_t c) { return c == n; })) continue;  // one bucket: identity
    size_t sum = 0;  // exclusive prefix sums: first slot of each digit
    for (size_t d = 0; d < radix; ++d) {
      const size_t c = h[d];
      h[d] = sum;
      sum += c;
    }
    for (size_t i = 0; i < n; ++i) {
      const size_t dst = h[(keys[i] >> (p * digit)) & mask]++;
      keys2[dst] = keys[i];
      vals2[dst] = vals[i];
    }
    keys.swap(keys2);
    vals.swap(vals2);
  }
}

// The permutation that sorts photons by (leaf block, voxel offset in the
// block, original index), with lo8 the 8-aligned minimum cell.
std::vector<uint32_t> cellOrder(const std::vector<Photon>& photons, double h, const Coord& lo8, const Coord& hi) {
  const size_t n = photons.size();
  std::vector<uint32_t> order(n);
  int bits[3];
  for (int a = 0; a < 3; ++a) bits[a] = bitWidth(uint64_t(int64_t(hi[a]) - lo8[a]) >> 3);
  if (bits[0] + bits[1] + bits[2] + 9 <= 64) {
    // Packed key: leaf x | leaf y | leaf z | 9-bit voxel offset (x-major, as in LeafNode).
    std::vector<uint64_t> keys(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) {
        const Coord c = cellOf(photons[i], h);
        uint64_t key = 0;
        for (int a = 0; a < 3; ++a) key = (key << bits[a]) | (uint64_t(int64_t(c[a]) - lo8[a]) >> 3);
        keys[i] = (key << 9) | LeafT::coordToOffset(c);
        order[i] = uint32_t(i);
      }
    });
    radixSort(keys, order, bits[0] + bits[1] + bits[2] + 9);
    return order;
  }
  // Cells spanning more than 2^55 leaf blocks: same order by comparison sort.
  struct Item {
    std::array<int32_t, 4> key;  // leaf block x, y, z (floored), voxel offset
    uint32_t index;
  };
  std::vector<Item> items(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Coord c = cellOf(photons[i], h);
      items[i] = {{c[0] >> 3, c[1] >> 3, c[2] >> 3, int32_t(LeafT::coordToOffset(c))}, uint32_t(i)};
    }
  });
  std::sort(items.begin(), items.end(),
            [](const Item& a, const Item& b) { return a.key != b.key ? a.key < b.key : a.index < b.index; });
  for (size_t i = 0; i < n; ++i) order[i] = items[i].index;
  return order;
}

using Candidate = std::pair<double, uint32_t>;  // (squared distance, photon index): a total order

}  // namespace

uint32_t encodeOctahedral(const Vec3& n) {
  const double l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  if (!(l1 > 0) || !std::isfinite(l1)) return 0;
  double x = n.x / l1, y = n.y / l1;
  if (n.z < 0) {  // fold the lower hemisphere over the diagonals
    const double fx = (1 - std::abs(y)) * (x >= 0 ? 1 : -1), fy = (1 - std::abs(x)) * (y >= 0 ? 1 : -1);
    x = fx, y = fy;
  }
  auto q = [](double v) { return uint32_t(std::lround(clamp((v + 1) / 2, 0.0, 1.0) * 65535)); };
  return (q(x) << 16) | q(y);
}

Vec3 decodeOctahedral(uint32_t v) {
  const double x = -1 + 2 * double(v >> 16) / 65535, y = -1 + 2 * double(v & 0xffff) / 65535;
  Vec3 n(x, y, 1 - std::abs(x) - std::abs(y));
  if (n.z < 0) {
    const double fx = (1 - std::abs(y)) * (x >= 0 ? 1 : -1), fy = (1 - std::abs(x)) * (y >= 0 ? 1 : -1);
    n.x = fx, n.y = fy;
  }
  return normalize(n);
}

struct PhotonMap::Index {
  CellTree tree{-1};                // active voxel = occupied cell, value = cell id
  std::vector<uint32_t> cellStart;  // cell id -> first photon; cellStart[id + 1] ends it
  CoordBBox bbox;                   // occupied cells
  double maxAbsCell = 0;            // largest |cell coordinate|, for rounding slack
};

namespace {

// One query: the query point in cell units, the candidates found so far and
// the search bound (squared world distance) they imply. Every distance lower
// bound is shrunk by a rounding slack so pruning never loses a photon that the
// exact distance test would accept.
class Search {
 public:
  // k == 0: collect everything within r2 (radius query); else keep the k best.
  Search(const CellTree& tree, const std::vector<uint32_t>& cellStart, const std::vector<Photon>& photons,
         const Vec3& x, double h, double r2, size_t k, double maxAbsCell)
      : tree_(tree),
        cellStart_(cellStart),
        photons_(photons),
        x_(x),
        r2_(r2),
        bound2_(r2),
        k_(k),
        h_(h),
        scale_(h * h * (1 - 1e-12)) {
    for (int a = 0; a < 3; ++a) {
      u_[a] = x[a] / h;
      // (u_photon - u_query) differs from the exact difference by a few ulps of
      // the coordinates involved.
      slack_[a] = 1e-15 * (std::abs(u_[a]) + maxAbsCell + 2);
    }
    if (k_) candidates_.reserve(k_);
  }

  double u(int a) const { return u_[a]; }
  double slack(int a) const { return slack_[a]; }
  double bound2() const { return bound2_; }
  // Squared world distance corresponding to a cell-space gap (a lower bound).
  double toWorld2(double gapCells2) const { return gapCells2 * scale_; }

  // The cells [lo, hi] that can hold a photon within the current bound,
  // intersected with `box`. Returns false if there are none.
  bool clip(const CoordBBox& box, int64_t lo[3], int64_t hi[3]) const {
    const double rc = std::isfinite(bound2_) ? std::sqrt(bound2_) / h_ * (1 + 1e-12) : kInfinity;
    for (int a = 0; a < 3; ++a) {
      const double bl = box.min()[a], bh = box.max()[a];
      const double l = clamp(std::floor(u_[a] - rc - slack_[a]), bl, bh + 1);
      const double r = clamp(std::floor(u_[a] + rc + slack_[a]), bl - 1, bh);
      lo[a] = std::max(lo[a], int64_t(l));
      hi[a] = std::min(hi[a], int64_t(r));
      if (lo[a] > hi[a]) return false;
    }
    return true;
  }

  // Visits every occupied cell in `region` that is not in `skip` and may hold
  // a photon within the bound.
  void visit(const CoordBBox& region, const CoordBBox& skip) {
    const RootT& root = tree_.root();
    constexpr int32_t kDim = UpperT::DIM;
    int64_t count = 1;
    Coord o0, o1;
    for (int a = 0; a < 3; ++a) {
      o0[a] = region.min()[a] & ~(kDim - 1);
      o1[a] = region.max()[a] & ~(kDim - 1);
      count *= (int64_t(o1[a]) - o0[a]) / kDim + 1;
    }
    if (count <= int64_t(root.getTableSize())) {  // probe the few top nodes the region touches
      for (int32_t x = o0[0]; x <= o1[0]; x += kDim)
        for (int32_t y = o0[1]; y <= o1[1]; y += kDim)
          for (int32_t z = o0[2]; z <= o1[2]; z += kDim)
            if (const UpperT* node = root.probeConstNode<UpperT>(Coord(x, y, z))) visitInternal(*node, region, skip);
    } else {
      for (auto it = root.cbeginChildOn(); it; ++it) visitInternal(*it, region, skip);
    }
  }

  // Candidates sorted by (distance, index).
  std::vector<Candidate>& sorted() {
    if (k_)
      std::sort_heap(candidates_.begin(), candidates_.end());
    else
      std::sort(candidates_.begin(), candidates_.end());
    return candidates_;
  }

 private:
  double gap(int a, int32_t lo, int32_t hi) const {  // cells, along axis a, to cells [lo, hi]
    const double g = std::max(double(lo) - u_[a], u_[a] - (double(hi) + 1.0));
    return std::max(0.0, g - slack_[a]);
  }

  template <typename NodeT>
  void visitInternal(const NodeT& node, const CoordBBox& region, const CoordBBox& skip) {
    constexpr int32_t kShift = NodeT::ChildNodeType::TOTAL, kLog2 = NodeT::LOG2DIM;
    const Coord& o = node.origin();
    int32_t lo[3], hi[3];  // child slots touched by the region
    for (int a = 0; a < 3; ++a) {
      const int32_t c0 = std::max(region.min()[a], o[a]);
      const int32_t c1 = std::min(region.max()[a], o[a] + int32_t(NodeT::DIM) - 1);
      if (c0 > c1) return;
      lo[a] = (c0 - o[a]) >> kShift;
      hi[a] = (c1 - o[a]) >> kShift;
    }
    const int64_t slots = int64_t(hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1);
    if (slots <= 64) {
      for (int32_t i = lo[0]; i <= hi[0]; ++i)
        for (int32_t j = lo[1]; j <= hi[1]; ++j)
          for (int32_t k = lo[2]; k <= hi[2]; ++k) {
            const openvdb::Index n = (openvdb::Index(i) << 2 * kLog2) + (openvdb::Index(j) << kLog2) + k;
            if (node.isChildMaskOn(n)) visitChild(node, n, i, j, k, region, skip);
          }
      return;
    }
    // A large region (a wide shell, a far query): walk the occupied children
    // only, rather than every slot.
    constexpr int32_t kMask = (1 << kLog2) - 1;
    for (auto it = node.getChildMask().beginOn(); it; ++it) {
      const openvdb::Index n = it.pos();
      const int32_t i = int32_t(n >> 2 * kLog2), j = int32_t(n >> kLog2) & kMask, k = int32_t(n) & kMask;
      if (lo[0] <= i && i <= hi[0] && lo[1] <= j && j <= hi[1] && lo[2] <= k && k <= hi[2])
        visitChild(node, n, i, j, k, region, skip);
    }
  }

  // Child n = (i, j, k) of an internal node: pruned if already visited or too far.
  template <typename NodeT>
  void visitChild(const NodeT& node, openvdb::Index n, int32_t i, int32_t j, int32_t k, const CoordBBox& region,
                  const CoordBBox& skip) {
    using ChildT = typename NodeT::ChildNodeType;
    constexpr int32_t kShift = ChildT::TOTAL, kLast = (1 << kShift) - 1;
    const Coord o = node.origin().offsetBy(i << kShift, j << kShift, k << kShift);
    const Coord cmin = Coord::maxComponent(region.min(), o);
    const Coord cmax = Coord::minComponent(region.max(), o.offsetBy(kLast));
    if (skip.isInside(CoordBBox(cmin, cmax))) return;
    const double g2 = sqr(gap(0, cmin[0], cmax[0])) + sqr(gap(1, cmin[1], cmax[1])) + sqr(gap(2, cmin[2], cmax[2]));
    if (toWorld2(g2) > bound2_) return;
    const ChildT& child = *node.getTable()[n].getChild();
    if constexpr (ChildT::LEVEL == 0)
      visitLeaf(child, cmin, cmax, skip);
    else
      visitInternal(child, region, skip);
  }

  static uint32_t bitRange(int32_t a, int32_t b) {  // bits a..b of a byte, empty if a > b
    if (a > b) return 0;
    return ((2u << b) - 1) & ~((1u << a) - 1);
  }

  // lo, hi: the part of the region inside this leaf.
  void visitLeaf(const LeafT& leaf, const Coord& lo, const Coord& hi, const CoordBBox& skip) {
    const Coord& o = leaf.origin();
    double g2[3][8];
    for (int a = 0; a < 3; ++a)
      for (int32_t c = lo[a]; c <= hi[a]; ++c) g2[a][c - o[a]] = sqr(gap(a, c, c));
    const uint32_t zRange = bitRange(lo[2] - o[2], hi[2] - o[2]);
    const uint32_t zSkip =
        skip.empty() ? 0u : bitRange(std::max(skip.min()[2], lo[2]) - o[2], std::min(skip.max()[2], hi[2]) - o[2]);
    const auto& mask = leaf.getValueMask();
    for (int32_t x = lo[0]; x <= hi[0]; ++x) {
      const uint64_t word = mask.getWord<uint64_t>(x - o[0]);  // the 8x8 (y, z) slab at x
      if (!word) continue;
      const bool xSkip = skip.min()[0] <= x && x <= skip.max()[0];
      for (int32_t y = lo[1]; y <= hi[1]; ++y) {
        uint32_t row = uint32_t(word >> ((y - o[1]) * 8)) & zRange;
        if (xSkip && skip.min()[1] <= y && y <= skip.max()[1]) row &= ~zSkip;
        const double gxy = g2[0][x - o[0]] + g2[1][y - o[1]];
        const openvdb::Index base = (openvdb::Index(x - o[0]) << 6) | (openvdb::Index(y - o[1]) << 3);
        while (row) {
          const int z = __builtin_ctz(row);
          row &= row - 1;
          if (toWorld2(gxy + g2[2][z]) > bound2_) continue;
          visitCell(uint32_t(leaf.getValue(base | openvdb::Index(z))));
        }
      }
    }
  }

  void visitCell(uint32_t id) {
    const uint32_t end = cellStart_[id + 1];
    for (uint32_t i = cellStart_[id]; i < end; ++i) {
      const double d2 = distance2(photons_[i], x_);
      if (d2 > bound2_) continue;
      if (!k_) {
        candidates_.emplace_back(d2, i);
      } else if (candidates_.size() < k_) {
        candidates_.emplace_back(d2, i);
        std::push_heap(candidates_.begin(), candidates_.end());
        if (candidates_.size() == k_) bound2_ = std::min(r2_, candidates_.front().first);
      } else if (Candidate(d2, i) < candidates_.front()) {
        replaceTop(Candidate(d2, i));
        bound2_ = std::min(r2_, candidates_.front().first);
      }
    }
  }

  // Replaces the largest candidate: one sift-down instead of pop + push
  // (the std:: heap layout, so std::sort_heap still applies).
  void replaceTop(const Candidate& c) {
    Candidate* h = candidates_.data();
    const size_t n = candidates_.size();
    size_t i = 0;
    for (size_t child = 1; child < n; child = 2 * i + 1) {
      if (child + 1 < n && h[child] < h[child + 1]) ++child;
      if (!(c < h[child])) break;
      h[i] = h[child];
      i = child;
    }
    h[i] = c;
  }

  const CellTree& tree_;
  const std::vector<uint32_t>& cellStart_;
  const std::vector<Photon>& photons_;
  const Vec3 x_;
  const double r2_;
  double bound2_;  // r2, or the k-th candidate once there are k
  const size_t k_;
  const double h_, scale_;
  double u_[3], slack_[3];
  std::vector<Candidate> candidates_;  // max-heap when k_ > 0
};

void emit(const std::vector<Candidate>& c, Neighbors* out) {
  out->index.resize(c.size());
  out->dist2.resize(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    out->index[i] = c[i].second;
    out->dist2[i] = float(c[i].first);
  }
}

CoordBBox toBox(const int64_t lo[3], const int64_t hi[3]) {
  return CoordBBox(Coord(int32_t(lo[0]), int32_t(lo[1]), int32_t(lo[2])),
                   Coord(int32_t(hi[0]), int32_t(hi[1]), int32_t(hi[2])));
}

}  // namespace

PhotonMap::PhotonMap() = default;
PhotonMap::~PhotonMap() = default;
PhotonMap::PhotonMap(PhotonMap&&) noexcept = default;
PhotonMap& PhotonMap::operator=(PhotonMap&&) noexcept = default;

void PhotonMap::build(std::vector<Photon> photons, double cellSize) {
  if (!(cellSize > 0) || !std::isfinite(cellSize))
    fail("PhotonMap: the cell size must be positive and finite, got ", cellSize);
  photons_.clear();
  index_.reset();
  cellSize_ = cellSize;
  const double h = cellSize;

  // Photons with a NaN or infinite position cannot be placed in a cell; they
  // are dropped (a renderer bug elsewhere should not crash the gather).
  photons.erase(std::remove_if(photons.begin(), photons.end(),
                               [](const Photon& ph) {
                                 return !std::isfinite(ph.p[0]) || !std::isfinite(ph.p[1]) || !std::isfinite(ph.p[2]);
                               }),
                photons.end());
  auto index = std::make_unique<Index>();
  const size_t n = photons.size();
  if (n == 0) {
    index->cellStart = {0};
    index_ = std::move(index);
    return;
  }
  if (n >= std::numeric_limits<uint32_t>::max()) fail("PhotonMap: ", n, " photons; at most 2^32 - 2 can be indexed");

  // Bounding box of the cells, in cell units.
  using Range = std::array<double, 6>;  // lo xyz, hi xyz
  const Range init{kInfinity, kInfinity, kInfinity, -kInfinity, -kInfinity, -kInfinity};
  const Range range = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, n), init,
      [&](const tbb::blocked_range<size_t>& r, Range acc) {
        for (size_t i = r.begin(); i != r.end(); ++i)
          for (int a = 0; a < 3; ++a) {
            const double c = std::floor(cellSpace(photons[i].p[a], h));
            acc[a] = std::min(acc[a], c);
            acc[3 + a] = std::max(acc[3 + a], c);
          }
        return acc;
      },
      [](Range a, const Range& b) {
        for (int i = 0; i < 3; ++i) a[i] = std::min(a[i], b[i]), a[3 + i] = std::max(a[3 + i], b[3 + i]);
        return a;
      });
  for (int a = 0; a < 3; ++a)
    if (range[a] < -kMaxCell || range[3 + a] >= kMaxCell)
      fail("PhotonMap: cell size ", h, " is too small for photon positions up to ",
           std::max(std::abs(range[a]), std::abs(range[3 + a])) * h, " (more than 2^30 cells from the origin)");
  const Coord lo{int32_t(range[0]), int32_t(range[1]), int32_t(range[2])};
  const Coord hi{int32_t(range[3]), int32_t(range[4]), int32_t(range[5])};
  index->bbox = CoordBBox(lo, hi);
  for (int a = 0; a < 3; ++a)
    index->maxAbsCell = std::max({index->maxAbsCell, std::abs(range[a]), std::abs(range[3 + a])});

  {
    const std::vector<uint32_t> order = cellOrder(photons, h, lo & ~int32_t(LeafT::DIM - 1), hi);
    photons_.resize(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) photons_[i] = photons[order[i]];
    });
  }
  photons = std::vector<Photon>();

  // Cell ranges and the tree. Cells of one leaf are consecutive in the sorted
  // array, so each leaf is completed before the next one starts.
  std::unique_ptr<LeafT> leaf;
  Coord prev;
  for (size_t i = 0; i < n; ++i) {
    const Coord c = cellOf(photons_[i], h);
    if (i > 0 && c == prev) continue;
    prev = c;
    const size_t id = index->cellStart.size();
    MURK_CHECK(id < size_t(std::numeric_limits<int32_t>::max()), "too many cells");
    index->cellStart.push_back(uint32_t(i));
    const Coord origin = c & ~int32_t(LeafT::DIM - 1);
    if (!leaf || leaf->origin() != origin) {
      if (leaf) index->tree.addLeaf(leaf.release());
      leaf = std::make_unique<LeafT>(origin, -1, false);
    }
    leaf->setValueOn(LeafT::coordToOffset(c), int32_t(id));
  }
  index->tree.addLeaf(leaf.release());
  index->cellStart.push_back(uint32_t(n));
  index->cellStart.shrink_to_fit();
  index_ = std::move(index);
}

void PhotonMap::knn(const Vec3& x, int k, double maxRadius, Neighbors* out) const {
  out->clear();
  if (k <= 0 || !(maxRadius > 0) || photons_.empty() || !index_ || !isFinite(x)) return;
  const Index& ix = *index_;
  Search search(ix.tree, ix.cellStart, photons_, x, cellSize_, maxRadius * maxRadius,
                std::min(size_t(k), photons_.size()), ix.maxAbsCell);
  const CoordBBox& bb = ix.bbox;

  // Centre cell, clamped so that it stays an exact integer for far queries
  // (shells then just start far out; the distance bounds use the true point).
  int64_t c[3], s0 = 0, sMax = 0;
  for (int a = 0; a < 3; ++a) {
    c[a] =
        int64_t(clamp(std::floor(search.u(a)), double(bb.min()[a]) - kMaxCell * 2, double(bb.max()[a]) + kMaxCell * 2));
    s0 = std::max({s0, bb.min()[a] - c[a], c[a] - bb.max()[a]});
    sMax = std::max({sMax, c[a] - bb.min()[a], bb.max()[a] - c[a]});
  }
  // Shells s0..sMax of Chebyshev distance s from c, visited in bands [s, e];
  // single shells first, then bands growing by half so that empty space
  // costs O(log) walks.
  for (int64_t s = s0; s <= sMax;) {
    CoordBBox skip;  // the cube of shells < s, already visited
    if (s > 0) {
      // Nothing outside that cube is nearer than its nearest face.
      double g = kInfinity;
      for (int a = 0; a < 3; ++a) g = std::min({g, search.u(a) - double(c[a] - s + 1), double(c[a] + s) - search.u(a)});
      g -= std::max({search.slack(0), search.slack(1), search.slack(2)});
      if (g > 0 && search.toWorld2(g * g) > search.bound2()) break;
      int64_t lo[3], hi[3];
      for (int a = 0; a < 3; ++a) lo[a] = c[a] - s + 1, hi[a] = c[a] + s - 1;
      if (search.clip(bb, lo, hi)) skip = toBox(lo, hi);
    }
    const int64_t e = s < 4 ? s : s + s / 2;
    int64_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = c[a] - e, hi[a] = c[a] + e;
    if (search.clip(bb, lo, hi)) search.visit(toBox(lo, hi), skip);
    s = e + 1;
  }
  emit(search.sorted(), out);
}

void PhotonMap::radius(const Vec3& x, double r, Neighbors* out) const {
  out->clear();
  if (!(r > 0) || photons_.empty() || !index_ || !isFinite(x)) return;
  const Index& ix = *index_;
  Search search(ix.tree, ix.cellStart, photons_, x, cellSize_, r * r, 0, ix.maxAbsCell);
  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) lo[a] = std::numeric_limits<int64_t>::min(), hi[a] = std::numeric_limits<int64_t>::max();
  if (search.clip(ix.bbox, lo, hi)) search.visit(toBox(lo, hi), CoordBBox());
  emit(search.sorted(), out);
}

size_t PhotonMap::cellCount() const { return index_ && !index_->cellStart.empty() ? index_->cellStart.size() - 1 : 0; }

size_t PhotonMap::memoryBytes() const {
  size_t bytes = photons_.capacity() * sizeof(Photon);
  if (index_)
    bytes += sizeof(Index) + index_->cellStart.capacity() * sizeof(uint32_t) + size_t(index_->tree.memUsage());
  return bytes;
}

}  // namespace murk
