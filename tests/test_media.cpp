// Media: VDB loading of float/double/half grids, load-time validation, the
// sparse majorant, free-flight distances (chi-square) and transmittance.
#include <gtest/gtest.h>

#include "chi2.h"
#include "core/error.h"
#include "media/homogeneous.h"
#include "media/media.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

MediumDesc vdbDesc(const std::string& file, RGB sigmaA, RGB sigmaS) {
  MediumDesc d;
  d.type = MediumDesc::Type::Vdb;
  d.file = file;
  d.sigmaA = sigmaA;
  d.sigmaS = sigmaS;
  d.jsonPath = "media[0]";
  return d;
}

std::string expectLoadError(const std::string& file, const std::string& grid = "density") {
  MediumDesc d = vdbDesc(file, RGB(0.0), RGB(1.0));
  d.grid = grid;
  try {
    loadVdbMedium(d, "scene.json");
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an error loading " << file;
  return "";
}

}  // namespace

TEST(VdbLoad, FloatDoubleAndHalfGridsSampleTrilinearly) {
  const std::string dir = tempDir();
  // A ramp along x: value = 0.1 * x at voxel x; trilinear gives 0.1 * x anywhere inside.
  auto fill = [](auto grid) {
    auto acc = grid->getAccessor();
    for (int x = 0; x < 16; ++x)
      for (int y = 0; y < 4; ++y)
        for (int z = 0; z < 4; ++z) acc.setValue(openvdb::Coord(x, y, z), 0.1 * x);
    grid->setName("density");
    grid->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
    return grid;
  };
  auto f = fill(openvdb::FloatGrid::create(0.0f));
  auto d = fill(openvdb::DoubleGrid::create(0.0));
  auto h = fill(openvdb::FloatGrid::create(0.0f));
  h->setSaveFloatAsHalf(true);
  writeGrids(dir + "/f.vdb", {f});
  writeGrids(dir + "/d.vdb", {d});
  writeGrids(dir + "/h.vdb", {h});
  for (const char* name : {"f.vdb", "d.vdb", "h.vdb"}) {
    auto m = loadVdbMedium(vdbDesc(dir + "/" + name, RGB(0.0), RGB(2.0)), "scene.json");
    auto ts = m->makeThreadState();
    RGB sa, ss;
    // World (3.3, 0.7, 0.6) is index (6.6, 1.4, 1.2): density 0.66, sigma_s 1.32.
    m->coefficients(Vec3(3.3, 0.7, 0.6), ts.get(), &sa, &ss);
    const double tol = std::string(name) == "h.vdb" ? 2e-3 : 1e-6;
    EXPECT_NEAR(ss.r, 1.32, tol) << name;
    EXPECT_EQ(sa.r, 0.0) << name;
    // Outside the active voxels: zero.
    m->coefficients(Vec3(-5, 0.7, 0.6), ts.get(), &sa, &ss);
    EXPECT_EQ(ss.g, 0.0) << name;
  }
}

TEST(VdbLoad, SceneTransformAppliesAfterGridTransform) {
  const std::string dir = tempDir();
  writeGrids(dir + "/box.vdb", {makeBoxGrid(4, 4, 4, 1.0, 0.25, openvdb::Vec3d(0))});
  MediumDesc d = vdbDesc(dir + "/box.vdb", RGB(0.0), RGB(1.0));
  d.transform.m[0][3] = 10;  // translate +10 in x
  auto m = loadVdbMedium(d, "scene.json");
  const BBox b = m->bounds();
  EXPECT_NEAR(b.lo.x, 10 - 0.25, 1e-9);  // one voxel of trilinear falloff
  EXPECT_NEAR(b.hi.x, 10 + 4 * 0.25, 1e-9);
  auto ts = m->makeThreadState();
  RGB sa, ss;
  m->coefficients(Vec3(10.4, 0.4, 0.4), ts.get(), &sa, &ss);
  EXPECT_NEAR(ss.r, 1.0, 1e-6);
  m->coefficients(Vec3(0.4, 0.4, 0.4), ts.get(), &sa, &ss);
  EXPECT_EQ(ss.r, 0.0);
}

TEST(VdbLoad, ErrorsNameFileGridAndVoxel) {
  const std::string dir = tempDir();
  auto neg = makeBoxGrid(4, 4, 4, 1.0, 0.1, openvdb::Vec3d(0));
  neg->tree().setValue(openvdb::Coord(1, 2, 3), -0.5f);
  writeGrids(dir + "/neg.vdb", {neg});
  std::string e = expectLoadError(dir + "/neg.vdb");
  EXPECT_NE(e.find("(1, 2, 3)"), std::string::npos) << e;
  EXPECT_NE(e.find("neg.vdb"), std::string::npos) << e;
  EXPECT_NE(e.find("media[0]"), std::string::npos) << e;

  auto nan = makeBoxGrid(4, 4, 4, 1.0, 0.1, openvdb::Vec3d(0));
  nan->tree().setValue(openvdb::Coord(2, 0, 1), std::nanf(""));
  writeGrids(dir + "/nan.vdb", {nan});
  e = expectLoadError(dir + "/nan.vdb");
  EXPECT_NE(e.find("(2, 0, 1)"), std::string::npos) << e;

  auto bg = openvdb::FloatGrid::create(3.0f);  // a level set's positive background
  bg->setName("density");
  bg->tree().setValue(openvdb::Coord(0), 1.0f);
  writeGrids(dir + "/bg.vdb", {bg});
  e = expectLoadError(dir + "/bg.vdb");
  EXPECT_NE(e.find("background"), std::string::npos) << e;

  auto a = makeBoxGrid(2, 2, 2, 1.0, 0.1, openvdb::Vec3d(0));
  a->setName("smoke");
  auto b = makeBoxGrid(2, 2, 2, 1.0, 0.1, openvdb::Vec3d(0));
  b->setName("heat");
  writeGrids(dir + "/names.vdb", {a, b});
  e = expectLoadError(dir + "/names.vdb", "density");
  EXPECT_NE(e.find("smoke"), std::string::npos) << e;
  EXPECT_NE(e.find("heat"), std::string::npos) << e;

  auto v = openvdb::Vec3SGrid::create();
  v->setName("density");
  v->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1, 0, 0));
  writeGrids(dir + "/vec.vdb", {v});
  e = expectLoadError(dir + "/vec.vdb");
  EXPECT_NE(e.find("scalar"), std::string::npos) << e;

  e = expectLoadError(dir + "/missing.vdb");
  EXPECT_NE(e.find("missing.vdb"), std::string::npos) << e;
}

// The scene parser refuses negative coefficients and scales; loadVdbMedium
// refuses them again, before reading, naming the key (fuzzing, session 9:
// a negative density_scale on an emissive medium gave negative majorants).
TEST(VdbLoad, NegativeCoefficientsAndScalesAreRefused) {
  const std::string dir = tempDir();
  auto g = makeBoxGrid(4, 4, 4, 1.0, 0.1, openvdb::Vec3d(0));
  writeGrids(dir + "/box.vdb", {g});
  auto message = [&](MediumDesc d) -> std::string {
    try {
      loadVdbMedium(d, "scene.json");
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  const MediumDesc ok = vdbDesc(dir + "/box.vdb", RGB(0.5), RGB(1.0));
  EXPECT_EQ(message(ok), "");
  MediumDesc d = ok;
  d.densityScale = -9;
  EXPECT_NE(message(d).find("media[0].density_scale"), std::string::npos) << message(d);
  d = ok;
  d.sigmaS = RGB(1.0, -1.0, 1.0);
  EXPECT_NE(message(d).find("media[0].sigma_s"), std::string::npos) << message(d);
  d = ok;
  d.sigmaA = RGB(std::nan(""));
  EXPECT_NE(message(d).find("media[0].sigma_a"), std::string::npos) << message(d);
  d = ok;
  d.emission.enabled = true;
  d.emission.grid = "density";
  d.emission.scale = -1;
  EXPECT_NE(message(d).find("media[0].emission.scale"), std::string::npos) << message(d);
}

TEST(VdbLoad, InactiveVoxelsReadAsBackground) {
  const std::string dir = tempDir();
  auto g = makeBoxGrid(8, 8, 8, 1.0, 1.0, openvdb::Vec3d(0));
  g->tree().setValueOff(openvdb::Coord(3, 3, 3), 5.0f);  // inactive but non-zero
  writeGrids(dir + "/off.vdb", {g});
  auto m = loadVdbMedium(vdbDesc(dir + "/off.vdb", RGB(0.0), RGB(1.0)), "s");
  auto ts = m->makeThreadState();
  RGB sa, ss;
  m->coefficients(Vec3(3, 3, 3), ts.get(), &sa, &ss);
  EXPECT_EQ(ss.r, 0.0);
}

// Every point of every majorant segment is bounded by it, along random rays
// through a random sparse grid.
TEST(Majorant, BoundsTheTrilinearDensity) {
  const std::string dir = tempDir();
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setName("density");
  RNG rng(7);
  auto acc = g->getAccessor();
  for (int i = 0; i < 4000; ++i) {
    const openvdb::Coord c(int(rng.uniform() * 40) - 20, int(rng.uniform() * 40) - 20, int(rng.uniform() * 40) - 20);
    acc.setValue(c, float(rng.uniform() * 3));
  }
  auto xf = openvdb::math::Transform::createLinearTransform(0.1);
  xf->postRotate(0.3, openvdb::math::Y_AXIS);
  g->setTransform(xf);
  writeGrids(dir + "/rand.vdb", {g});
  auto m = loadVdbMedium(vdbDesc(dir + "/rand.vdb", RGB(0.5, 0.2, 0.0), RGB(1.0, 2.0, 0.5)), "s");
  auto ts = m->makeThreadState();
  int checked = 0;
  for (int r = 0; r < 300; ++r) {
    const Vec3 o = sampleUniformSphere(rng.uniform(), rng.uniform()) * 5.0;
    const Vec3 target(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
    const Ray ray{o, normalize(target - o)};
    SegmentCursor c;
    m->beginSegments(ray, 0, 20, &c);
    MajorantSegment seg;
    double lastEnd = 0;
    while (m->nextSegment(&c, ts.get(), &seg)) {
      ASSERT_GE(seg.t0, lastEnd - 1e-9);
      ASSERT_GT(seg.t1, seg.t0);
      lastEnd = seg.t1;
      for (int k = 0; k < 8; ++k) {
        const double t = seg.t0 + (seg.t1 - seg.t0) * rng.uniform();
        RGB sa, ss;
        m->coefficients(ray.at(t), ts.get(), &sa, &ss);
        ASSERT_LE((sa + ss).maxComponent(), seg.sigmaMaj * (1 + 1e-6) + 1e-9);
        ++checked;
      }
    }
    // Where no segment covers the ray, the density must be zero.
    for (int k = 0; k < 20; ++k) {
      const double t = 20 * rng.uniform();
      SegmentCursor c2;
      m->beginSegments(ray, 0, 20, &c2);
      bool covered = false;
      while (m->nextSegment(&c2, ts.get(), &seg))
        if (t >= seg.t0 && t < seg.t1) covered = true;
      if (!covered) {
        RGB sa, ss;
        m->coefficients(ray.at(t), ts.get(), &sa, &ss);
        ASSERT_EQ((sa + ss).maxComponent(), 0.0) << "uncovered density at t=" << t;
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

// Distances to the first collision in a homogeneous medium follow
// sigma_t exp(-sigma_t t); through a constant VDB box (majorant + DDA path)
// the same law holds inside the box, with escape probability exp(-tau).
TEST(FreeFlight, DistanceDistributionHomogeneousChiSquare) {
  MediaSystem media;
  BBox all;
  all.lo = Vec3(-kInfinity);
  all.hi = Vec3(kInfinity);
  const double sigmaT = 1.7;
  media.add(std::make_unique<HomogeneousMedium>(RGB(0.0), RGB(sigmaT), PhaseFunction::isotropic(), all));
  auto ctx = media.makeContext();
  const Ray ray{Vec3(0.0), normalize(Vec3(1, 2, 3))};
  auto sampler = [&](RNG& rng) {
    const FreeFlight f = media.sampleFreeFlight(ray, 3.0, rng, *ctx);
    return f.event == FreeFlight::Event::Scattered ? f.t : kInfinity;
  };
  auto pdf = [&](double t) { return sigmaT * std::exp(-sigmaT * t); };
  const Chi2Result r = chi2Test1D(sampler, pdf, 0.0, 3.0, 60, 200000);
  EXPECT_TRUE(r.passes(sidakAlpha(0.01, 3))) << r.message << " p=" << r.pValue;
}

TEST(FreeFlight, DistanceDistributionVdbBoxChiSquare) {
  const std::string dir = tempDir();
  // Voxels 0..31 at 0.05: density 1 on [0, 1.55] along x in world units,
  // ramping to 0 over one voxel on each side.
  writeGrids(dir + "/box.vdb", {makeBoxGrid(32, 32, 32, 1.0, 0.05, openvdb::Vec3d(0))});
  MediaSystem media;
  const double sigmaS = 1.3;
  media.add(loadVdbMedium(vdbDesc(dir + "/box.vdb", RGB(0.0), RGB(sigmaS)), "s"));
  auto ctx = media.makeContext();
  // Starts at x = -0.5; the sampler reports the collision's x coordinate.
  const Ray ray{Vec3(-0.5, 0.8, 0.8), Vec3(1, 0, 0)};
  auto sampler = [&](RNG& rng) {
    const FreeFlight f = media.sampleFreeFlight(ray, kInfinity, rng, *ctx);
    return f.event == FreeFlight::Event::Scattered ? f.t - 0.5 : kInfinity;
  };
  auto density = [](double x) {  // trilinear profile of the box along x
    if (x <= -0.05 || x >= 1.6) return 0.0;
    if (x < 0) return 1 + x / 0.05;
    if (x > 1.55) return 1 - (x - 1.55) / 0.05;
    return 1.0;
  };
  auto tau = [&](double x) {  // optical depth from the box's start to x
    return sigmaS * adaptiveSimpson([&](double u) { return density(u); }, -0.05, x, 1e-12);
  };
  auto pdf = [&](double t) { return sigmaS * density(t) * std::exp(-tau(t)); };
  Test1DOptions opt;
  opt.seed = 12345;
  const Chi2Result r = chi2Test1D(sampler, pdf, -0.05, 1.6, 40, 400000, opt);
  EXPECT_TRUE(r.passes(sidakAlpha(0.01, 3))) << r.message << " p=" << r.pValue;
}

TEST(FreeFlight, ChiSquareDetectsAWrongMedium) {
  // Negative control: samples from sigma 1.7 judged against sigma 1.6 must fail.
  MediaSystem media;
  BBox all;
  all.lo = Vec3(-kInfinity);
  all.hi = Vec3(kInfinity);
  media.add(std::make_unique<HomogeneousMedium>(RGB(0.0), RGB(1.7), PhaseFunction::isotropic(), all));
  auto ctx = media.makeContext();
  const Ray ray{Vec3(0.0), Vec3(0, 0, 1)};
  auto sampler = [&](RNG& rng) {
    const FreeFlight f = media.sampleFreeFlight(ray, 3.0, rng, *ctx);
    return f.event == FreeFlight::Event::Scattered ? f.t : kInfinity;
  };
  auto pdf = [&](double t) { return 1.6 * std::exp(-1.6 * t); };
  const Chi2Result r = chi2Test1D(sampler, pdf, 0.0, 3.0, 60, 200000);
  EXPECT_LT(r.pValue, 1e-6);
}

// Ratio tracking through a purely absorbing VDB slab equals exp(-tau), per
// channel, also when the slab is chromatic.
TEST(Transmittance, AbsorbingVdbSlabIsExpMinusTau) {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(20, 40, 40, 1.0, 0.05, openvdb::Vec3d(0))});
  MediaSystem media;
  const RGB sigmaA(1.0, 2.0, 3.5);
  media.add(loadVdbMedium(vdbDesc(dir + "/slab.vdb", sigmaA, RGB(0.0)), "s"));
  auto ctx = media.makeContext();
  const Ray ray{Vec3(-1, 1.0, 1.0), Vec3(1, 0, 0)};
  const double length = 20 * 0.05;  // n voxels of density 1, ramps included
  RNG rng(3);
  const int n = 100000;
  RGB sum(0.0), sum2(0.0);
  for (int i = 0; i < n; ++i) {
    const RGB T = media.transmittance(ray, kInfinity, rng, *ctx);
    sum += T;
    sum2 += T * T;
  }
  for (int c = 0; c < 3; ++c) {
    const double expect = std::exp(-sigmaA[c] * length);
    const double mean = sum[c] / n;
    const double se = std::sqrt(std::max(1e-30, sum2[c] / n - mean * mean) / n);
    EXPECT_NEAR(mean, expect, 4 * se) << "channel " << c;
    EXPECT_LT(se / expect, 0.025) << "channel " << c;  // the test has resolving power
  }
}

// Delta tracking in a grey absorber escapes with probability exp(-tau).
TEST(FreeFlight, GreyAbsorberEscapeProbability) {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(20, 40, 40, 1.0, 0.05, openvdb::Vec3d(0))});
  MediaSystem media;
  media.add(loadVdbMedium(vdbDesc(dir + "/slab.vdb", RGB(2.0), RGB(0.0)), "s"));
  auto ctx = media.makeContext();
  const Ray ray{Vec3(-1, 1.0, 1.0), Vec3(1, 0, 0)};
  RNG rng(11);
  const int n = 200000;
  int escaped = 0;
  for (int i = 0; i < n; ++i)
    escaped += media.sampleFreeFlight(ray, kInfinity, rng, *ctx).event == FreeFlight::Event::Escaped;
  const double p = std::exp(-2.0), se = std::sqrt(p * (1 - p) / n);
  EXPECT_NEAR(double(escaped) / n, p, 4 * se);
}

TEST(Transmittance, HomogeneousIsExactAndInfiniteMediaBlockInfinity) {
  MediaSystem media;
  BBox box;
  box.lo = Vec3(0, -10, -10);
  box.hi = Vec3(2, 10, 10);
  media.add(std::make_unique<HomogeneousMedium>(RGB(0.3), RGB(0.2, 0.4, 0.6), PhaseFunction::isotropic(), box));
  auto ctx = media.makeContext();
  RNG rng(1);
  const RGB T = media.transmittance(Ray{Vec3(-1, 0, 0), Vec3(1, 0, 0)}, kInfinity, rng, *ctx);
  EXPECT_NEAR(T.r, std::exp(-0.5 * 2), 1e-12);
  EXPECT_NEAR(T.b, std::exp(-0.9 * 2), 1e-12);

  MediaSystem fog;
  BBox all;
  all.lo = Vec3(-kInfinity);
  all.hi = Vec3(kInfinity);
  fog.add(std::make_unique<HomogeneousMedium>(RGB(0.0), RGB(0.01), PhaseFunction::isotropic(), all));
  auto fctx = fog.makeContext();
  EXPECT_EQ(fog.transmittance(Ray{Vec3(0.0), Vec3(0, 1, 0)}, kInfinity, rng, *fctx).maxComponent(), 0.0);
  EXPECT_NEAR(fog.transmittance(Ray{Vec3(0.0), Vec3(0, 1, 0)}, 10, rng, *fctx).r, std::exp(-0.1), 1e-12);
}

// Overlapping media add their coefficients.
TEST(Transmittance, OverlappingMediaAdd) {
  const std::string dir = tempDir();
  writeGrids(dir + "/a.vdb", {makeBoxGrid(20, 20, 20, 1.0, 0.1, openvdb::Vec3d(0))});
  MediaSystem media;
  media.add(loadVdbMedium(vdbDesc(dir + "/a.vdb", RGB(0.5), RGB(0.0)), "s"));
  BBox box;
  box.lo = Vec3(0.5, -10, -10);
  box.hi = Vec3(1.5, 10, 10);
  media.add(std::make_unique<HomogeneousMedium>(RGB(0.7), RGB(0.0), PhaseFunction::isotropic(), box));
  auto ctx = media.makeContext();
  const Ray ray{Vec3(-1, 1, 1), Vec3(1, 0, 0)};
  RNG rng(5);
  const int n = 40000;
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += media.transmittance(ray, kInfinity, rng, *ctx).r;
  const double expect = std::exp(-(0.5 * 2.0 + 0.7 * 1.0));
  EXPECT_NEAR(sum / n / expect, 1.0, 0.02);
}
