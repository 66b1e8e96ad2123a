// Photon map benchmark: murk's VDB-indexed PhotonMap against a nanoflann
// kd-tree (KDTreeSingleIndexAdaptor, L2_Simple, leaf size 10) on the same
// clustered, cloud-like photons and the same queries, single-threaded.
//
// Both compute distances the same way (float positions widened to double), so
// their answers must agree exactly; a sample of queries is checked and the
// program aborts on any difference. Prints a markdown table to stdout.
//
//   bench_photon_map [--quick]
#include <tbb/global_control.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "core/rng.h"
#include "photons/photon_map.h"

using namespace murk;

namespace {

using Clock = std::chrono::steady_clock;

double seconds(const std::function<void()>& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string machine() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown cpu";
}

double gaussian(RNG& rng) {  // Box-Muller
  const double u1 = std::max(rng.uniform(), 1e-300), u2 = rng.uniform();
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
}

// A cloud bank: 40 clouds in a slab, each made of 25 gaussian puffs of widely
// varying size, plus 5% of photons spread through the slab (thin haze).
std::vector<Photon> cloudPhotons(size_t n, uint64_t seed) {
  RNG rng(seed);
  struct Puff {
    Vec3 c;
    double sigma;
  };
  std::vector<Puff> puffs;
  for (int cloud = 0; cloud < 40; ++cloud) {
    const Vec3 c(rng.uniform(), 0.3 + 0.2 * rng.uniform(), rng.uniform());
    for (int p = 0; p < 25; ++p)
      puffs.push_back({c + Vec3(gaussian(rng), 0.4 * gaussian(rng), gaussian(rng)) * 0.04,
                       0.005 * std::exp(1.2 * rng.uniform() * 1.5)});
  }
  std::vector<Photon> v(n);
  for (Photon& ph : v) {
    Vec3 p;
    if (rng.uniform() < 0.05) {
      p = Vec3(rng.uniform(), 0.25 + 0.3 * rng.uniform(), rng.uniform());
    } else {
      const Puff& f = puffs[rng.uniformInt(uint32_t(puffs.size()))];
      p = f.c + Vec3(gaussian(rng), gaussian(rng), gaussian(rng)) * f.sigma;
    }
    ph = Photon{{float(p.x), float(p.y), float(p.z)}, {1, 1, 1}, {0, 0, 1}};
  }
  return v;
}

// Where a renderer gathers: mostly near photons (jittered by the radius),
// some anywhere in the slab, including empty space.
std::vector<Vec3> queryPoints(const std::vector<Photon>& photons, size_t n, double jitter, uint64_t seed) {
  RNG rng(seed);
  std::vector<Vec3> q(n);
  for (Vec3& x : q) {
    if (rng.uniform() < 0.1) {
      x = Vec3(rng.uniform(), 0.2 + 0.4 * rng.uniform(), rng.uniform());
    } else {
      x = photons[rng.uniformInt(uint32_t(photons.size()))].position() +
          Vec3(gaussian(rng), gaussian(rng), gaussian(rng)) * jitter;
    }
  }
  return q;
}

// nanoflann dataset adaptor over the photons; coordinates widened to double
// exactly as PhotonMap does, so both compute bit-identical distances.
struct PhotonCloud {
  const std::vector<Photon>* photons;
  size_t kdtree_get_point_count() const { return photons->size(); }
  double kdtree_get_pt(uint32_t i, size_t dim) const { return (*photons)[i].p[dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PhotonCloud, double>,
                                                   PhotonCloud, 3, uint32_t>;

// nanoflann's KNNResultSet with the search bound starting at the max radius
// (a k-NN gather with a radius cap, as photon mapping does). nanoflann keeps
// points with dist < worstDist(), hence the nextafter for "<= r".
class KnnWithinRadius {
 public:
  using DistanceType = double;
  using IndexType = uint32_t;
  KnnWithinRadius(size_t k, double r2, uint32_t* idx, double* d2)
      : idx_(idx), d2_(d2), k_(k), bound_(std::nextafter(r2, kInfinity)) {
    d2_[k_ - 1] = bound_;
  }
  size_t size() const { return count_; }
  bool full() const { return count_ == k_; }
  double worstDist() const { return d2_[k_ - 1]; }
  bool addPoint(double dist, uint32_t index) {  // insertion, as in nanoflann::KNNResultSet
    size_t i = count_;
    for (; i > 0 && d2_[i - 1] > dist; --i)
      if (i < k_) d2_[i] = d2_[i - 1], idx_[i] = idx_[i - 1];
    if (i < k_) d2_[i] = dist, idx_[i] = index;
    if (count_ < k_) ++count_;
    return true;
  }

 private:
  uint32_t* idx_;
  double* d2_;
  size_t k_, count_ = 0;
  double bound_;
};

size_t kdKnn(const KdTree& tree, const Vec3& x, size_t k, double r2, std::vector<uint32_t>& idx,
             std::vector<double>& d2) {
  KnnWithinRadius result(k, r2, idx.data(), d2.data());
  const double q[3] = {x.x, x.y, x.z};
  tree.findNeighbors(result, q, nanoflann::SearchParams());
  return result.size();
}

size_t kdRadius(const KdTree& tree, const Vec3& x, double r2, std::vector<std::pair<uint32_t, double>>& out) {
  const double q[3] = {x.x, x.y, x.z};
  return tree.radiusSearch(q, std::nextafter(r2, kInfinity), out, nanoflann::SearchParams(32, 0, true));
}

double distance2(const Photon& ph, const Vec3& x) {  // as PhotonMap computes it
  const double dx = double(ph.p[0]) - x.x, dy = double(ph.p[1]) - x.y, dz = double(ph.p[2]) - x.z;
  return dx * dx + dy * dy + dz * dz;
}

// Same distances in the same order and the same photons, except that among
// photons tied at the cut-off distance either may be kept (nanoflann breaks
// ties arbitrarily, PhotonMap by index).
bool sameSets(std::vector<std::pair<double, uint32_t>> a, std::vector<std::pair<double, uint32_t>> b, bool truncated) {
  if (a.size() != b.size()) return false;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].first != b[i].first) return false;
    if (a[i].second != b[i].second && !(truncated && a[i].first == a.back().first)) return false;
  }
  return true;
}

struct Row {
  size_t n = 0;
  double radius = 0, buildMurk = 0, buildKd = 0, knnMurk = 0, knnKd = 0, radMurk = 0, radKd = 0;
  double knnFound = 0, radFound = 0;
  size_t memMurk = 0, memKd = 0;
};

Row run(size_t n, size_t nq, int reps, int k) {
  Row row;
  row.n = n;
  const std::vector<Photon> input = cloudPhotons(n, 1000 + n);

  // The gather radius: the 75th percentile of the distance to the k-th photon
  // seen from photons, so gathers near photons are mostly limited by k and
  // those in thin regions by the radius. Cell size = radius.
  {
    const PhotonCloud cloud{&input};
    KdTree probe(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    std::vector<double> kth;
    std::vector<uint32_t> idx(k);
    std::vector<double> d2(k);
    for (const Vec3& x : queryPoints(input, 2001, 0.0, 7)) {
      kdKnn(probe, x, k, kInfinity, idx, d2);
      kth.push_back(std::sqrt(d2[k - 1]));
    }
    std::sort(kth.begin(), kth.end());
    row.radius = kth[kth.size() * 3 / 4];
  }
  const double r = row.radius, r2 = r * r;
  const std::vector<Vec3> qs = queryPoints(input, nq, r, 11);

  // Build: medians over repetitions, the two interleaved so that changes in
  // machine load hit both alike. PhotonMap::build consumes its input, so each
  // repetition gets a fresh copy (not timed).
  PhotonMap map;
  std::vector<double> tm, tk;
  const PhotonCloud original{&input};
  for (int i = 0; i < reps; ++i) {
    std::vector<Photon> copy = input;
    PhotonMap m;
    tm.push_back(seconds([&] { m.build(std::move(copy), r); }));
    if (i == reps - 1) map = std::move(m);
    tk.push_back(seconds([&] { KdTree t(3, original, nanoflann::KDTreeSingleIndexAdaptorParams(10)); }));
  }
  row.buildMurk = median(tm);
  row.buildKd = median(tk);

  // Queries run on a kd-tree over the map's (cell-sorted) photon order, so the
  // indices agree; that order is also the more cache-friendly one for it.
  const PhotonCloud sorted{&map.photons()};
  KdTree kd(3, sorted, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  row.memMurk = map.memoryBytes() - map.photons().capacity() * sizeof(Photon);
  row.memKd = kd.usedMemory(kd);

  // Agreement on a sample before timing anything.
  Neighbors nb;
  std::vector<uint32_t> idx(k);
  std::vector<double> d2(k);
  std::vector<std::pair<uint32_t, double>> rad;
  for (size_t i = 0; i < std::min<size_t>(nq, 3000); ++i) {
    const Vec3& x = qs[i * (nq / std::min<size_t>(nq, 3000))];
    std::vector<std::pair<double, uint32_t>> a, b;
    map.knn(x, k, r, &nb);
    for (uint32_t j : nb.index) a.emplace_back(distance2(map[j], x), j);
    const size_t m = kdKnn(kd, x, k, r2, idx, d2);
    for (size_t j = 0; j < m; ++j) b.emplace_back(d2[j], idx[j]);
    bool ok = sameSets(a, b, m == size_t(k));
    map.radius(x, r, &nb);
    kdRadius(kd, x, r2, rad);
    a.clear(), b.clear();
    for (uint32_t j : nb.index) a.emplace_back(distance2(map[j], x), j);
    for (const auto& [j, d] : rad) b.emplace_back(d, j);
    ok = ok && sameSets(a, b, false);
    if (!ok) {
      std::fprintf(stderr, "MISMATCH at query %zu (%g %g %g), n = %zu: PhotonMap and nanoflann disagree\n", i, x.x, x.y,
                   x.z, n);
      std::abort();
    }
  }

  // Queries: total times, run in interleaved blocks for the same reason.
  constexpr size_t kBlocks = 10;
  size_t knnMurk = 0, knnKd = 0, radMurk = 0, radKd = 0;
  for (size_t b = 0; b < kBlocks; ++b) {
    const Vec3* q0 = qs.data() + b * nq / kBlocks;
    const Vec3* q1 = qs.data() + (b + 1) * nq / kBlocks;
    row.knnMurk += seconds([&] {
      for (const Vec3* x = q0; x != q1; ++x) map.knn(*x, k, r, &nb), knnMurk += nb.size();
    });
    row.knnKd += seconds([&] {
      for (const Vec3* x = q0; x != q1; ++x) knnKd += kdKnn(kd, *x, k, r2, idx, d2);
    });
    row.radMurk += seconds([&] {
      for (const Vec3* x = q0; x != q1; ++x) map.radius(*x, r, &nb), radMurk += nb.size();
    });
    row.radKd += seconds([&] {
      for (const Vec3* x = q0; x != q1; ++x) radKd += kdRadius(kd, *x, r2, rad);
    });
  }
  if (knnMurk != knnKd || radMurk != radKd) {  // the same work on both sides
    std::fprintf(stderr, "MISMATCH in neighbour counts, n = %zu\n", n);
    std::abort();
  }
  row.knnFound = double(knnMurk) / nq;
  row.radFound = double(radMurk) / nq;
  return row;
}

std::string millis(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 0.1 ? "%.1f" : "%.0f", s * 1e3);
  return buf;
}

std::string ratio(double a, double b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", a / b);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  // Single-threaded throughout: PhotonMap::build would otherwise use TBB.
  tbb::global_control oneThread(tbb::global_control::max_allowed_parallelism, 1);
  const int k = 50, reps = 5;
  const size_t nq = quick ? 20000 : 200000;
  std::vector<size_t> sizes = {100000, 1000000, 4000000};
  if (quick) sizes = {100000, 400000};

  std::printf("Machine: %s (%u hardware threads); single thread; k = %d; %zu queries; build: median of %d.\n\n",
              machine().c_str(), std::thread::hardware_concurrency(), k, nq, reps);
  std::printf(
      "| photons | radius | build murk ms | build kd ms | ratio | k-NN murk ms | k-NN kd ms | ratio "
      "| found | radius murk ms | radius kd ms | ratio | found | index MB murk | index MB kd |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (size_t n : sizes) {
    const Row r = run(n, nq, reps, k);
    std::printf("| %zuk | %.4f | %s | %s | %s | %s | %s | %s | %.1f | %s | %s | %s | %.1f | %.1f | %.1f |\n", n / 1000,
                r.radius, millis(r.buildMurk).c_str(), millis(r.buildKd).c_str(), ratio(r.buildMurk, r.buildKd).c_str(),
                millis(r.knnMurk).c_str(), millis(r.knnKd).c_str(), ratio(r.knnMurk, r.knnKd).c_str(), r.knnFound,
                millis(r.radMurk).c_str(), millis(r.radKd).c_str(), ratio(r.radMurk, r.radKd).c_str(), r.radFound,
                r.memMurk / 1e6, r.memKd / 1e6);
    std::fflush(stdout);
  }
  return 0;
}
