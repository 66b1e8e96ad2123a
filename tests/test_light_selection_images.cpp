// Images of single-light scenes do not depend on the light-selection rule:
// with one light the selection probability is 1 wherever the shading point
// is, so replacing the power-proportional selection by the per-point one
// (lights/light_sampler.h) must leave every pixel bit-identical, in both
// integrators. The checksums below are FNV-1a hashes of the RGB floats,
// computed with the build before that change (commit d489276, the branch
// point of `structure`), on Debian 12's gcc 12 at -O3 (Release).
//
// A change that is meant to alter these images (a new sampler, a different
// random-number use) changes them legitimately: the failure message prints
// the new hash, to be pasted here with the reason in the commit message.
// The photon hashes of the quad, environment and directional cases were
// re-pinned after the marcher's agreement-counter fix (issue 11, item 5,
// integrators/march_rule.h), which changes where photon-mode steps double;
// the path hashes and the point light's are unchanged from d489276.
// All four photon hashes were re-pinned again when camera rays moved to the
// view-direction volume cache (photons/view_cache.h, issue 11 item 2), which
// sums the true phase function per photon instead of two SH bands.
// The path hashes were re-pinned (world branch, issue 12 item 4) when the
// path tracer changed from analog absorption to albedo weighting at real
// collisions (media.h, sampleFreeFlight's albedoWeighted), which changes
// every path-traced image with a medium; the photon hashes did not move, and
// the world layer and the Light / Material refactor before it left all eight
// bit-identical. The path hashes were re-pinned again (issue 12 item 4)
// when Russian roulette moved from depth 3 to depth 5 (Mitsuba's rr_depth);
// the photon hashes did not move.
// All four photon hashes were re-pinned in session 8 (issue 11, branch
// bias11): the marcher draws each step's point from the step's transmittance
// and starts at the piece's start (integrators/march_step.h; one more random
// number per step, the step control's key at the step's midpoint); the path
// hashes did not move.
// All four photon hashes were re-pinned in session 9 (issue 11, branch
// cache11): the surface irradiance cache's points are a random thinning of
// the map, estimated from the other photons with a narrower kernel and
// interpolated within 0.6 r, and where no point answers the exact gather
// reads the other photons only (photons/irradiance_cache.cpp), and the
// volume kernel's support fraction is measured at 32 antipodal points and
// weighted as the caps weigh photons (photons/kernel_support.h); the path
// hashes did not move.
// Multi-light scenes are covered by the variance benchmark
// (bench/variance.py) and by MultiLightMeanUnchanged below.

#include <gtest/gtest.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "seed_scenes.h"
#include "test_util.h"

namespace murk {
namespace {

uint64_t hashImage(const Image& img) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (float f : img.rgb) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    for (int i = 0; i < 4; ++i) h = (h ^ ((bits >> (8 * i)) & 0xff)) * 0x100000001b3ULL;
  }
  return h;
}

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
  uint64_t path, photon;
};

const Case kCases[] = {
    {"quad", R"({"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 8})",
     0xbde40ff920708db9ULL, 0xed5f70657eaf6ac4ULL},
    {"environment", R"({"type": "environment", "radiance": [0.4, 0.5, 0.6]})", 0x6102e8be2240fb06ULL,
     0x5b2df7e41a243116ULL},
    {"point", R"({"type": "point", "position": [1, 2, 1], "intensity": 6})", 0xf4dcfaffe4306dedULL,
     0x0000ff710a88aacaULL},
    {"directional", R"({"type": "directional", "direction": [-0.3, -1, -0.2], "irradiance": 2})", 0x24dd148733ae8e1cULL,
     0xc36e55cd2862c31aULL},
};

TEST(SingleLightImages, BitIdenticalToTheBranchPoint) {
  const std::string dir = test::tempDir();
  for (const Case& c : kCases) {
    for (const char* integrator : {"path", "photon"}) {
      const RenderResult r = test::renderJson(scene(c.light, integrator), dir);
      const uint64_t h = hashImage(r.image);
      const test::ImageStats st = test::imageStats(r.image);
      EXPECT_GT(st.mean[0] + st.mean[1] + st.mean[2], 1e-3) << c.name << ", " << integrator << ": a black image";
      const uint64_t want = std::strcmp(integrator, "path") == 0 ? c.path : c.photon;
      char got[32];
      std::snprintf(got, sizeof got, "0x%016" PRIx64 "ULL", h);
      EXPECT_EQ(h, want) << c.name << ", " << integrator << ": hash " << got;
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
