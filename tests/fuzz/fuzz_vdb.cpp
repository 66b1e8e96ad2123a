// libFuzzer target: murk's VDB loading and medium construction.
// Two kinds of input:
//  - a VDB file (starts with the VDB magic number): `murk info` and
//    loadVdbMedium on it, OpenVDB's reading isolated in a child process as
//    in murk (the corrupt files in regressions/vdb crash OpenVDB 10 itself);
//    only in the replay build: under libFuzzer, fork()ed children would
//    write crash artifacts of their own.
//  - anything else: grids built in memory from the bytes (grid types,
//    backgrounds, transforms incl. singular / huge / NaN, voxel and tile
//    values incl. NaN / negative / huge, far-apart coordinates, emission and
//    velocity grids, sigma and density_scale), written by OpenVDB to a file
//    in /dev/shm (valid, so read in process), then murk's checks, medium
//    construction and a traversal of the medium: the code murk owns, at a
//    useful rate.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#include <openvdb/openvdb.h>

#include "core/error.h"
#include "media/vdb_medium.h"

namespace {

struct Bytes {
  const uint8_t* p;
  size_t n;
  template <class T>
  T get() {
    T v{};
    const size_t k = std::min(sizeof(T), n);
    std::memcpy(&v, p, k);
    p += k;
    n -= k;
    return v;
  }
  // A double that is mostly ordinary (small integers / fractions), sometimes
  // raw bits (NaN, inf, 1e300...).
  double number() {
    const uint8_t mode = get<uint8_t>();
    if (mode < 160) return double(int8_t(get<uint8_t>())) / 8.0;
    if (mode < 230) return double(get<int16_t>()) * std::ldexp(1.0, int(get<uint8_t>() % 64) - 40);
    return get<double>();
  }
};

// A voxel value from a fuzzed double. Integer grids get it clamped (NaN to
// 0): a double outside int's range cast to int is undefined behaviour in the
// harness, not a finding in murk (UBSan float-cast-overflow stopped a run).
// The lower end is lowest() + 1: OpenVDB 10's reader negates the background
// (math::negative in io::readCompressedValues, Math.h:135) to recognise the
// inactive value -background, which is signed overflow for INT_MIN, in
// OpenVDB's own code on a grid it wrote itself (session 8's campaign; see
// docs/status.md). It wraps to INT_MIN on the normal build.
template <class V>
V valueOf(double d) {
  if constexpr (std::is_integral_v<V>) {
    if (!(d == d)) return V(0);
    constexpr V lowest = std::is_signed_v<V> ? V(std::numeric_limits<V>::lowest() + 1) : V(0);
    const double lo = double(lowest), hi = double(std::numeric_limits<V>::max());
    return d <= lo ? lowest : d >= hi ? std::numeric_limits<V>::max() : V(d);
  } else {
    return V(d);
  }
}

template <class GridT, class V>
typename GridT::Ptr makeGrid(Bytes& b, const V& zero, const std::string& name, int nVoxels) {
  V bg = zero;
  if (b.get<uint8_t>() < 24) bg = valueOf<V>(b.number());
  auto g = GridT::create(bg);
  g->setName(name);
  for (int i = 0; i < nVoxels && b.n > 0; ++i) {
    const uint8_t kind = b.get<uint8_t>();
    openvdb::Coord c;
    // Anywhere for 1 entry in 8: each far-apart coordinate is a new
    // internal node of 32^3 + 16^3 table entries to write and read.
    if ((kind & 0xc1) == 0xc1) {
      c = openvdb::Coord(b.get<int32_t>(), b.get<int32_t>(), b.get<int32_t>());
    } else {
      c = openvdb::Coord(b.get<int8_t>(), b.get<int8_t>(), b.get<int8_t>());
    }
    const V v = valueOf<V>(b.number());
    if (kind & 2) {
      g->tree().addTile(1 + (kind >> 2) % 3, c, v, true);  // 8^3, 128^3 or 4096^3 voxels
    } else {
      g->tree().setValue(c, v);
    }
  }
  return g;
}

openvdb::math::Transform::Ptr makeTransformUnchecked(Bytes& b);

// A transform OpenVDB can copy and write (a near-singular one throws from
// its affine map inside the writer, where the exception ends the process):
// the harness's own limit, found by the first campaign.
openvdb::math::Transform::Ptr makeTransform(Bytes& b) {
  openvdb::math::Transform::Ptr t = makeTransformUnchecked(b);
  if (!t) return t;
  try {
    t->baseMap()->getAffineMap();
    t->baseMap()->inverseMap();
  } catch (const std::exception&) {
    return nullptr;
  }
  return t;
}

openvdb::math::Transform::Ptr makeTransformUnchecked(Bytes& b) {
  const uint8_t mode = b.get<uint8_t>() % 4;
  if (mode == 0) return openvdb::math::Transform::createLinearTransform(0.05);
  if (mode == 1) {
    const double s = b.number();
    try {
      return openvdb::math::Transform::createLinearTransform(s);
    } catch (const std::exception&) {
      return nullptr;
    }
  }
  openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = (mode == 2 && i < 3) ? (i == j ? b.number() : 0.0) : b.number();
  try {
    return openvdb::math::Transform::createLinearTransform(m);
  } catch (const std::exception&) {
    return nullptr;  // OpenVDB refuses it (singular, say) before murk sees it
  }
}

void useMedium(const murk::Medium& m) {
  auto ts = m.makeThreadState();
  const murk::BBox bb = m.bounds();
  murk::RGB sa, ss;
  const murk::Vec3 c = bb.empty() ? murk::Vec3(0.0) : bb.center();
  m.coefficients(c, ts.get(), &sa, &ss);
  m.majorantAt(c, ts.get());
  if (m.emissive()) m.emission(c, ts.get());
  if (bb.empty()) return;
  const murk::Vec3 o = c - murk::Vec3(length(bb.diagonal()), 0.0, 0.0);
  murk::SegmentCursor cur;
  m.beginSegments(murk::Ray{o, murk::Vec3(1, 0, 0)}, 0, murk::kInfinity, &cur);
  murk::MajorantSegment seg;
  for (int i = 0; i < 100000 && m.nextSegment(&cur, ts.get(), &seg); ++i) {
    if (!(seg.sigmaMaj >= 0) || !(seg.t1 >= seg.t0)) __builtin_trap();
  }
}

int structured(const uint8_t* data, size_t size) {
  static const std::string path = "/dev/shm/murk-fuzz-vdb-" + std::to_string(::getpid()) + ".vdb";
  Bytes b{data, size};
  const uint8_t flags = b.get<uint8_t>();
  const int nVoxels = 1 + b.get<uint8_t>() % 48;
  openvdb::GridPtrVec grids;
  openvdb::math::Transform::Ptr xf = makeTransform(b);
  if (!xf) return 0;
  openvdb::GridBase::Ptr density;
  switch (flags % 6) {
    case 0:
    case 1: density = makeGrid<openvdb::FloatGrid>(b, 0.0f, "density", nVoxels); break;
    case 2: density = makeGrid<openvdb::DoubleGrid>(b, 0.0, "density", nVoxels); break;
    case 3:
      density = makeGrid<openvdb::FloatGrid>(b, 0.0f, "density", nVoxels);
      density->setSaveFloatAsHalf(true);
      break;
    case 4: density = makeGrid<openvdb::Int32Grid>(b, 0, "density", nVoxels); break;
    default: density = makeGrid<openvdb::Vec3SGrid>(b, openvdb::Vec3s(0.0f), "density", nVoxels); break;
  }
  density->setTransform(xf);
  grids.push_back(density);
  murk::MediumDesc d;
  d.file = path;
  d.jsonPath = "media[0]";
  d.sigmaA = murk::RGB(b.number());
  d.sigmaS = murk::RGB(b.number());
  d.densityScale = b.number();
  if (flags & 8) {
    const double s = b.number();
    for (int i = 0; i < 3; ++i) d.transform.m[i][i] = s;
    d.transform.m[1][3] = b.number();
  }
  if (flags & 16) {
    auto e = makeGrid<openvdb::FloatGrid>(b, 0.0f, "heat", nVoxels / 2 + 1);
    // A transform of its own (rarely null: one OpenVDB refuses; setTransform
    // throws on null, which ended the second campaign's first minute).
    const openvdb::math::Transform::Ptr ex = (flags & 64) ? makeTransform(b) : xf;
    if (!ex) return 0;
    e->setTransform(ex);
    grids.push_back(e);
    d.emission.enabled = true;
    d.emission.grid = "heat";
    d.emission.scale = b.number();
    if (flags & 128) {
      d.emission.blackbody = true;
      d.emission.temperatureGrid = "heat";
      d.emission.temperatureScale = b.number();
      d.emission.temperatureOffset = b.number();
    }
  }
  if (flags & 32) {
    auto v = makeGrid<openvdb::Vec3SGrid>(b, openvdb::Vec3s(0.0f), "vel", nVoxels / 2 + 1);
    v->setTransform(xf);
    if (b.get<uint8_t>() & 1) v->setGridClass(openvdb::GRID_STAGGERED);
    grids.push_back(v);
    d.velocity.enabled = true;
    d.velocity.grid = "vel";
    d.velocity.scale = b.number();
  }
  // Only descriptions the scene parser accepts (coefficients, scales >= 0):
  // loadVdbMedium checks them again (negative ones are a unit test in
  // test_vdb_medium.cpp), but its grids, transforms and majorants are what
  // this target is for (session 9: a negative density_scale made the
  // emissive majorant cells, encoded by sign, negative).
  if (!(d.densityScale >= 0) || !(d.sigmaA[0] >= 0) || !(d.sigmaS[0] >= 0)) return 0;
  if (d.emission.enabled && !(d.emission.scale >= 0)) return 0;
  {
    openvdb::io::File f(path);
    f.setCompression(openvdb::io::COMPRESS_NONE);
    f.write(grids);
    f.close();
  }
  try {
    murk::inspectVdbFile(path);
  } catch (const murk::Error&) {}
  try {
    const auto m = murk::loadVdbMedium(d, "fuzz.json", (flags & 4) ? b.number() : 0.0);
    if (m) useMedium(*m);
  } catch (const murk::Error&) {}
  return 0;
}

int rawFile(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/murk-fuzz-vdb-" + std::to_string(::getpid()) + ".vdb";
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    murk::inspectVdbFile(path);
  } catch (const murk::Error&) {}
  try {
    murk::MediumDesc d;
    d.file = path;
    d.jsonPath = "media[0]";
    murk::loadVdbMedium(d, "fuzz.json");
  } catch (const murk::Error&) {}
  return 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool init = [] {
    murk::initVdb();
#ifdef MURK_FUZZING_BUILD
    ::setenv("MURK_VDB_CHILD", "0", 1);  // the structured files are valid: read in process
#endif
    return true;
  }();
  (void)init;
  const bool vdbFile = size >= 8 && std::memcmp(data, "\x20\x42\x44\x56", 4) == 0;
#ifdef MURK_FUZZING_BUILD
  if (vdbFile) return 0;
#else
  if (vdbFile) return rawFile(data, size);
#endif
  return structured(data, size);
}
