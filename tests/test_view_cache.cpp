// Consistent caches (issue 11, item 2): the view-direction volume cache
// (photons/view_cache.h) against exact gathers, for strongly anisotropic
// phase functions, in the first pass and in later progressive passes, and the
// kernel helper (photons/kernel.h) every estimate uses.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "core/rng.h"
#include "photons/kernel.h"
#include "photons/photon_map.h"
#include "photons/progressive.h"
#include "photons/view_cache.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

TEST(PhotonKernel, BoundaryFactorAndMeasures) {
  EXPECT_DOUBLE_EQ(PhotonKernel::boundaryFactor(64, 64), 63.0 / 64.0);
  EXPECT_DOUBLE_EQ(PhotonKernel::boundaryFactor(63, 64), 1.0);        // fewer than k: the whole ball
  EXPECT_DOUBLE_EQ(PhotonKernel::boundaryFactor(64, 64, true), 1.0);  // fixed radius
  EXPECT_DOUBLE_EQ(PhotonKernel::boundaryFactor(1, 1), 1.0);
  EXPECT_DOUBLE_EQ(PhotonKernel::knnRadius2(64, 64, 0.25, 2.0), 0.25);
  EXPECT_DOUBLE_EQ(PhotonKernel::knnRadius2(10, 64, 0.25, 2.0), 4.0);
  EXPECT_NEAR(PhotonKernel::ball(1.0, 4.0), 1.0 / (4.0 / 3.0 * kPi * 8.0), 1e-15);
  EXPECT_NEAR(PhotonKernel::ball(1.0, 4.0, 0.5), 2.0 / (4.0 / 3.0 * kPi * 8.0), 1e-15);
  EXPECT_NEAR(PhotonKernel::disc(1.0, 4.0), 1.0 / (4.0 * kPi), 1e-15);
}

namespace {

// Uniform photons in the unit cube, all travelling along d (a collimated
// beam, the hardest case for a directional representation), unit total flux
// per unit volume.
PhotonMap beamMap(const Vec3& d, int n, uint64_t seed) {
  RNG rng(seed);
  std::vector<Photon> ph(static_cast<size_t>(n));
  for (Photon& p : ph) {
    for (int a = 0; a < 3; ++a) p.p[a] = float(rng.uniform());
    for (int a = 0; a < 3; ++a) p.power[a] = float(1.0 / n);
    p.dir[0] = float(d.x), p.dir[1] = float(d.y), p.dir[2] = float(d.z);
    p.sigma = 1;
  }
  PhotonMap m;
  m.build(std::move(ph), 0.1);
  return m;
}

}  // namespace

// Known answer: a uniform collimated field of unit flux density has
// L(x, wo) = p(d . wo) exactly (the kernel estimate's mean, away from the
// cube's faces). The cache, looked up towards the eye, gives it within the
// kernel estimate's own noise for HG and Schlick up to |g| = 0.9, and gives
// up (false) for a direction that does not point at the eye.
TEST(ViewCache, CollimatedFieldIsThePhaseFunction) {
  const Vec3 d = normalize(Vec3(1, -0.3, 0.4));
  const int n = 40000, k = 64;
  const PhotonMap map = beamMap(d, n, 3);
  const std::vector<PhaseFunction> phases = {PhaseFunction::hg(-0.9), PhaseFunction::isotropic(),
                                             PhaseFunction::hg(0.6), PhaseFunction::hg(0.9),
                                             PhaseFunction::schlick(0.9)};
  std::vector<const PhaseFunction*> ptrs;
  for (const PhaseFunction& p : phases) ptrs.push_back(&p);
  ViewRadianceCache::Settings s;
  s.k = k;
  s.maxRadius = 0.5;
  s.spacing = 0.05;
  s.phases = {ptrs[0], ptrs[1], ptrs[2], ptrs[3]};  // kMaxPhases: the Schlick one is matched by value below
  // Eyes at different angles to the beam: forward, side and back scattering.
  for (const Vec3& eye : {Vec3(0.5, 0.5, 0.5) + d * 20.0, Vec3(0.5, 0.5, 20), Vec3(0.5, 0.5, 0.5) - d * 20.0}) {
    s.eye = eye;
    ViewRadianceCache cache;
    cache.build(map, s, nullptr, nullptr);
    ASSERT_FALSE(cache.empty());
    const Vec3 x(0.43, 0.52, 0.61);
    const Vec3 wo = normalize(eye - x);
    for (size_t i = 0; i < 4; ++i) {
      RGB v;
      ASSERT_TRUE(cache.eval(x, wo, phases[i], &v));
      // Relative standard deviation of a k-NN density estimate ~ 1/sqrt(k);
      // trilinear interpolation of 8 correlated estimates does not raise it.
      const double expect = phases[i].eval(dot(d, wo));
      EXPECT_NEAR(v[0], expect, 4 * expect / std::sqrt(double(k))) << "phase " << i << " eye " << eye.z;
    }
    RGB v;
    EXPECT_FALSE(cache.eval(x, wo, phases[4], &v));                                // a fifth phase function is not held
    EXPECT_FALSE(cache.eval(x, normalize(wo + Vec3(0.01, 0, 0)), phases[3], &v));  // not towards the eye
  }
  // A fixed radius (later passes) gives the same answer with no boundary factor.
  s.eye = Vec3(0.5, 0.5, 20);
  ViewRadianceCache fixed;
  fixed.build(
      map, s, [](const Vec3&) { return 0.12; }, nullptr);
  const Vec3 x(0.5, 0.47, 0.55);
  RGB v;
  ASSERT_TRUE(fixed.eval(x, normalize(s.eye - x), phases[3], &v));
  const double expect = phases[3].eval(dot(d, normalize(s.eye - x)));
  const double expectedCount = n * 4.0 / 3.0 * kPi * std::pow(0.12, 3);
  EXPECT_NEAR(v[0], expect, 4 * expect / std::sqrt(expectedCount));
}

// Known answer for the lattice's interpolation: photons of a Gaussian cloud
// (sigma 0.2, isotropic phase), a fixed kernel radius r = 0.05 and the
// default ratio h = 1.5 r. At random points near the peak the cache is
// compared with the exact kernel estimate of the same photons at the same
// point, so the photons' noise cancels and what is left is the
// interpolation's error. Plain trilinear interpolation reads the peak low by
// (h^2/12) sum_a d2L/dx_a^2 / L = 3 h^2 / (12 sigma^2) = 3.5% (beside the
// kernel's own 1.9%, shared by both); with the curvature term it is exact for
// quadratics and the rest is of higher order (~0.1%).
TEST(ViewCache, InterpolationAddsNoSecondOrderSmoothing) {
  constexpr int kPhotons = 400000;
  constexpr double kSigma = 0.2, kR = 0.05;
  RNG rng(7);
  std::vector<Photon> ph(static_cast<size_t>(kPhotons));
  for (Photon& p : ph) {
    for (int a = 0; a < 3; ++a) {
      // Box-Muller: a normal deviate per axis.
      const double u1 = std::max(rng.uniform(), 1e-300), u2 = rng.uniform();
      p.p[a] = float(kSigma * std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2));
      p.power[a] = float(1.0 / kPhotons);
    }
    p.dir[0] = 0, p.dir[1] = 0, p.dir[2] = 1;
    p.sigma = 1;
  }
  PhotonMap map;
  map.build(std::move(ph), 0.05);
  const PhaseFunction iso = PhaseFunction::isotropic();
  ViewRadianceCache cache;
  ViewRadianceCache::Settings s;
  s.eye = Vec3(0, 0, 6);
  s.spacing = 1.5 * kR;
  s.phases = {&iso};
  cache.build(map, s, [](const Vec3&) { return kR; }, {});
  double sumCache = 0, sumExact = 0;
  Neighbors nb;
  RNG pick(11);
  for (int i = 0; i < 4000; ++i) {
    const Vec3 x(0.2 * (pick.uniform() - 0.5), 0.2 * (pick.uniform() - 0.5), 0.2 * (pick.uniform() - 0.5));
    RGB v;
    ASSERT_TRUE(cache.eval(x, normalize(s.eye - x), iso, &v));
    map.radius(x, kR, &nb);
    double exact = 0;
    for (size_t j = 0; j < nb.size(); ++j) exact += map[nb.index[j]].power[0];
    sumExact += exact * iso.eval(1.0) * PhotonKernel::ball(1.0, kR * kR);
    sumCache += v[0];
  }
  const double rel = sumCache / sumExact - 1;
  std::printf("cache / exact gathers - 1 near the peak: %+.4f\n", rel);
  EXPECT_LT(std::abs(rel), 0.006);
}

namespace {

// A box of homogeneous medium lit by the sun from the side and behind the
// camera's plane, camera on +z; the phase function under test.
std::string boxScene(const std::string& phase, const std::string& render) {
  return "{\"camera\": {\"position\": [0, 0, 3], \"look_at\": [0, 0, 0], \"fov\": 28, \"resolution\": [16, 12]},"
         " \"lights\": [{\"type\": \"directional\", \"direction\": [-1, -0.3, -0.5], \"irradiance\": 3}],"
         " \"media\": [{\"type\": \"homogeneous\", \"min\": [-0.6, -0.5, -0.5], \"max\": [0.6, 0.5, 0.5],"
         " \"sigma_s\": 4, \"sigma_a\": 0.4, \"phase\": " +
         phase +
         "}],"
         " \"render\": {" +
         render + "}}";
}

// Mean of each of the 4 x 3 blocks of 4 x 4 pixels (channel 0).
std::vector<double> blockMeans(const Image& img) {
  std::vector<double> m(12, 0.0);
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 16; ++x) m[size_t((y / 4) * 4 + x / 4)] += img.rgb[size_t(y * 16 + x) * 3] / 16.0;
  return m;
}

struct Spread {
  std::vector<double> mean, sd;  // over seeds, per block
};
Spread spread(const std::vector<std::vector<double>>& runs) {
  Spread s;
  const size_t B = runs[0].size(), n = runs.size();
  s.mean.assign(B, 0), s.sd.assign(B, 0);
  for (const auto& r : runs)
    for (size_t b = 0; b < B; ++b) s.mean[b] += r[b] / double(n);
  for (const auto& r : runs)
    for (size_t b = 0; b < B; ++b) s.sd[b] += sqr(r[b] - s.mean[b]) / double(n - 1);
  for (double& v : s.sd) v = std::sqrt(v);
  return s;
}

// Cache (the default) against exact gathers (gather.cache = false), each
// over independent photon seeds: in every block the two means over the seeds
// differ by less than 3 standard errors of that difference (from the seeds'
// own spread, so the tolerance is the estimate's noise). A cache whose bias
// exceeds the passes' noise fails (the two-band cache did, by up to
// several ten standard errors, at g = 0.9 and -0.9).
void expectCacheAgrees(const std::string& phase, const std::string& extra, int passes,
                       const std::function<std::string(const std::string&)>& scene = {}) {
  constexpr int kSeeds = 8;
  std::vector<std::vector<double>> cached, exact;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const std::string render = "\"spp\": 2, \"seed\": " + std::to_string(seed) +
                               ", \"photons\": {\"volume\": 6000}, \"march\": {\"mode\": \"fixed\", \"step\": 0.05},"
                               " \"progressive\": {\"passes\": " +
                               std::to_string(passes) + "}" + extra;
    auto json = [&](const std::string& r) { return scene ? scene(r) : boxScene(phase, r); };
    const RenderResult c = renderJson(json(render), ".", 2);
    const RenderResult e = renderJson(json(render + ", \"gather\": {\"cache\": false}"), ".", 2);
    if (passes > 1 && !scene) {
      // Rebuilt in the last pass at its radius: the spacing is h_1 (r_i / r_1).
      const RenderResult one = renderJson(
          json("\"spp\": 1, \"seed\": " + std::to_string(seed) + ", \"photons\": {\"volume\": 6000}" + extra), ".", 2);
      const double h1 = one.stats.real("photons.volume.view_cache_spacing");
      const double hN = c.stats.real("photons.volume.view_cache_spacing");
      EXPECT_NEAR(hN, h1 * std::cbrt(progressiveRadiusRatio(passes - 1, 2.0 / 3.0)), 1e-6 * h1);
    }
    EXPECT_GT(c.stats.integer("cache_lookups"), e.stats.integer("cache_lookups")) << phase;
    EXPECT_EQ(e.stats.integer("cache_lookups"), 0u) << phase;
    cached.push_back(blockMeans(c.image));
    exact.push_back(blockMeans(e.image));
  }
  const Spread sc = spread(cached), se = spread(exact);
  double worst = 0;
  for (size_t b = 0; b < sc.mean.size(); ++b) {
    const double stderrDiff = std::sqrt((sqr(sc.sd[b]) + sqr(se.sd[b])) / kSeeds);
    const double z = (sc.mean[b] - se.mean[b]) / std::max(stderrDiff, 1e-12);
    worst = std::max(worst, std::abs(z));
    EXPECT_LT(std::abs(z), 3.0) << phase << extra << " passes " << passes << " block " << b << ": cache " << sc.mean[b]
                                << " exact " << se.mean[b] << " (sd " << sc.sd[b] << ", " << se.sd[b] << ")";
  }
  std::printf("%s%s passes %d: worst |z| %.2f\n", phase.c_str(), extra.c_str(), passes, worst);
}

}  // namespace

TEST(ViewCache, AgreesWithExactGathersFirstPass) {
  for (const std::string g : {"-0.9", "0", "0.6", "0.9"})
    expectCacheAgrees("{\"type\": \"hg\", \"g\": " + g + "}", "", 1);
  expectCacheAgrees("{\"type\": \"schlick\", \"k\": 0.9}", "", 1);
  // Single scattering in the map too (volume_direct = "photons"): a
  // collimated part, where a two-band representation is furthest off.
  expectCacheAgrees("{\"type\": \"hg\", \"g\": 0.9}", ", \"volume_direct\": \"photons\"", 1);
}

// Later passes: the cache is rebuilt from each pass's photons at that pass's
// radius r_i, so the running mean of the passes still agrees.
TEST(ViewCache, AgreesWithExactGathersOverPasses) {
  for (const std::string g : {"-0.9", "0.9"}) expectCacheAgrees("{\"type\": \"hg\", \"g\": " + g + "}", "", 4);
}

// The surface irradiance cache (Christensen 1999) is rebuilt every pass
// too: each point's estimate at the pass's radius r_i, and lookups only from
// points within their own r_i, so the running mean of cached passes agrees
// with exact gathers. A floor and a wall lit by a point light: the indirect
// map is what the camera sees beside direct light.
TEST(ViewCache, SurfaceIrradianceCacheAgreesOverPasses) {
  auto scene = [](const std::string& render) {
    return "{\"camera\": {\"position\": [0, 1, 3], \"look_at\": [0, 0.3, 0], \"fov\": 50, \"resolution\": [16, 12]},"
           " \"lights\": [{\"type\": \"point\", \"position\": [0.5, 1.2, 0.5], \"intensity\": 3}],"
           " \"shapes\": [{\"type\": \"quad\", \"corner\": [-1.5, 0, 1.5], \"u\": [3, 0, 0], \"v\": [0, 0, -3]},"
           " {\"type\": \"quad\", \"corner\": [-1.5, 0, -1], \"u\": [3, 0, 0], \"v\": [0, 2, 0]}],"
           " \"render\": {" +
           render + ", \"photons\": {\"indirect\": 4000}}}";
  };
  auto render = [&](int seed, bool cache) {
    return renderJson(scene("\"spp\": 2, \"seed\": " + std::to_string(seed) + ", \"progressive\": {\"passes\": 4}" +
                            (cache ? "" : ", \"gather\": {\"cache\": false}")),
                      ".", 2);
  };
  constexpr int kSeeds = 8;
  std::vector<std::vector<double>> cached, exact;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const RenderResult c = render(seed, true), e = render(seed, false);
    ASSERT_TRUE(c.stats.has("photons.indirect.cache_points"));  // there in the last pass
    EXPECT_GT(c.stats.integer("cache_lookups"), 0u);
    EXPECT_EQ(e.stats.integer("cache_lookups"), 0u);
    cached.push_back(blockMeans(c.image));
    exact.push_back(blockMeans(e.image));
  }
  const Spread sc = spread(cached), se = spread(exact);
  double worst = 0;
  for (size_t b = 0; b < sc.mean.size(); ++b) {
    const double z = (sc.mean[b] - se.mean[b]) / std::max(std::sqrt((sqr(sc.sd[b]) + sqr(se.sd[b])) / kSeeds), 1e-12);
    worst = std::max(worst, std::abs(z));
    EXPECT_LT(std::abs(z), 3.0) << "block " << b << ": cache " << sc.mean[b] << " exact " << se.mean[b];
  }
  std::printf("surface: worst |z| %.2f\n", worst);
}

// The volume caustic map (light from a glass sphere, scattered once) on
// camera rays goes through the view cache too, rebuilt every pass; its
// two-band beam-mode cache now serves only rays that are not camera rays in
// the first pass, whose share of the mean is 1/N.
TEST(ViewCache, VolumeCausticAgreesOverPasses) {
  auto scene = [](std::string render) {
    const std::string key = "\"volume\": 6000";
    render.replace(render.find(key), key.size(),
                   key + ", \"volume_caustic\": 6000, \"indirect\": 2000, \"caustic\": 2000");
    return "{\"camera\": {\"position\": [0, 0.5, 2.6], \"look_at\": [0, 0.1, 0], \"fov\": 45, \"resolution\": [16, "
           "12]},"
           " \"lights\": [{\"type\": \"point\", \"position\": [0, 1.5, 0], \"intensity\": 20}],"
           " \"materials\": {\"glass\": {\"type\": \"glass\"}},"
           " \"shapes\": [{\"type\": \"quad\", \"corner\": [-2, -0.6, 2], \"u\": [4, 0, 0], \"v\": [0, 0, -4]},"
           " {\"type\": \"sphere\", \"center\": [0, 0.5, 0], \"radius\": 0.3, \"material\": \"glass\"}],"
           " \"media\": [{\"type\": \"homogeneous\", \"min\": [-1, -0.6, -1], \"max\": [1, 1.2, 1], \"sigma_s\": 0.5,"
           " \"phase\": {\"type\": \"hg\", \"g\": 0.6}}], \"render\": {" +
           render + "}}";
  };
  expectCacheAgrees("volume caustic", "", 4, scene);
}
