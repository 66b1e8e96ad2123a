// Format 1.1, path tracer: equiangular distances towards emissive media,
// MIS with free flights (integrators/emission_distance.h; issue #13).
//
// - the equiangular sampler against its pdf (chi-square, Kulla & Fajardo
//   2012 eqs. 5-6), with negative controls;
// - the free-flight stand-in is exact where it can be (homogeneous medium:
//   sigma_t exp(-sigma_t (t - a))), and the weights sum to 1;
// - unbiasedness: single scattering of a small emitting ball inside a thin
//   homogeneous slab, pixel means with and without the new technique against
//   a deterministic quadrature;
// - the heavy tail: the same scene at 1 spp, the share of the second moment
//   carried by the samples above 8x the mean, and the per-sample variance,
//   fall by a clear factor.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <vector>

#include "chi2.h"
#include "integrators/emission_distance.h"
#include "seed_scenes.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

struct EqCase {
  Vec3 c;
  double a, b;
};

// Rays along +z from the origin; the point c off the line, on it, past the
// segment's end and behind its start.
const EqCase kCases[] = {
    {Vec3(0.3, 0.1, 1.2), 0.0, 3.0},   {Vec3(0.003, 0.0, 0.8), 0.7, 0.9},  // next to the line: a sharp peak
    {Vec3(0.05, 0.0, 5.0), 0.5, 2.5},                                      // beyond b
    {Vec3(1.5, -0.5, -1.0), 0.0, 0.7},                                     // behind a
    {Vec3(0.01, 0.02, 1.0), 0.9, 1.1},                                     // tight peak inside a short segment
};

}  // namespace

TEST(EquiangularSampler, MatchesPdfChiSquare) {
  const Ray r{Vec3(0, 0, 0), Vec3(0, 0, 1)};
  const double alpha = sidakAlpha(0.01, int(std::size(kCases)));
  for (const EqCase& k : kCases) {
    EquiangularSampler eq;
    ASSERT_TRUE(eq.init(r, k.c, k.a, k.b));
    const Chi2Result res = chi2Test1D([&](RNG& rng) { return eq.sample(rng.uniform()); },
                                      [&](double t) { return eq.pdf(t); }, k.a, k.b, 64, 200000);
    EXPECT_TRUE(res.passes(alpha)) << "c " << k.c.x << " " << k.c.y << " " << k.c.z << ": p " << res.pValue << " "
                                   << res.message;
  }
}

// On the line D is clamped to 1e-7 (b - a): too sharp a peak to bin, but
// the samples stay in [a, b] and the pdf finite and normalised (midpoints
// in theta, where the pdf is smooth: integral of p(t) dt/dtheta dtheta).
TEST(EquiangularSampler, OnTheLineStaysFinite) {
  const Ray r{Vec3(0, 0, 0), Vec3(0, 0, 1)};
  EquiangularSampler eq;
  ASSERT_TRUE(eq.init(r, Vec3(0, 0, 0.8), 0.2, 2.0));
  RNG rng(5);
  for (int i = 0; i < 10000; ++i) {
    const double t = eq.sample(rng.uniform());
    ASSERT_TRUE(t >= 0.2 && t <= 2.0) << t;
    ASSERT_TRUE(std::isfinite(eq.pdf(t)) && eq.pdf(t) > 0) << t;
  }
  double mass = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double th = eq.thetaA + (i + 0.5) / n * (eq.thetaB - eq.thetaA);
    const double t = eq.delta + eq.D * std::tan(th);
    mass += eq.pdf(t) * eq.D / sqr(std::cos(th)) * (eq.thetaB - eq.thetaA) / n;
  }
  EXPECT_NEAR(mass, 1.0, 1e-6);
}

// Negative controls: a sampler drawn towards the wrong point, and the pdf of
// uniform distances, must both fail against the pdf.
TEST(EquiangularSampler, NegativeControls) {
  const Ray r{Vec3(0, 0, 0), Vec3(0, 0, 1)};
  EquiangularSampler eq, wrong;
  ASSERT_TRUE(eq.init(r, Vec3(0.3, 0.1, 1.2), 0, 3));
  ASSERT_TRUE(wrong.init(r, Vec3(0.3, 0.1, 1.35), 0, 3));
  const Chi2Result shifted = chi2Test1D([&](RNG& rng) { return wrong.sample(rng.uniform()); },
                                        [&](double t) { return eq.pdf(t); }, 0, 3, 64, 200000);
  EXPECT_LT(shifted.pValue, 1e-6) << "a centre moved by 0.15 must be detected";
  const Chi2Result uniform =
      chi2Test1D([&](RNG& rng) { return eq.sample(rng.uniform()); }, [&](double) { return 1.0 / 3; }, 0, 3, 64, 200000);
  EXPECT_LT(uniform.pValue, 1e-6);
}

namespace {

constexpr double kSlabZ = 0.6, kSigmaS = 0.8, kSigmaA = 0.2, kEmitScale = 40;

// A thin homogeneous slab |z| < kSlabZ (isotropic, albedo 0.8) holding the
// emitting (non-extinguishing) ball; a camera on the z axis with a tiny
// field of view, so every pixel sees nearly the same ray; single scattering.
std::string slabScene(int res, int spp, int seed, const char* distance, double guiding = 0) {
  char buf[2048];
  std::snprintf(buf, sizeof buf, R"({"camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov": 0.2,
                       "resolution": [%d, %d]},
      "media": [{"type": "homogeneous", "min": [-1, -1, %g], "max": [1, 1, %g], "sigma_a": %g, "sigma_s": %g},
                {"type": "vdb", "file": "ball.vdb", "sigma_a": 0, "sigma_s": 0,
                 "emission": {"grid": "density", "scale": %g}}],
      "render": {"integrator": "path", "spp": %d, "seed": %d, "max_depth": 1,
                 "emission_distance": "%s", "emission_guiding": %g}})",
                res, res, -kSlabZ, kSlabZ, kSigmaA, kSigmaS, kEmitScale, spp, seed, distance, guiding);
  return buf;
}

// Single scattering along the camera's central ray x(z) = (0, 0, z):
// integral over |z| < kSlabZ of T_cam(z) sigma_s / (4 pi) E(z) dz, with
// E(z) = integral of eps(y) exp(-sigma_t |x - y|) / |x - y|^2 dV over the
// ball (inside the slab, no extinction of its own). Midpoints: 600 in z,
// 1/4 voxel in the ball.
double singleScatterQuadrature(const Scene& scene, const Vec3& centre) {
  auto ctx = scene.media.makeContext();
  const double h = 0.00625, sigmaT = kSigmaS + kSigmaA;
  std::vector<std::pair<Vec3, double>> pts;
  for (double x = -0.125 + 0.5 * h; x < 0.125; x += h)
    for (double y = -0.125 + 0.5 * h; y < 0.125; y += h)
      for (double z = -0.125 + 0.5 * h; z < 0.125; z += h) {
        const Vec3 p = centre + Vec3(x, y, z);
        const double e = scene.media.emission(p, *ctx).r;
        if (e > 0) pts.push_back({p, e * h * h * h});
      }
  const int nz = 600;
  const double dz = 2 * kSlabZ / nz;
  double L = 0;
  for (int i = 0; i < nz; ++i) {
    const double z = -kSlabZ + (i + 0.5) * dz;
    const Vec3 x(0, 0, z);
    double E = 0;
    for (const auto& [y, w] : pts) {
      const double d = length(y - x);
      E += w * std::exp(-sigmaT * d) / (d * d);
    }
    L += std::exp(-sigmaT * (kSlabZ - z)) * kSigmaS / (4 * kPi) * E * dz;
  }
  return L;
}

}  // namespace

// In a homogeneous medium the stand-in is the free-flight density itself;
// the weights sum to 1 and prefer the equiangular technique near c.
TEST(EmissionDistanceWeights, ProxyExactInHomogeneousMedium) {
  const std::string dir = tempDir();
  writeEmitterBall(dir + "/ball.vdb", Vec3(0.3, 0, 0));
  auto scene = buildScene(parseSceneText(slabScene(4, 1, 0, "mis"), "test.json", dir));
  auto ctx = scene->media.makeContext();
  const Ray r{Vec3(0, 0, 3), Vec3(0, 0, -1)};
  EmissionDistance ed;
  RNG rng(3);
  ASSERT_TRUE(ed.begin(scene->media, r, kInfinity, rng, *ctx));
  const double a = ed.sampler().a, b = ed.sampler().b;
  EXPECT_NEAR(a, 3 - kSlabZ, 1e-9);
  EXPECT_NEAR(b, 3 + kSlabZ, 1e-9);
  const double sigmaT = kSigmaS + kSigmaA;
  // Away from the ball the stand-in is the homogeneous slab's sigma_t T
  // (the ball's own coefficients are 0).
  for (double t : {a + 0.01, a + 0.3, b - 0.05}) {
    EXPECT_NEAR(ed.weightEquiangular(t) + ed.weightFreeFlight(t), 1.0, 1e-12);
    const double q = sigmaT * std::exp(-sigmaT * (t - a));
    const double p = ed.pdf(t);
    EXPECT_NEAR(ed.weightEquiangular(t), p * p / (p * p + q * q), 1e-9) << "t " << t;
  }
  EXPECT_EQ(ed.weightEquiangular(b + 0.1), 0.0) << "outside the segment only free flights count";
}

// Unbiasedness: with and without the equiangular technique, and with the
// continuation guided towards the emission (render.emission_guiding: the
// vertex's NEE and the pick-up along the continuation then compare the
// mixture pdf), the image mean equals the quadrature within 4 standard
// errors (of the pixel spread) plus 0.5% (the quadrature and the pixel
// footprint).
TEST(EmissionDistanceRender, SingleScatterMatchesQuadrature) {
  for (const Vec3& centre : {Vec3(0.3, 0, 0.1), Vec3(0.13, 0, 0.2)}) {
    const std::string dir = tempDir();
    writeEmitterBall(dir + "/ball.vdb", centre);
    auto scene = buildScene(parseSceneText(slabScene(16, 1, 0, "mis"), "test.json", dir));
    const double Lq = singleScatterQuadrature(*scene, centre);
    ASSERT_GT(Lq, 0.005);
    for (const char* mode : {"free_flight", "mis", "mis+guiding"}) {
      const bool guided = std::string(mode) == "mis+guiding";
      const RenderResult r = renderJson(slabScene(16, 256, 7, guided ? "mis" : mode, guided ? 0.5 : 0), dir);
      const ImageStats s = imageStats(r.image);
      std::printf("ball at x %.2f, %s: mean %.6f stderr %.6f, quadrature %.6f\n", centre.x, mode, s.mean[0],
                  s.stderr_[0], Lq);
      EXPECT_NEAR(s.mean[0], Lq, 4 * s.stderr_[0] + 0.005 * Lq) << mode << " ball at x " << centre.x;
      if (guided) {
        EXPECT_EQ(r.settings.at("emission_guiding"), "0.5");
        continue;
      }
      EXPECT_LT(s.stderr_[0], 0.01 * Lq) << "the test must resolve 4% errors";
      EXPECT_EQ(r.settings.at("emission_distance"), mode);
    }
  }
}

namespace {

struct Tail {
  double mean = 0, varPerSample = 0, shareAbove16 = 0, shareAbove8 = 0, shareTop1 = 0, maxRatio = 0;
};

// 1-spp pixels as samples (red channel).
Tail tailOf(const Image& img) {
  const size_t n = size_t(img.width) * img.height;
  std::vector<double> x(n);
  for (size_t i = 0; i < n; ++i) x[i] = img.rgb[i * 3];
  Tail t;
  t.mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  double m2 = 0, m2hi = 0, m2hi8 = 0;
  for (double v : x) {
    m2 += v * v;
    if (v > 16 * t.mean) m2hi += v * v;
    if (v > 8 * t.mean) m2hi8 += v * v;
    t.maxRatio = std::max(t.maxRatio, v / t.mean);
    t.varPerSample += sqr(v - t.mean);
  }
  t.varPerSample /= double(n - 1);
  t.shareAbove16 = m2 > 0 ? m2hi / m2 : 0;
  t.shareAbove8 = m2 > 0 ? m2hi8 / m2 : 0;
  std::sort(x.begin(), x.end(), std::greater<double>());
  double top = 0;
  for (size_t i = 0; i < n / 100; ++i) top += x[i] * x[i];
  t.shareTop1 = m2 > 0 ? top / m2 : 0;
  return t;
}

}  // namespace

// The heavy tail: the ball close to the camera ray in a long thin slab, so
// free-flight vertices rarely land where the in-scattered emission peaks.
// 128 x 128 samples each (1 spp, seeded, deterministic); the thresholds
// leave a factor of about 2 of margin on the measured values.
TEST(EmissionDistanceRender, HeavyTailReduced) {
  const std::string dir = tempDir();
  const Vec3 centre(0.13, 0, 0.2);
  writeEmitterBall(dir + "/ball.vdb", centre);
  Tail t[2];
  for (int k = 0; k < 2; ++k) {
    const char* mode = k == 0 ? "free_flight" : "mis";
    const RenderResult r = renderJson(slabScene(128, 1, 11, mode), dir);
    t[k] = tailOf(r.image);
    std::printf(
        "%s: mean %.5f, variance per sample %.3g, second moment above 16x mean %.3f, above 8x %.3f, "
        "of the top 1%% %.3f, largest %.1fx\n",
        mode, t[k].mean, t[k].varPerSample, t[k].shareAbove16, t[k].shareAbove8, t[k].shareTop1, t[k].maxRatio);
  }
  // Measured: variance 0.0458 -> 0.0107 (4.3x), share above 8x the mean
  // 0.30 -> 0.06, largest 21.8x -> 14.5x.
  EXPECT_GT(t[0].varPerSample, 2.5 * t[1].varPerSample);
  EXPECT_GT(t[0].shareAbove8, 0.15) << "the scene must have a heavy tail without the new technique";
  EXPECT_LT(t[1].shareAbove8, 0.4 * t[0].shareAbove8);
  EXPECT_LT(t[1].maxRatio, t[0].maxRatio);
}

namespace {

// A diffuse floor (y = 0) under a small ball (radius 0.1 at height 0.3)
// that emits and scatters strongly (albedo 0.9); the camera sees one floor
// point beside the ball through a tiny field of view. The floor's light
// scattered by the ball reaches that point only through BSDF-sampled
// directions that hit the ball (a small solid angle) unless the
// continuation is guided towards the emission.
std::string floorScene(int res, int spp, int seed, double guiding) {
  char buf[2048];
  std::snprintf(buf, sizeof buf, R"({"camera": {"position": [0.4, 1.5, 1.5], "look_at": [0.4, 0, 0], "fov": 0.2,
                       "resolution": [%d, %d]},
      "materials": {"floor": {"type": "diffuse", "albedo": 0.8}},
      "shapes": [{"type": "quad", "corner": [-3, 0, 3], "u": [6, 0, 0], "v": [0, 0, -6], "material": "floor"}],
      "media": [{"type": "vdb", "file": "ball.vdb", "sigma_a": 1, "sigma_s": 9,
                 "emission": {"grid": "density", "scale": 20}}],
      "render": {"integrator": "path", "spp": %d, "seed": %d, "max_depth": 16, "emission_guiding": %g}})",
                res, res, spp, seed, guiding);
  return buf;
}

}  // namespace

// Guiding: the floor point's per-sample variance and the share of its
// second moment in the samples above 8x the mean fall by a clear factor,
// and its mean stays within 4 standard errors (of the difference).
TEST(EmissionDistanceRender, GuidingReducesFloorVariance) {
  const std::string dir = tempDir();
  writeEmitterBall(dir + "/ball.vdb", Vec3(0, 0.3, 0));
  Tail t[2];
  for (int k = 0; k < 2; ++k) {
    const double g = k == 0 ? 0.0 : 0.25;
    const RenderResult r = renderJson(floorScene(128, 1, 13, g), dir);
    t[k] = tailOf(r.image);
    std::printf("guiding %.2f: mean %.5f, variance per sample %.3g, second moment above 8x mean %.3f, largest %.1fx\n",
                g, t[k].mean, t[k].varPerSample, t[k].shareAbove8, t[k].maxRatio);
  }
  const double n = 128.0 * 128.0;
  EXPECT_NEAR(t[0].mean, t[1].mean, 4 * std::sqrt((t[0].varPerSample + t[1].varPerSample) / n));
  // Measured: variance 0.0319 -> 0.00479 (6.7x), share of the second
  // moment above 8x the mean 0.96 -> 0.42.
  EXPECT_GT(t[0].varPerSample, 3 * t[1].varPerSample);
  EXPECT_LT(t[1].shareAbove8, 0.7 * t[0].shareAbove8);
}
