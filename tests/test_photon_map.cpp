// PhotonMap: k-NN and radius queries equal a brute-force search exactly, for
// uniform, clustered, planar and duplicated photons, queries inside, near and
// far from the data, and cell sizes far below and far above the radius.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "photons/photon_map.h"

using namespace murk;

namespace {

Photon makePhoton(double x, double y, double z) {
  Photon ph{};
  ph.p[0] = float(x), ph.p[1] = float(y), ph.p[2] = float(z);
  ph.power[0] = ph.power[1] = ph.power[2] = 1;
  ph.dir[2] = 1;
  return ph;
}

double gaussian(RNG& rng) {  // Box-Muller
  const double u1 = std::max(rng.uniform(), 1e-300), u2 = rng.uniform();
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
}

std::vector<Photon> uniformBox(size_t n, const Vec3& lo, const Vec3& hi, uint64_t seed) {
  RNG rng(seed);
  std::vector<Photon> v;
  for (size_t i = 0; i < n; ++i) {
    const Vec3 t(rng.uniform(), rng.uniform(), rng.uniform());
    const Vec3 p = lo + mul(hi - lo, t);
    v.push_back(makePhoton(p.x, p.y, p.z));
  }
  return v;
}

std::vector<Photon> blobs(size_t n, int count, uint64_t seed) {
  RNG rng(seed);
  std::vector<Vec3> centres;
  std::vector<double> sigma;
  for (int b = 0; b < count; ++b) {
    centres.emplace_back(rng.uniform() * 4 - 2, rng.uniform() * 4 - 2, rng.uniform() * 4 - 2);
    sigma.push_back(0.01 + 0.2 * rng.uniform() * rng.uniform());
  }
  std::vector<Photon> v;
  for (size_t i = 0; i < n; ++i) {
    const int b = int(rng.uniformInt(uint32_t(count)));
    const Vec3 p = centres[b] + Vec3(gaussian(rng), gaussian(rng), gaussian(rng)) * sigma[b];
    v.push_back(makePhoton(p.x, p.y, p.z));
  }
  return v;
}

std::vector<Photon> plane(size_t n, uint64_t seed) {  // z = 0.25 exactly, a tilted second plane
  RNG rng(seed);
  std::vector<Photon> v;
  for (size_t i = 0; i < n; ++i) {
    const double x = rng.uniform() * 2 - 1, y = rng.uniform() * 2 - 1;
    v.push_back(i % 2 ? makePhoton(x, y, 0.25) : makePhoton(x, y, 0.5 * x - 0.3 * y));
  }
  return v;
}

std::vector<Photon> duplicates(size_t n, uint64_t seed) {  // few distinct positions, many copies
  auto base = uniformBox(n / 20 + 1, Vec3(-1), Vec3(1), seed);
  std::vector<Photon> v;
  RNG rng(seed + 1);
  for (size_t i = 0; i < n; ++i) v.push_back(base[rng.uniformInt(uint32_t(base.size()))]);
  // Photons on cell boundaries too: multiples of 1/8 are exact in binary.
  for (int i = -8; i <= 8; ++i) v.push_back(makePhoton(i / 8.0, -i / 8.0, 0.125));
  return v;
}

double dist2(const Photon& ph, const Vec3& x) {  // the same arithmetic as the map
  const double dx = double(ph.p[0]) - x.x, dy = double(ph.p[1]) - x.y, dz = double(ph.p[2]) - x.z;
  return dx * dx + dy * dy + dz * dz;
}

// Brute force: every photon within r, sorted by (distance, index); the first k.
Neighbors bruteForce(const std::vector<Photon>& photons, const Vec3& x, double r, size_t k) {
  std::vector<std::pair<double, uint32_t>> all;
  for (size_t i = 0; i < photons.size(); ++i) {
    const double d2 = dist2(photons[i], x);
    if (d2 <= r * r) all.emplace_back(d2, uint32_t(i));
  }
  std::sort(all.begin(), all.end());
  if (all.size() > k) all.resize(k);
  Neighbors out;
  for (const auto& [d2, i] : all) out.index.push_back(i), out.dist2.push_back(float(d2));
  return out;
}

// Tie-aware: the same distances in the same order, and within every run of
// equal distances the same set of photons. (PhotonMap breaks ties by index,
// which EqualExactly checks separately.)
::testing::AssertionResult sameNeighbours(const Neighbors& got, const Neighbors& want,
                                          const std::vector<Photon>& photons, const Vec3& x) {
  if (got.size() != want.size())
    return ::testing::AssertionFailure() << "size " << got.size() << " vs brute force " << want.size();
  std::vector<double> gd, wd;
  for (size_t i = 0; i < got.size(); ++i) {
    gd.push_back(dist2(photons[got.index[i]], x));
    wd.push_back(dist2(photons[want.index[i]], x));
    if (gd[i] != wd[i] || got.dist2[i] != want.dist2[i])
      return ::testing::AssertionFailure() << "distance " << i << ": " << gd[i] << " vs " << wd[i];
  }
  for (size_t b = 0; b < got.size();) {
    size_t e = b;
    while (e < got.size() && gd[e] == gd[b]) ++e;
    std::vector<uint32_t> g(got.index.begin() + b, got.index.begin() + e);
    std::vector<uint32_t> w(want.index.begin() + b, want.index.begin() + e);
    std::sort(g.begin(), g.end());
    std::sort(w.begin(), w.end());
    if (g != w) return ::testing::AssertionFailure() << "different photons at distance^2 " << gd[b];
    b = e;
  }
  return ::testing::AssertionSuccess();
}

// Queries inside the data (at and within `jitter` of photons), in its
// bounding box, near it, far outside it, and on cell corners.
std::vector<Vec3> queries(const std::vector<Photon>& photons, double cellSize, double jitter, size_t n, uint64_t seed) {
  RNG rng(seed);
  BBox box;
  for (const auto& ph : photons) box.expand(ph.position());
  const Vec3 d = box.diagonal();
  std::vector<Vec3> q;
  for (size_t i = 0; i < n; ++i) {
    const Photon& ph = photons[rng.uniformInt(uint32_t(photons.size()))];
    const Vec3 t(rng.uniform(), rng.uniform(), rng.uniform());
    switch (i % 6) {
      case 0: q.push_back(ph.position()); break;
      case 1: q.push_back(ph.position() + (t - Vec3(0.5)) * jitter); break;
      case 2: q.push_back(box.lo + mul(d, t)); break;
      case 3: q.push_back(box.lo - d * 0.1 + mul(d * 1.2, t)); break;
      case 4: q.push_back(box.center() + (t - Vec3(0.5)) * (20 * length(d) + 1)); break;
      default: {
        const Vec3 p = ph.position() / cellSize;
        q.emplace_back(std::round(p.x) * cellSize, std::round(p.y) * cellSize, std::round(p.z) * cellSize);
      }
    }
  }
  return q;
}

struct Config {
  int k;
  double maxRadius;
  double cellSize;
};

void checkAgainstBruteForce(std::vector<Photon> input, const std::vector<Config>& configs, size_t nq,
                            const std::string& name) {
  for (const Config& cfg : configs) {
    SCOPED_TRACE(name + " k=" + std::to_string(cfg.k) + " r=" + std::to_string(cfg.maxRadius) +
                 " cell=" + std::to_string(cfg.cellSize));
    PhotonMap map;
    map.build(input, cfg.cellSize);
    ASSERT_EQ(map.size(), input.size());
    const auto& ph = map.photons();
    Neighbors got;
    size_t nonEmpty = 0;
    const double jitter = std::isfinite(cfg.maxRadius) ? cfg.maxRadius : cfg.cellSize;
    for (const Vec3& x : queries(ph, cfg.cellSize, jitter, nq, 7)) {
      map.knn(x, cfg.k, cfg.maxRadius, &got);
      ASSERT_TRUE(sameNeighbours(got, bruteForce(ph, x, cfg.maxRadius, size_t(cfg.k)), ph, x))
          << "knn at " << x.x << " " << x.y << " " << x.z;
      nonEmpty += got.size() > 0;
      if (std::isfinite(cfg.maxRadius)) {
        map.radius(x, cfg.maxRadius, &got);
        ASSERT_TRUE(sameNeighbours(got, bruteForce(ph, x, cfg.maxRadius, ph.size()), ph, x))
            << "radius at " << x.x << " " << x.y << " " << x.z;
      }
    }
    EXPECT_GT(nonEmpty, nq / 3);  // the queries did find photons
  }
}

// Cell sizes from 1/16 to 64 times the radius.
std::vector<Config> configsFor(double r) {
  return {{1, r, r},       {8, r, r / 16},     {50, r, r},        {50, r, r / 4},      {50, r, 4 * r},
          {50, r, 64 * r}, {20, 3 * r, r / 2}, {5, kInfinity, r}, {200, 8 * r, r / 8}, {50, kInfinity, 32 * r}};
}

}  // namespace

TEST(PhotonMap, UniformBoxMatchesBruteForce) {
  checkAgainstBruteForce(uniformBox(4000, Vec3(-1, -0.5, 0), Vec3(1, 0.5, 0.2), 1), configsFor(0.08), 300, "uniform");
}

TEST(PhotonMap, GaussianBlobsMatchBruteForce) {
  checkAgainstBruteForce(blobs(6000, 12, 2), configsFor(0.05), 300, "blobs");
}

TEST(PhotonMap, PointsOnPlanesMatchBruteForce) {
  checkAgainstBruteForce(plane(4000, 3), configsFor(0.06), 300, "plane");
}

TEST(PhotonMap, DuplicatesMatchBruteForce) {
  checkAgainstBruteForce(duplicates(3000, 4), configsFor(0.1), 300, "duplicates");
}

// Positions spanning thousands of cells per axis, on both sides of zero: the
// search crosses leaf, internal-node and root-table boundaries.
TEST(PhotonMap, WideExtentMatchesBruteForce) {
  auto photons = uniformBox(3000, Vec3(-60, -60, -1), Vec3(60, 60, 1), 5);
  auto more = blobs(3000, 6, 6);
  for (auto& p : more) p.p[0] = p.p[0] * 20 + 30;
  photons.insert(photons.end(), more.begin(), more.end());
  checkAgainstBruteForce(photons, {{10, 2.0, 0.01}, {50, 5.0, 0.02}, {50, kInfinity, 0.05}, {3, 1.0, 4.0}}, 200,
                         "wide");
}

// So many leaf blocks per axis that the packed 64-bit sort key does not fit:
// the comparison-sort path must give the same answers.
TEST(PhotonMap, HugeExtentUsesFallbackSortAndStaysExact) {
  auto photons = uniformBox(2000, Vec3(-5e5), Vec3(5e5), 8);
  auto local = uniformBox(2000, Vec3(-1), Vec3(1), 9);
  photons.insert(photons.end(), local.begin(), local.end());
  checkAgainstBruteForce(photons, {{10, 0.5, 0.001}, {20, kInfinity, 0.001}}, 120, "huge");
}

TEST(PhotonMap, EqualDistancesAreBrokenByIndex) {
  std::vector<Photon> photons;
  for (int i = 0; i < 10; ++i)
    for (int axis = 0; axis < 3; ++axis) {  // six photons at distance 1 from the origin, repeated
      photons.push_back(makePhoton(axis == 0, axis == 1, axis == 2));
      photons.push_back(makePhoton(-(axis == 0), -(axis == 1), -(axis == 2)));
    }
  PhotonMap map;
  map.build(photons, 0.3);
  Neighbors got;
  for (int k : {1, 7, 33, 60, 100}) {
    map.knn(Vec3(0), k, 1.0, &got);
    ASSERT_EQ(got.size(), size_t(std::min(k, 60)));
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got.index[i], i);  // all at distance 1: the lowest indices, in order
      EXPECT_EQ(got.dist2[i], 1.0f);
    }
  }
  map.knn(Vec3(0), 10, 0.999, &got);
  EXPECT_EQ(got.size(), 0u);
  map.radius(Vec3(0), 1.0, &got);  // distance <= r counts
  EXPECT_EQ(got.size(), 60u);
}

TEST(PhotonMap, EmptyMapAndDegenerateQueriesReturnNothing) {
  Neighbors got;
  got.index = {1, 2};
  got.dist2 = {1, 2};
  PhotonMap unbuilt;
  unbuilt.knn(Vec3(0), 5, 1.0, &got);
  EXPECT_EQ(got.size(), 0u);
  PhotonMap empty;
  empty.build({}, 0.1);
  EXPECT_TRUE(empty.empty());
  empty.knn(Vec3(0), 5, kInfinity, &got);
  EXPECT_EQ(got.size(), 0u);
  empty.radius(Vec3(0), 1.0, &got);
  EXPECT_EQ(got.size(), 0u);

  PhotonMap map;
  map.build(uniformBox(500, Vec3(0), Vec3(1), 10), 0.1);
  const Vec3 x(0.5);
  for (double r : {0.0, -1.0, std::nan("")}) {
    map.radius(x, r, &got);
    EXPECT_EQ(got.size(), 0u) << r;
    map.knn(x, 5, r, &got);
    EXPECT_EQ(got.size(), 0u) << r;
  }
  for (int k : {0, -3}) {
    map.knn(x, k, 1.0, &got);
    EXPECT_EQ(got.size(), 0u) << k;
  }
  map.knn(Vec3(std::nan(""), 0, 0), 5, 1.0, &got);
  EXPECT_EQ(got.size(), 0u);
  // A photon exactly at the query is at distance 0 but radius 0 finds nothing.
  map.radius(map[0].position(), 0.0, &got);
  EXPECT_EQ(got.size(), 0u);
}

TEST(PhotonMap, KLargerThanPhotonCountReturnsAllWithinRadius) {
  auto photons = blobs(300, 3, 11);
  PhotonMap map;
  map.build(photons, 0.05);
  Neighbors got;
  map.knn(Vec3(0), 1000, kInfinity, &got);
  ASSERT_EQ(got.size(), 300u);
  EXPECT_TRUE(sameNeighbours(got, bruteForce(map.photons(), Vec3(0), kInfinity, 1000), map.photons(), Vec3(0)));
  map.knn(Vec3(0), std::numeric_limits<int>::max(), 0.5, &got);
  EXPECT_TRUE(sameNeighbours(got, bruteForce(map.photons(), Vec3(0), 0.5, 1000), map.photons(), Vec3(0)));
  // Far from everything with an unbounded radius: still all of them, nearest first.
  map.knn(Vec3(1e7, -3e6, 5e6), 1000, kInfinity, &got);
  EXPECT_EQ(got.size(), 300u);
  map.knn(Vec3(1e30, 0, 0), 10, kInfinity, &got);
  EXPECT_TRUE(
      sameNeighbours(got, bruteForce(map.photons(), Vec3(1e30, 0, 0), kInfinity, 10), map.photons(), Vec3(1e30, 0, 0)));
}

TEST(PhotonMap, NonFinitePhotonsAreSkipped) {
  auto photons = uniformBox(200, Vec3(0), Vec3(1), 12);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  photons[3].p[0] = nan;
  photons[50].p[2] = inf;
  photons[120].p[1] = -inf;
  PhotonMap map;
  map.build(photons, 0.1);
  EXPECT_EQ(map.size(), 197u);
  for (const auto& ph : map.photons()) EXPECT_TRUE(isFinite(ph.position()));
  Neighbors got;
  map.knn(Vec3(0.5), 500, kInfinity, &got);
  EXPECT_EQ(got.size(), 197u);
  PhotonMap allBad;
  allBad.build({photons[3], photons[50]}, 0.1);
  EXPECT_TRUE(allBad.empty());
  allBad.knn(Vec3(0), 3, 1, &got);
  EXPECT_EQ(got.size(), 0u);
}

TEST(PhotonMap, InvalidCellSizeOrRangeIsAnError) {
  PhotonMap map;
  for (double h : {0.0, -1.0, std::nan(""), kInfinity}) EXPECT_THROW(map.build({makePhoton(0, 0, 0)}, h), Error);
  try {
    map.build({makePhoton(1e6, 0, 0)}, 1e-6);  // 10^12 cells from the origin
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cell size"), std::string::npos) << e.what();
  }
}

TEST(PhotonMap, BuildIsDeterministicAcrossRunsAndThreadCounts) {
  auto photons = blobs(20000, 8, 13);
  auto dup = duplicates(2000, 14);
  photons.insert(photons.end(), dup.begin(), dup.end());
  auto buildWith = [&](int threads) {
    tbb::task_arena arena(threads);
    PhotonMap map;
    arena.execute([&] { map.build(photons, 0.02); });
    return map;
  };
  const PhotonMap a = buildWith(1), b = buildWith(2), c = buildWith(2);
  ASSERT_EQ(a.size(), photons.size());
  for (const PhotonMap* m : {&b, &c}) {
    ASSERT_EQ(m->size(), a.size());
    EXPECT_EQ(std::memcmp(m->photons().data(), a.photons().data(), a.size() * sizeof(Photon)), 0);
  }
  // Sorted by cell: each cell's photons are contiguous and in input order.
  EXPECT_GT(a.memoryBytes(), a.size() * sizeof(Photon));
}

TEST(PhotonMap, ConcurrentQueriesMatchSerialOnes) {
  PhotonMap map;
  map.build(blobs(20000, 10, 15), 0.03);
  const auto qs = queries(map.photons(), 0.03, 0.1, 2000, 16);
  std::vector<Neighbors> serial(qs.size()), parallel(qs.size());
  for (size_t i = 0; i < qs.size(); ++i) map.knn(qs[i], 30, 0.1, &serial[i]);
  tbb::parallel_for(size_t(0), qs.size(), [&](size_t i) { map.knn(qs[i], 30, 0.1, &parallel[i]); });
  for (size_t i = 0; i < qs.size(); ++i) {
    EXPECT_EQ(serial[i].index, parallel[i].index);
    EXPECT_EQ(serial[i].dist2, parallel[i].dist2);
  }
}

TEST(PhotonMap, MoveKeepsTheIndex) {
  PhotonMap a;
  a.build(uniformBox(100, Vec3(0), Vec3(1), 17), 0.2);
  PhotonMap b(std::move(a));
  Neighbors got;
  b.knn(Vec3(0.5), 10, 1.0, &got);
  EXPECT_EQ(got.size(), 10u);
  PhotonMap c;
  c = std::move(b);
  c.radius(Vec3(0.5), 2.0, &got);
  EXPECT_EQ(got.size(), 100u);
}
