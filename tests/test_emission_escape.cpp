// Format 1.1: the emissive-voxel sampler's escape weights (issue #13).
//
// NEE towards emissive media picks voxel i with probability w_i / W and a
// point in its dual cell (media/vdb_medium.cpp). With
// render.emission_sampler "escape" (opt-in) w_i = e_i V_i: e_i the
// largest channel of the voxel's emission, V_i = max(0.05, the mean over
// the six axis directions of exp(-optical depth from the voxel's centre to
// the emission box's face)). Only the sampling changes, so:
//
// - the escape factor itself, known answer: a homogeneous emitting,
//   absorbing n^3 box, where voxel (i, j, k) has the distances h (c + 1/2)
//   and h (n - c - 1/2) to the faces along each axis; the volume pdf at
//   every voxel centre against the closed form, with and without the floor;
//   the light's power stays the raw one;
// - the directional pdf P_N (emissionLinePdf, the exact line integral of the
//   same weights) against the sampler's own directions, chi-square, on a box
//   dense enough that the weights change several times between its corner
//   and its core;
// - the NEE line estimator (direction from the sampler, emission along the
//   line over P_N) from a point beside a dense emitting ball: the same mean,
//   and a variance lower by a clear factor with the escape weights;
// - the image mean of an emitting, absorbing, scattering ball inside a
//   scattering box is the same with either sampler (4 standard errors).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "chi2.h"
#include "core/rng.h"
#include "seed_scenes.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

constexpr double kFloor = 0.05;  // VdbMedium::kEscapeFloor

// A homogeneous n^3 box (voxels 0..n-1, voxel h, origin 0), density 1,
// emitting colour 1 from the density grid; sigma_a as given.
std::unique_ptr<Scene> boxScene(const std::string& dir, int n, double h, double sigmaA, const std::string& sampler) {
  writeGrids(dir + "/box.vdb", {makeBoxGrid(n, n, n, 1.0, h, openvdb::Vec3d(0, 0, 0))});
  char buf[1024];
  std::snprintf(buf, sizeof buf, R"({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
    "media": [{"type": "vdb", "file": "box.vdb", "sigma_a": %g, "sigma_s": 0,
               "emission": {"grid": "density", "color": [1, 1, 1]}}],
    "render": {"emission_sampler": "%s"}})",
                sigmaA, sampler.c_str());
  return buildScene(parseSceneText(buf, "test.json", dir));
}

// Closed form of V for voxel c of the box, tau per voxel t.
double escapeClosedForm(const int c[3], int n, double t) {
  double v = 0;
  for (int a = 0; a < 3; ++a) v += std::exp(-t * (c[a] + 0.5)) + std::exp(-t * (n - c[a] - 0.5));
  return std::max(kFloor, v / 6);
}

}  // namespace

// The volume pdf at voxel centres equals V_i / (V_voxel sum_j V_j) with V
// in closed form: tau per voxel 0.5 (V 0.14 - 0.5, no floor) and 1.5 (the
// core's V under the floor).
TEST(EmissionEscape, FactorMatchesClosedFormOnHomogeneousBox) {
  const std::string dir = tempDir();
  const int n = 8;
  const double h = 0.1;
  for (double tau : {0.5, 1.5}) {
    auto scene = boxScene(dir, n, h, tau / h, "escape");
    auto ctx = scene->media.makeContext();
    double sum = 0, vmin = 1;
    for (int x = 0; x < n; ++x)
      for (int y = 0; y < n; ++y)
        for (int z = 0; z < n; ++z) {
          const int c[3] = {x, y, z};
          sum += escapeClosedForm(c, n, tau);
          vmin = std::min(vmin, escapeClosedForm(c, n, tau));
        }
    if (tau > 1)
      EXPECT_EQ(vmin, kFloor) << "the floor must bind in the core";
    else
      EXPECT_GT(vmin, 0.1);
    const double vol = h * h * h;
    for (int x = 0; x < n; ++x)
      for (int y = 0; y < n; ++y)
        for (int z = 0; z < n; ++z) {
          const int c[3] = {x, y, z};
          const Vec3 p((x + 0.3) * h, (y - 0.2) * h, (z + 0.1) * h);  // inside voxel c's dual cell
          const double want = escapeClosedForm(c, n, tau) / (sum * vol);
          EXPECT_NEAR(scene->media.emissionPdf(p, *ctx), want, 1e-5 * want) << tau << " " << x << y << z;
        }
    // The raw sampler: uniform; the light's power is the same either way.
    auto raw = boxScene(dir, n, h, tau / h, "emission");
    auto rctx = raw->media.makeContext();
    EXPECT_NEAR(raw->media.emissionPdf(Vec3(0.35, 0.42, 0.11), *rctx), 1 / (n * n * n * vol), 1e-5 / (n * n * n * vol));
    EXPECT_DOUBLE_EQ(raw->media.emissionPower(), scene->media.emissionPower());
    EXPECT_NEAR(scene->media.emissionPower(), 4 * kPi * n * n * n * vol, 1e-9);
  }
}

// Directions of sampleEmission from a point outside a dense emitting box
// (6 x 5 x 4 voxels of 0.1, values 1-5, sigma_t = 10 x value per unit: tau
// 1-5 per voxel, so the escape factors span the floor to ~0.5), binned on
// the sphere, against the integral of emissionLinePdf over each bin.
TEST(EmissionEscape, LinePdfMatchesSampledDirectionsChiSquare) {
  const std::string dir = tempDir();
  const std::string coefficients = R"("sigma_a": 6, "sigma_s": 4)";
  auto scene = emitterScene(dir, "", coefficients, R"(, "render": {"emission_sampler": "escape"})");
  auto ctx = scene->media.makeContext();
  // The weights do differ from the raw ones: the pdf ratio of a corner
  // voxel (value 1) to a core voxel (value 3), against the raw ratio 1/3.
  {
    auto raw = emitterScene(dir, "", coefficients, R"(, "render": {"emission_sampler": "emission"})");
    auto rctx = raw->media.makeContext();
    const Vec3 corner(0.3, -0.2, -0.2), core(0.5, 0.0, 0.0);
    const double ratioEscape = scene->media.emissionPdf(corner, *ctx) / scene->media.emissionPdf(core, *ctx);
    const double ratioRaw = raw->media.emissionPdf(corner, *rctx) / raw->media.emissionPdf(core, *rctx);
    EXPECT_GT(ratioEscape, 3 * ratioRaw) << "corner/core pdf ratio, escape " << ratioEscape << ", raw " << ratioRaw;
  }
  expectEmissionDirectionsMatchLinePdf(*scene, Vec3(0.05, 0.02, -0.03), 200000, 19);
}

namespace {

// A ball of radius 12 voxels of 1/120 (radius 0.1) at the origin, density
// 1, as "density" in dir/ball.vdb.
void writeDenseBall(const std::string& dir) {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setTransform(openvdb::math::Transform::createLinearTransform(1.0 / 120));
  g->setName("density");
  for (int x = -12; x <= 12; ++x)
    for (int y = -12; y <= 12; ++y)
      for (int z = -12; z <= 12; ++z)
        if (x * x + y * y + z * z <= 144) g->tree().setValue(openvdb::Coord(x, y, z), 1.0f);
  writeGrids(dir + "/ball.vdb", {g});
}

// That ball emitting (scale 20) and absorbing, sigma_a 120 (optical depth 1
// per voxel: the core is hidden, the light leaves from the outer voxel or
// two), alone.
std::unique_ptr<Scene> denseBall(const std::string& dir, const std::string& sampler) {
  const std::string json = R"({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
    "media": [{"type": "vdb", "file": "ball.vdb", "sigma_a": 120, "sigma_s": 0, "emission": {"grid": "density", "scale": 20}}],
    "render": {"emission_sampler": ")" +
                           sampler + R"("}})";
  return buildScene(parseSceneText(json, "test.json", dir));
}

}  // namespace

// The NEE line estimator from a point beside the dense ball, as the path
// tracer forms it: a direction from sampleEmission, the emission along it by
// ratio tracking (emissionAlong) over its solid-angle pdf P_N. Its mean, the
// radiance integrated over the ball's directions, is the same for both
// samplers (4 standard errors; their support is the same, V > 0 everywhere);
// the raw weights follow the chord through the ball while the radiance
// along it saturates at eps / sigma_t, so the grazing directions get a small
// P_N and a large ratio; the escape weights draw to the outer voxels, which
// the radiance comes from. Measured (seed 7): variance per sample 0.0107
// against 0.0011, 9.7x lower.
TEST(EmissionEscape, NeeVarianceLowerBesideDenseBall) {
  const std::string dir = tempDir();
  writeDenseBall(dir);
  const Vec3 p(0.3, 0.05, -0.02);
  const int n = 20000;
  double mean[2], var[2];
  const char* names[2] = {"emission", "escape"};
  for (int k = 0; k < 2; ++k) {
    auto scene = denseBall(dir, names[k]);
    auto ctx = scene->media.makeContext();
    RNG rng(7);
    double s = 0, s2 = 0;
    for (int i = 0; i < n; ++i) {
      Vec3 x;
      double pdfV;
      double y = 0;
      if (scene->media.sampleEmission(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), &x,
                                      &pdfV)) {
        const Vec3 w = normalize(x - p);
        const double pN = scene->media.emissionLinePdf(p, w, *ctx);
        if (pN > 0) y = scene->media.emissionAlong(Ray{p, w}, kInfinity, rng, *ctx).r / pN;
      }
      s += y;
      s2 += y * y;
    }
    mean[k] = s / n;
    var[k] = std::max(0.0, s2 / n - mean[k] * mean[k]);
    std::printf("sampler %s: NEE mean %.5f, variance per sample %.4g\n", names[k], mean[k], var[k]);
  }
  EXPECT_NEAR(mean[0], mean[1], 4 * std::sqrt((var[0] + var[1]) / n));
  EXPECT_LT(var[1], 0.5 * var[0]);
}

namespace {

// The dense ball, emitting, absorbing and scattering (sigma_a 60, sigma_s
// 30: albedo 1/3, optical depth 0.75 per voxel), at the centre of a
// scattering box [-1, 1]^3 (sigma_s 1, sigma_a 0.2); the camera looks
// through a tiny field of view at a point of the box beside the ball, so
// every pixel is a sample of nearly the same ray.
std::string ballScene(const std::string& dir, int res, int spp, int seed, const std::string& sampler) {
  writeDenseBall(dir);
  char buf[2048];
  std::snprintf(buf, sizeof buf, R"({"camera": {"position": [0.25, 0, 3], "look_at": [0.25, 0, 0], "fov": 0.2,
                       "resolution": [%d, %d]},
      "media": [{"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_a": 0.2, "sigma_s": 1},
                {"type": "vdb", "file": "ball.vdb", "sigma_a": 60, "sigma_s": 30,
                 "emission": {"grid": "density", "scale": 20}}],
      "render": {"integrator": "path", "spp": %d, "seed": %d, "max_depth": 8, "emission_sampler": "%s"}})",
                res, res, spp, seed, sampler.c_str());
  return buf;
}

struct Moments {
  double mean = 0, varPerSample = 0;
};
Moments momentsOf(const Image& img) {
  const size_t n = size_t(img.width) * img.height;
  Moments m;
  for (size_t i = 0; i < n; ++i) m.mean += img.rgb[i * 3];
  m.mean /= double(n);
  for (size_t i = 0; i < n; ++i) m.varPerSample += sqr(img.rgb[i * 3] - m.mean);
  m.varPerSample /= double(n - 1);
  return m;
}

}  // namespace

// 1 spp, 128 x 128 samples per sampler (seeded): the image means agree
// within 4 standard errors of the difference (the variances are printed;
// here, with multiple scattering in and around the ball, they are about
// equal).
TEST(EmissionEscape, ImageMeanIndependentOfSampler) {
  const std::string dir = tempDir();
  Moments m[2];
  const char* names[2] = {"emission", "escape"};
  for (int k = 0; k < 2; ++k) {
    const RenderResult r = renderJson(ballScene(dir, 128, 1, 41, names[k]), dir);
    EXPECT_EQ(r.settings.at("emission_sampler"), names[k]);
    m[k] = momentsOf(r.image);
    std::printf("sampler %s: mean %.5f, variance per sample %.4g\n", names[k], m[k].mean, m[k].varPerSample);
  }
  const double n = 128.0 * 128.0;
  EXPECT_NEAR(m[0].mean, m[1].mean, 4 * std::sqrt((m[0].varPerSample + m[1].varPerSample) / n));
  EXPECT_LT(std::sqrt(m[1].varPerSample / n), 0.02 * m[1].mean) << "the test must resolve 8% errors";
}
