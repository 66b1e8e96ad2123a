// VDB media whose grids hold active tiles (constant regions of 8^3, 128^3
// or 4096^3 voxels): the coarse majorant is the same cell maxima a voxel by
// voxel splat gives (brute force over the expanded tiles), with and without
// the motion-blur dilation, and a 4096^3 tile costs its boundary, not its
// volume (issue 14: the fuzzer's VDB target spent seconds per such grid).
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "core/error.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

constexpr int kCell = 8;  // coarse majorant cells span 8^3 voxels (vdb_medium.cpp)
int floorDiv(int a) { return a >> 3; }

MediumDesc vdbDesc(const std::string& file) {
  MediumDesc d;
  d.type = MediumDesc::Type::Vdb;
  d.file = file;
  d.sigmaA = RGB(0.25);
  d.sigmaS = RGB(0.75);  // sigma_t max 1: majorantAt is the cell's density bound
  d.jsonPath = "media[0]";
  return d;
}

// Two 128^3 tiles side by side (2 and, above it in y, 1: where their cells
// meet the larger must win), 8^3 tiles, and voxels of other values around
// them at unaligned places, so that the cells' boundary slabs mix tile and
// voxel maxima.
openvdb::FloatGrid::Ptr tiledGrid() {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  g->tree().addTile(2, openvdb::Coord(0, 0, 0), 2.0f, true);
  g->tree().addTile(2, openvdb::Coord(0, 128, 0), 1.0f, true);
  g->tree().addTile(1, openvdb::Coord(128, 0, 0), 5.0f, true);
  g->tree().addTile(1, openvdb::Coord(-8, 120, 64), 0.5f, true);
  RNG rng(3);
  auto acc = g->getAccessor();
  for (int placed = 0; placed < 300;) {
    const openvdb::Coord c(int(rng.uniform() * 152) - 12, int(rng.uniform() * 280) - 12, int(rng.uniform() * 152) - 12);
    const bool inBigTiles = c.x() >= 0 && c.x() < 128 && c.y() >= 0 && c.y() < 256 && c.z() >= 0 && c.z() < 128;
    if (inBigTiles) continue;  // keep them whole tiles
    acc.setValue(c, float(rng.uniform() * 6));
    ++placed;
  }
  g->setTransform(openvdb::math::Transform::createLinearTransform(1.0));
  return g;
}

// Brute force over the cells lo - r .. hi + r (dense): every active voxel
// (tiles expanded) raises the cells floor((i-1)/8) .. floor(i/8) along each
// axis; then a max filter of +-r cells along x, y and z in turn.
struct Cells {
  openvdb::Coord lo, hi;
  std::vector<float> v;
  float& at(int x, int y, int z) {
    const int nx = hi.x() - lo.x() + 1, ny = hi.y() - lo.y() + 1;
    return v[(size_t(z - lo.z()) * ny + size_t(y - lo.y())) * nx + size_t(x - lo.x())];
  }
};
Cells bruteCells(const openvdb::FloatGrid& g, int r) {
  const openvdb::CoordBBox box = g.evalActiveVoxelBoundingBox();
  Cells cells;
  for (int a = 0; a < 3; ++a) {
    cells.lo[a] = floorDiv(box.min()[a] - 1) - r;
    cells.hi[a] = floorDiv(box.max()[a]) + r;
  }
  const openvdb::Coord n = cells.hi - cells.lo + openvdb::Coord(1);
  cells.v.assign(size_t(n.x()) * n.y() * n.z(), 0.0f);
  for (auto it = g.tree().cbeginValueOn(); it; ++it) {
    if (!(*it > 0)) continue;
    const openvdb::CoordBBox b = it.getBoundingBox();
    for (auto v = b.begin(); v; ++v) {
      const openvdb::Coord c = *v;
      for (int x = floorDiv(c.x() - 1); x <= floorDiv(c.x()); ++x)
        for (int y = floorDiv(c.y() - 1); y <= floorDiv(c.y()); ++y)
          for (int z = floorDiv(c.z() - 1); z <= floorDiv(c.z()); ++z) {
            float& m = cells.at(x, y, z);
            m = std::max(m, *it);
          }
    }
  }
  for (int axis = 0; axis < 3 && r > 0; ++axis) {
    Cells next = cells;
    for (int x = cells.lo.x(); x <= cells.hi.x(); ++x)
      for (int y = cells.lo.y(); y <= cells.hi.y(); ++y)
        for (int z = cells.lo.z(); z <= cells.hi.z(); ++z)
          for (int k = -r; k <= r; ++k) {
            openvdb::Coord d(x, y, z);
            d[axis] += k;
            if (d[axis] < cells.lo[axis] || d[axis] > cells.hi[axis]) continue;
            float& m = next.at(x, y, z);
            m = std::max(m, cells.at(d.x(), d.y(), d.z()));
          }
    cells = std::move(next);
  }
  return cells;
}

// majorantAt at every cell centre inside the medium's index clip (the
// active box widened by 1 voxel and the displacement disp per axis).
void expectSameCells(const Medium& m, const openvdb::FloatGrid& g, Cells& ref, const Vec3& disp) {
  const openvdb::CoordBBox box = g.evalActiveVoxelBoundingBox();
  auto ts = m.makeThreadState();
  int checked = 0, nonzero = 0;
  for (int x = ref.lo.x(); x <= ref.hi.x(); ++x)
    for (int y = ref.lo.y(); y <= ref.hi.y(); ++y)
      for (int z = ref.lo.z(); z <= ref.hi.z(); ++z) {
        const openvdb::Coord c(x, y, z);
        const Vec3 p((x + 0.5) * kCell, (y + 0.5) * kCell, (z + 0.5) * kCell);  // voxel size 1
        bool inside = true;
        for (int a = 0; a < 3; ++a)
          inside = inside && p[a] >= box.min()[a] - 1 - disp[a] && p[a] <= box.max()[a] + 1 + disp[a];
        if (!inside) continue;
        ASSERT_EQ(m.majorantAt(p, ts.get()), double(ref.at(x, y, z))) << "cell " << c;
        ++checked;
        nonzero += ref.at(x, y, z) > 0;
      }
  EXPECT_GT(checked, 10000);
  EXPECT_GT(nonzero, 5000);
}

// g with a uniform velocity grid "vel" (voxel units per second, g's
// transform), written to dir/name; the medium description reads it with
// velocity.scale 1.
MediumDesc movingDesc(const std::string& dir, const std::string& name, const openvdb::FloatGrid::Ptr& g,
                      const openvdb::Vec3s& v) {
  auto vel = openvdb::Vec3SGrid::create(v);
  vel->setName("vel");
  vel->setTransform(g->transform().copy());
  writeGrids(dir + "/" + name, {g, vel});
  MediumDesc d = vdbDesc(dir + "/" + name);
  d.velocity.enabled = true;
  d.velocity.grid = "vel";
  d.velocity.scale = 1;
  return d;
}

}  // namespace

TEST(VdbTiles, MajorantCellsMatchAVoxelByVoxelSplat) {
  const std::string dir = tempDir();
  auto g = tiledGrid();
  writeGrids(dir + "/tiles.vdb", {g});
  auto m = loadVdbMedium(vdbDesc(dir + "/tiles.vdb"), "s.json");
  Cells ref = bruteCells(*g, 0);
  expectSameCells(*m, *g, ref, Vec3(0.0));
}

// Motion blur dilates the cells by ceil(max displacement / 8) along each
// axis: a uniform velocity (16, 0, 0) voxels per second over a shutter
// reaching 1 s displaces 16 voxels, 2 cells.
TEST(VdbTiles, DilatedMajorantCellsMatchTheBruteForceMaxFilter) {
  const std::string dir = tempDir();
  auto g = tiledGrid();
  auto m = loadVdbMedium(movingDesc(dir, "tiles.vdb", g, openvdb::Vec3s(16.0f, 0.0f, 0.0f)), "s.json", 1.0);
  EXPECT_NE(m->describe().find("max displacement 16 voxels"), std::string::npos) << m->describe();
  // The clip widens by the displacement along x only (the velocity's axis).
  Cells ref = bruteCells(*g, 2);
  expectSameCells(*m, *g, ref, Vec3(16, 0, 0));
}

// A root-level tile of 4096^3 voxels (6.9e10): the majorant is a few tiles
// and the leaves of its boundary, tens of MB (a voxel by voxel splat made
// 513^3 cells: over 500 MB and seconds).
TEST(VdbTiles, HugeTileMajorantCostsItsBoundary) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  g->tree().addTile(3, openvdb::Coord(0), 1.0f, true);
  g->setTransform(openvdb::math::Transform::createLinearTransform(1e-3));
  writeGrids(dir + "/huge.vdb", {g});
  auto m = loadVdbMedium(vdbDesc(dir + "/huge.vdb"), "s.json");
  EXPECT_LT(m->memoryBytes(), size_t(100) << 20);
  auto ts = m->makeThreadState();
  for (const double u : {0.0, 0.001, 0.5, 0.999, 4.095})
    EXPECT_EQ(m->majorantAt(Vec3(u, u, 4.095 - u), ts.get()), 1.0) << u;
  EXPECT_EQ(m->majorantAt(Vec3(4.2, 1, 1), ts.get()), 0.0);
  // A ray through it: the segments cover it end to end with majorant 1.
  SegmentCursor c;
  m->beginSegments(Ray{Vec3(-1, 1, 1), Vec3(1, 0, 0)}, 0, 10, &c);
  MajorantSegment seg;
  double covered = 0;
  while (m->nextSegment(&c, ts.get(), &seg)) {
    EXPECT_EQ(seg.sigmaMaj, 1.0);
    covered += seg.t1 - seg.t0;
  }
  EXPECT_NEAR(covered, 4.097, 1e-6);  // the index clip: voxels -1 .. 4096
}

// Tiles cost the leaves along their cell boxes' faces, not their volume,
// but that is 12,481 leaves for a 4096^3 tile: a 2 KB file of 100 of them
// would take ~3 GB (48 took 1.5 GB). Refused before the work, naming the grid.
TEST(VdbTiles, ManyHugeTilesAreRefusedBeforeTheWork) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  for (int i = 0; i < 100; ++i) g->tree().addTile(3, openvdb::Coord(i * 8192, 0, 0), 1.0f, true);
  g->setTransform(openvdb::math::Transform::createLinearTransform(1e-4));
  writeGrids(dir + "/tiles100.vdb", {g});
  try {
    loadVdbMedium(vdbDesc(dir + "/tiles100.vdb"), "s.json");
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("tiles100.vdb"), std::string::npos) << m;
    EXPECT_NE(m.find("100 active tiles"), std::string::npos) << m;
  }
}

// A voxel near INT_MIN made the majorant's box arithmetic (min - 1) overflow
// int (UBSan, fuzzing session 10): index coordinates past +-2^28 are refused
// up front, naming the grid and the box; one at the limit still loads.
TEST(VdbTiles, IndexCoordinatesPastTheLimitAreRefused) {
  const std::string dir = tempDir();
  initVdb();
  auto grid = [&](const std::string& file, int x) {
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->tree().setValue(openvdb::Coord(x, 0, 0), 1.0f);
    g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    g->setTransform(openvdb::math::Transform::createLinearTransform(1e-4));
    writeGrids(dir + "/" + file, {g});
    return dir + "/" + file;
  };
  const std::string far = grid("far.vdb", std::numeric_limits<int>::min());
  try {
    loadVdbMedium(vdbDesc(far), "s.json");
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("far.vdb"), std::string::npos) << m;
    EXPECT_NE(m.find("grid \"density\""), std::string::npos) << m;
    EXPECT_NE(m.find("-2147483648"), std::string::npos) << m;
    EXPECT_NE(m.find("268435456"), std::string::npos) << m;
  }
  EXPECT_NO_THROW(loadVdbMedium(vdbDesc(grid("edge.vdb", -(1 << 28))), "s.json"));
}

// A velocity along all three axes: the dilation is ceil(max displacement /
// 8) cells on every axis (5 here, the line sweep's windows overlapping and
// leaving gaps between the scattered voxels), still the brute-force filter.
TEST(VdbTiles, DiagonalMotionDilatesLikeTheBruteForceFilter) {
  const std::string dir = tempDir();
  auto g = tiledGrid();
  auto m = loadVdbMedium(movingDesc(dir, "tiles.vdb", g, openvdb::Vec3s(40.0f, -24.0f, 16.0f)), "s.json", 1.0);
  Cells ref = bruteCells(*g, 5);
  expectSameCells(*m, *g, ref, Vec3(40, 24, 16));
}

// One voxel displaced 4000 voxels over the shutter would widen the majorant
// to ~10^9 cells (it used to be filled cell by cell: minutes); refused up
// front, naming the velocity grid and the settings to lower. 400 voxels
// (101^3 cells) builds, and the majorant reaches the displaced voxel.
TEST(VdbTiles, HugeDisplacementIsRefusedBeforeTheWork) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  g->tree().setValue(openvdb::Coord(3, 3, 3), 1.0f);
  g->setTransform(openvdb::math::Transform::createLinearTransform(1.0));
  MediumDesc d = movingDesc(dir, "fast.vdb", g, openvdb::Vec3s(4000.0f, 0.0f, 0.0f));
  try {
    loadVdbMedium(d, "s.json", 1.0);
    FAIL() << "a 4000-voxel displacement of one voxel was accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("velocity \"vel\""), std::string::npos) << m;
    EXPECT_NE(m.find("widens the majorant"), std::string::npos) << m;
    EXPECT_NE(m.find("lower velocity.scale or the shutter"), std::string::npos) << m;
  }
  d.velocity.scale = 0.1;
  auto m = loadVdbMedium(d, "s.json", 1.0);
  auto ts = m->makeThreadState();
  EXPECT_EQ(m->majorantAt(Vec3(3.5 + 390, 3.5, 3.5), ts.get()), 1.0);
  EXPECT_EQ(m->majorantAt(Vec3(3.5 - 390, 3.5, 3.5), ts.get()), 1.0);
}

// The majorant walk crosses empty tiles and the space between root nodes a
// block at a time (issue 14: a fuzzed grid of two voxels 2^30 apart walked
// 2^27 empty cells a ray). Two voxels 2^26 apart: exactly their four cells.
TEST(VdbTiles, FarApartVoxelsYieldOnlyTheirCells) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  const int far = 1 << 26;
  g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
  g->tree().setValue(openvdb::Coord(far, 0, 0), 1.0f);
  writeGrids(dir + "/far.vdb", {g});
  MediumDesc d = vdbDesc(dir + "/far.vdb");
  d.sigmaA = RGB(0.0);
  d.sigmaS = RGB(1e-3);  // an optical depth across the grid murk accepts
  auto m = loadVdbMedium(d, "s.json");
  auto ts = m->makeThreadState();
  SegmentCursor c;
  m->beginSegments(Ray{Vec3(-10, 0.5, 0.5), Vec3(1, 0, 0)}, 0, kInfinity, &c);
  MajorantSegment seg;
  std::vector<std::pair<double, double>> got;
  while (m->nextSegment(&c, ts.get(), &seg)) got.emplace_back(seg.t0 - 10, seg.t1 - 10);  // t - 10 = index x
  // The index clip is -1 .. far + 1; voxel i reaches cells floor((i-1)/8) .. floor(i/8).
  const std::vector<std::pair<double, double>> want = {{-1, 0}, {0, 8}, {far - 8, far}, {far, far + 1}};
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR(got[i].first, want[i].first, 1e-6) << i;
    EXPECT_NEAR(got[i].second, want[i].second, 1e-6) << i;
  }
}

// Random rays through a sparse grid of clusters, tiles and lone voxels spread
// over +-6000 voxels (several root nodes, empty internal and leaf tiles
// between them): the segments are ordered and disjoint, each lies in a
// non-empty cell, and every point along the ray where the majorant is not
// zero lies in a segment, so the block skipping misses no cell.
TEST(VdbTiles, BlockSkippingMissesNoCell) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  RNG rng(11);
  auto acc = g->getAccessor();
  auto coord = [&](double span) {
    return openvdb::Coord(int(std::floor((rng.uniform() - 0.5) * span)), int(std::floor((rng.uniform() - 0.5) * span)),
                          int(std::floor((rng.uniform() - 0.5) * span)));
  };
  std::vector<Vec3> centres = {Vec3(804, 0, 44)};  // the 8^3 tile
  for (int k = 0; k < 12; ++k) {                   // clusters
    const openvdb::Coord o = coord(12000);
    centres.push_back(Vec3(o.x(), o.y(), o.z()));
    for (int i = 0; i < 60; ++i) acc.setValue(o + coord(40), float(0.5 + rng.uniform()));
  }
  for (int k = 0; k < 200; ++k) acc.setValue(coord(12000), 2.0f);  // lone voxels
  g->tree().addTile(1, openvdb::Coord(800, -8, 40), 3.0f, true);
  g->tree().addTile(2, openvdb::Coord(-1024, 256, 0), 1.0f, true);
  writeGrids(dir + "/sparse.vdb", {g});
  auto m = loadVdbMedium(vdbDesc(dir + "/sparse.vdb"), "s.json");
  auto ts = m->makeThreadState();
  const BBox bb = m->bounds();
  int segments = 0, checked = 0;
  for (int r = 0; r < 60; ++r) {
    // Through one of the voxels' neighbourhoods, so that rays meet cells.
    const Vec3 target = centres[size_t(r) % centres.size()];
    Vec3 d(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
    if (r % 3 == 0) d = Vec3(1, 1e-3 * rng.uniform(), 0);  // nearly axis-aligned
    d = normalize(d);
    const Vec3 o = target - d * (2 * length(bb.diagonal()));
    SegmentCursor c;
    const double tMax = 4 * length(bb.diagonal());
    m->beginSegments(Ray{o, d}, 0, tMax, &c);
    MajorantSegment seg;
    std::vector<std::pair<double, double>> segs;
    double last = -kInfinity;
    while (m->nextSegment(&c, ts.get(), &seg)) {
      ASSERT_LT(seg.t0, seg.t1);
      ASSERT_GE(seg.t0, last - 1e-9);
      last = seg.t1;
      // (Slivers where the ray passes a cell's edge can put their midpoint in the next cell.)
      const Vec3 mid = o + d * (0.5 * (seg.t0 + seg.t1));
      if (seg.t1 - seg.t0 > 1e-6) {
        EXPECT_GT(m->majorantAt(mid, ts.get()), 0.0) << "ray " << r << " segment " << seg.t0 << ".." << seg.t1;
      }
      segs.emplace_back(seg.t0, seg.t1);
    }
    segments += int(segs.size());
    // Every nonzero majorant point along the ray (0.37 voxel apart) is covered.
    size_t s = 0;
    for (double t = 0; t < tMax; t += 0.37) {
      if (m->majorantAt(o + d * t, ts.get()) == 0) continue;
      while (s < segs.size() && segs[s].second < t - 1e-6) ++s;
      ++checked;
      ASSERT_TRUE(s < segs.size() && segs[s].first <= t + 1e-6) << "ray " << r << ": t " << t << " not in a segment";
    }
  }
  EXPECT_GT(segments, 40);  // not vacuous: 55 and 825 when written
  EXPECT_GT(checked, 400);
}
