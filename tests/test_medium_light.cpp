// The emissive media as one Light (world/medium_light.h): the light's
// direction sampling against its own pdf (chi-square, with a negative
// control), its place among the lights (next-event estimation, photon
// emission and emission aimed at specular shapes select it, emission aimed
// at the media does not), aimed emission's flux, and images: light is additive, so a scene lit
// by a quad light and by an emitting, scattering medium has the mean of the
// quad-only image plus the emission-only image, which checks the selection
// between the two and every MIS weight that involves the volume light
// (the free-flight pick-up, the equiangular distances, guiding).
#include <gtest/gtest.h>

#include <cmath>

#include "chi2.h"
#include "core/rng.h"
#include "lights/light_sampler.h"
#include "seed_scenes.h"
#include "test_util.h"
#include "world/medium_light.h"

using namespace murk;
using namespace murk::test;

namespace {

// The emissive box and a quad light above it.
std::unique_ptr<Scene> emitterWithQuadLight(const std::string& dir) {
  return test::emitterScene(
      dir,
      R"("lights": [{"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 8}],)");
}

}  // namespace

TEST(MediumLight, OneMoreLightForNeeAndPhotons) {
  const std::string dir = tempDir();
  auto scene = emitterWithQuadLight(dir);
  const Lights& lights = *scene->lights;
  ASSERT_EQ(lights.size(), 2u);
  ASSERT_EQ(lights.volumeLightIndex(), 1);
  EXPECT_EQ(lights.describedLights(), 1u);
  const Light& ml = lights.light(1);
  EXPECT_TRUE(ml.isVolume());
  EXPECT_FALSE(lights.light(0).isVolume());
  const double Pv = ml.power(lights.sceneSphere()).average(),
               Pq = lights.light(0).power(lights.sceneSphere()).average();
  EXPECT_DOUBLE_EQ(Pv, scene->media.emissionPower());
  // Photon emission chooses both by power, and so does emission aimed at
  // specular shapes; the point-sampled choice (the photon integrator's
  // direct estimate) and emission aimed at the media only the quad.
  EXPECT_NEAR(lights.emissionProbability(1), Pv / (Pv + Pq), 1e-12);
  EXPECT_NEAR(lights.emissionProbability(0) + lights.emissionProbability(1), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(lights.selectionProbability(0), 1.0);
  EXPECT_DOUBLE_EQ(lights.selectionProbability(1), 0.0);
  using Aimed = Lights::Aimed;
  EXPECT_TRUE(lights.canAim(Aimed::kAllLights));
  EXPECT_TRUE(lights.canAim(Aimed::kLightsOutsideMedia));
  EXPECT_TRUE(ml.canAim());
  EXPECT_DOUBLE_EQ(lights.aimProbability(0, Aimed::kLightsOutsideMedia), 1.0);
  EXPECT_DOUBLE_EQ(lights.aimProbability(1, Aimed::kLightsOutsideMedia), 0.0);
  EXPECT_NEAR(lights.aimProbability(1, Aimed::kAllLights), Pv / (Pv + Pq), 1e-12);
  EXPECT_NEAR(lights.totalPower().average(), Pv + Pq, 1e-9 * (Pv + Pq));
  // Its photons carry scattered light only; the quad's all light.
  EXPECT_TRUE(ml.photonsScatteredOnly());
  EXPECT_FALSE(lights.light(0).photonsScatteredOnly());
  // Next-event estimation selects both, the volume light with P > 0
  // everywhere (an isotropic emitter) and more where it is near.
  const LightSampler sampler(lights);
  const LightSampleContext nearBox{Vec3(0.55, 0.0, 0.0), Vec3(0, 0, 0)}, nearQuad{Vec3(0, 2.3, 0), Vec3(0, 0, 0)};
  const double pNear = sampler.pmf(nearBox, 1), pFar = sampler.pmf(nearQuad, 1);
  EXPECT_GT(pFar, 0);
  EXPECT_GT(pNear, pFar);
  EXPECT_NEAR(sampler.pmf(nearBox, 0) + pNear, 1.0, 1e-12);
  // Media without emission make no light.
  MediaSystem none;
  EXPECT_EQ(makeMediumLight(none), nullptr);
}

// Directions of MediumLight::sampleLine from p, binned on the sphere around
// the box, against the integral of pdfLine over each bin; the returned pdf
// equals pdfLine. Negative control: the same counts against a pdf made
// wrong by 10% on half the bins must fail.
TEST(MediumLight, SampleLineChiSquareAndPdf) {
  const std::string dir = tempDir();
  auto scene = emitterWithQuadLight(dir);
  auto ctx = scene->media.makeContext();
  const Light& ml = scene->lights->light(size_t(scene->lights->volumeLightIndex()));
  const Vec3 p(0.05, 0.02, -0.03);
  const int n = 100000;
  BoxDirectionBins bins;
  RNG rng(17);
  for (int k = 0; k < n; ++k) {
    LightSample s;
    ASSERT_TRUE(ml.sampleLine(p, rng.uniform(), rng.uniform(), rng, *ctx, &s));
    if (k % 1000 == 0) {
      EXPECT_NEAR(s.pdf, ml.pdfLine(p, s.wi, *ctx), 1e-12 * s.pdf);
    }
    bins.add(s.wi);
  }
  double total;
  const auto expect = BoxDirectionBins::expected(
      n, 30, [&](const Vec3& w) { return ml.pdfLine(p, w, *ctx); }, &total);
  EXPECT_NEAR(total, 1.0, 0.01) << "the directional pdf integrates to 1 over the box's directions";
  EXPECT_GT(bins.pValue(expect), 1e-3);
  std::vector<double> wrong = expect;
  for (size_t i = 0; i + 1 < wrong.size(); i += 2) wrong[i] *= 1.1;
  EXPECT_LT(bins.pValue(wrong), 1e-6) << "negative control";
}

namespace {

// A diffuse floor under a scattering slab (HG 0.3) that emits or not, lit
// by a quad light or not (then a black diffuse quad in its place: a quad
// light is an opaque black body). The camera sees only the floor (under
// and beside the slab), so every pixel is lit by next-event estimation,
// which selects between the two lights, or by emission picked up on the
// continuation, whose MIS weight depends on that selection.
std::string slabScene(bool emits, bool quadLight, int seed, const std::string& extra) {
  std::string json =
      R"({"camera": {"position": [0, 0.2, 2.5], "look_at": [0, -0.2, 0], "fov": 20, "resolution": [12, 10]},
    "lights": [)";
  const std::string quad = R"("corner": [-0.4, 2.2, -0.4], "u": [0.8, 0, 0], "v": [0, 0, 0.8])";
  if (quadLight) json += R"({"type": "quad", )" + quad + R"(, "radiance": 6})";
  json += R"(],
    "materials": {"floor": {"type": "diffuse", "albedo": 0.6}, "black": {"type": "diffuse", "albedo": 0}},
    "shapes": [{"type": "quad", "corner": [-3, 0, 3], "u": [6, 0, 0], "v": [0, 0, -6], "material": "floor"})";
  if (!quadLight) json += R"(, {"type": "quad", )" + quad + R"(, "material": "black"})";
  json += R"(],
    "media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 0.5, "sigma_s": 2, "phase": {"type": "hg", "g": 0.3})";
  if (emits) json += R"(, "emission": {"grid": "density", "scale": 1.5, "color": [1, 0.7, 0.5]})";
  json += R"(}],
    "render": {"integrator": "path", "spp": 64, "max_depth": 6, "seed": )" +
          std::to_string(seed) + extra + "}}";
  return json;
}

SeedMean seedMean(bool emits, bool quadLight, const std::string& dir, int seeds, const std::string& extra) {
  return meanOverSeeds(
      seeds, [&](int k) { return imageStats(renderJson(slabScene(emits, quadLight, 100 + k, extra), dir).image); });
}

}  // namespace

// Aimed emission (the caustic pass) is unbiased for the flux that reaches
// the targets: plain emission's flux times "the ray meets a target" has the
// same mean, and no aimed ray misses. Two targets, one beside the emitting
// box and one holding part of it (uniform directions from points inside).
TEST(MediumLight, AimedEmissionKeepsTheFluxThatReachesTheTargets) {
  const std::string dir = tempDir();
  auto scene = emitterWithQuadLight(dir);
  const Light& ml = scene->lights->light(1);
  ASSERT_TRUE(ml.isVolume());
  auto ctx = scene->media.makeContext();
  const BoundingSphere& sphere = scene->lights->sceneSphere();
  const std::vector<BoundingSphere> targets = {{Vec3(-0.2, 0.4, 0.1), 0.3}, {Vec3(0.85, 0.0, 0.0), 0.15}};
  const int n = 400000;
  RNG rng(11);
  double s1 = 0, s1sq = 0, s2 = 0, s2sq = 0;
  int missed = 0;
  for (int i = 0; i < n; ++i) {
    PhotonRay pr;
    double f = 0;
    const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform(), u4 = rng.uniform();
    if (ml.emit(u1, u2, u3, u4, rng, *ctx, sphere, 1.0, &pr) && rayMeetsAny(targets, pr.ray)) f = pr.flux.g;
    s1 += f;
    s1sq += f * f;
    PhotonRay pa;
    f = 0;
    if (ml.emitTowards(targets, sphere, 1.0, rng, *ctx, &pa)) {
      f = pa.flux.g;
      if (!rayMeetsAny(targets, pa.ray)) ++missed;
    }
    s2 += f;
    s2sq += f * f;
  }
  const double m1 = s1 / n, m2 = s2 / n;
  const double se = std::sqrt((s1sq / n - m1 * m1) / n + (s2sq / n - m2 * m2) / n);
  EXPECT_GT(m1, 0);
  EXPECT_NEAR(m2, m1, 4 * se);
  EXPECT_LT(se, 0.01 * m1) << "too noisy to tell";
  EXPECT_EQ(missed, 0);
}

// With the default distances (equiangular MIS) and with guiding 0.5.
TEST(MediumLight, MeanIsTheSumOfQuadAndEmissionMeans) {
  const std::string dir = tempDir();
  auto g = makeBoxGrid(16, 6, 16, 1.0, 0.08, openvdb::Vec3d(-0.64, 0.3, -0.64));
  writeGrids(dir + "/slab.vdb", {g});
  const int seeds = 8;
  for (const std::string& extra : {std::string(""), std::string(R"(, "emission_guiding": 0.5)")}) {
    const SeedMean both = seedMean(true, true, dir, seeds, extra);
    const SeedMean q = seedMean(false, true, dir, seeds, extra), e = seedMean(true, false, dir, seeds, extra);
    for (int c = 0; c < 3; ++c) {
      const double se = std::sqrt(both.se[c] * both.se[c] + q.se[c] * q.se[c] + e.se[c] * e.se[c]);
      EXPECT_NEAR(both.mean[c], q.mean[c] + e.mean[c], 4 * se + 1e-9) << "channel " << c << extra;
      EXPECT_LT(se, 0.03 * both.mean[c]) << "too noisy to tell, channel " << c << extra;
      EXPECT_GT(e.mean[c], 0.2 * q.mean[c]) << "the emission's share is too small to test, channel " << c;
    }
  }
}
