// Images of single-light scenes do not depend on the light-selection rule:
// with one light the selection probability is 1 wherever the shading point
// is, so replacing the power-proportional selection by the per-point one
// (lights/light_sampler.h) had to leave every pixel bit-identical, in both
// integrators; FNV-1a hashes of the images pinned that from commit d489276
// (the branch point of `structure`) on, re-pinned with the reason each time
// an image was meant to change (the marcher's agreement counter, the view
// cache, albedo weighting, roulette depth, the marcher's step points, the
// irradiance cache's thinning, the view cache's curvature term; docs/status.md
// and the git log).
//
// Bit-identical images turned out to hold on one machine only: on the AMD
// EPYC machine of session 13 all eight hashes differed from those pinned
// before, with the same code, compiler and flags (most likely because
// Embree and the math library choose code paths by CPU at run time; not
// established). So the pin is now each image's mean per channel, recorded
// on that machine, to 1e-4 relative: float differences between machines
// move a mean far less (a path decision flips only when a random number
// falls within rounding of its threshold), while a change in sampling or
// random-number use moves it by about the image's noise, 3-7% between seeds
// at 20 x 16 pixels and 4 spp. A change meant to alter these images prints
// the new means, to be pasted here with the reason in the commit message.
//
// Multi-light scenes are covered by the variance benchmark
// (bench/variance.py) and by MultiLightMeanUnchanged below.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iomanip>
#include <string>

#include "seed_scenes.h"
#include "test_util.h"

namespace murk {
namespace {

// A glass ball and a diffuse floor in a box of fog, lit by `light`.
std::string scene(const std::string& light, const char* integrator) {
  return std::string(R"({
    "camera": {"position": [0, 1.2, 4], "look_at": [0, 0.5, 0], "fov": 40, "resolution": [20, 16]},
    "lights": [)") +
         light + R"(],
    "materials": {"floor": {"type": "diffuse", "albedo": 0.6}, "glass": {"type": "glass", "ior": 1.5}},
    "shapes": [
      {"type": "quad", "corner": [-2, 0, 2], "u": [4, 0, 0], "v": [0, 0, -4], "material": "floor"},
      {"type": "sphere", "center": [0.4, 0.5, 0], "radius": 0.4, "material": "glass"}
    ],
    "media": [{"type": "homogeneous", "min": [-1.5, 0, -1.5], "max": [1.5, 1.5, 1.5],
               "sigma_a": 0.2, "sigma_s": 0.8, "phase": {"type": "hg", "g": 0.3}}],
    "render": {"integrator": ")" +
         integrator + R"(", "spp": 4, "max_depth": 6, "seed": 3,
               "photons": {"direct": 2000, "indirect": 2000, "caustic": 2000, "volume": 2000, "volume_caustic": 1000}}
  })";
}

struct Case {
  const char* name;
  const char* light;
  double path[3], photon[3];  // image means per channel (see the top of the file)
};

const Case kCases[] = {
    {"quad",
     R"({"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 8})",
     {0.0752842814, 0.0752842814, 0.0752842814},
     {0.0818061173, 0.0818061173, 0.0818061173}},
    {"environment",
     R"({"type": "environment", "radiance": [0.4, 0.5, 0.6]})",
     {0.223993466, 0.27999183, 0.335990199},
     {0.227879912, 0.28484989, 0.341819868}},
    {"point",
     R"({"type": "point", "position": [1, 2, 1], "intensity": 6})",
     {0.11415119, 0.11415119, 0.11415119},
     {0.108407385, 0.108407385, 0.108407385}},
    {"directional",
     R"({"type": "directional", "direction": [-0.3, -1, -0.2], "irradiance": 2})",
     {0.150009437, 0.150009437, 0.150009437},
     {0.151626422, 0.151626422, 0.151626422}},
};

TEST(SingleLightImages, MeansPinnedSinceTheBranchPoint) {
  const std::string dir = test::tempDir();
  for (const Case& c : kCases) {
    for (const char* integrator : {"path", "photon"}) {
      const RenderResult r = test::renderJson(scene(c.light, integrator), dir);
      const test::ImageStats st = test::imageStats(r.image);
      EXPECT_GT(st.mean[0] + st.mean[1] + st.mean[2], 1e-3) << c.name << ", " << integrator << ": a black image";
      const double* want = std::strcmp(integrator, "path") == 0 ? c.path : c.photon;
      for (int ch = 0; ch < 3; ++ch)
        EXPECT_NEAR(st.mean[ch] / want[ch], 1.0, 1e-4)
            << c.name << ", " << integrator << ": means {" << std::setprecision(9) << st.mean[0] << ", " << st.mean[1]
            << ", " << st.mean[2] << "}, channel " << ch;
    }
  }
}

}  // namespace
}  // namespace murk

namespace murk {
namespace {

// Light is additive: the image of quad + environment has the mean of the
// quad's image plus the environment's, in the same geometry. A quad light
// is an opaque black body, so the environment-only scene keeps a black
// (albedo 0) quad where the light was: without it the sky shows through
// there and the sum is 1.6% above the two-light image (measured, z = -6
// over 32 seeds; 8 seeds had missed it). The single-light images are pinned
// above, so this checks that the selection between two lights (and its MIS
// weights on hits of either) leaves the mean where it was. Each mean is
// averaged over independent seeds, whose spread gives its standard error.
using test::SeedMean;
SeedMean seedMean(const std::string& lights, const std::string& dir, int seeds, bool blackQuad = false) {
  return test::meanOverSeeds(seeds, [&](int k) {
    std::string json = scene(lights, "path");
    if (blackQuad) {  // the quad light's surface, emitting nothing
      const std::string shapes = "\"shapes\": [";
      json.replace(
          json.find(shapes), shapes.size(),
          shapes +
              R"({"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "material": "black"},)");
      const std::string mats = "\"materials\": {";
      json.replace(json.find(mats), mats.size(), mats + R"("black": {"type": "diffuse", "albedo": 0}, )");
    }
    const std::string from = "\"seed\": 3", to = "\"seed\": " + std::to_string(100 + k);
    json.replace(json.find(from), from.size(), to);
    json.replace(json.find("\"spp\": 4"), 8, "\"spp\": 16");
    return test::imageStats(test::renderJson(json, dir).image);
  });
}

TEST(MultiLightImages, MeanIsTheSumOfTheSingleLightMeans) {
  const std::string dir = test::tempDir();
  const std::string quad = kCases[0].light, env = kCases[1].light;
  const int seeds = 8;
  const SeedMean both = seedMean(quad + ", " + env, dir, seeds);
  const SeedMean q = seedMean(quad, dir, seeds), e = seedMean(env, dir, seeds, /*blackQuad=*/true);
  for (int c = 0; c < 3; ++c) {
    const double se = std::sqrt(both.se[c] * both.se[c] + q.se[c] * q.se[c] + e.se[c] * e.se[c]);
    EXPECT_NEAR(both.mean[c], q.mean[c] + e.mean[c], 4 * se + 1e-9) << "channel " << c;
    EXPECT_LT(se, 0.02 * both.mean[c]) << "too noisy to tell, channel " << c;
  }
}

}  // namespace
}  // namespace murk
