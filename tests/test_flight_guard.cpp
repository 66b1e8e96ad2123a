// Progress guard of free-flight sampling and ratio tracking (media.cpp,
// issue 14): a medium denser than the distance t can resolve (each step
// below the spacing of doubles at t) used to loop for ever; it now ends the
// flight after 16 steps that do not move and counts it. Scenes never reach
// it (core/limits.h bounds the optical depth), so ordinary media are checked
// to be untouched.
#include <gtest/gtest.h>

#include "core/rng.h"
#include "media/homogeneous.h"
#include "media/media.h"

namespace murk {
namespace {

// Chromatic, so the hero channel 0 sees almost only null collisions (sigma
// 1 against a majorant of 1e17), in a box 1000 away: a step (~1e-17) is far
// below the spacing of doubles there (1.1e-13).
MediaSystem denseFarBox() {
  MediaSystem media;
  BBox box;
  box.lo = Vec3(1000, -1, -1);
  box.hi = Vec3(2000, 1, 1);
  media.add(std::make_unique<HomogeneousMedium>(RGB(0.0), RGB(1.0, 1e17, 1e17), PhaseFunction::isotropic(), box));
  return media;
}

TEST(FlightGuard, UnresolvableStepsEndTheFlight) {
  const MediaSystem media = denseFarBox();
  auto ctx = media.makeContext();
  RNG rng(3);
  const Ray ray{Vec3(0.0), Vec3(1, 0, 0)};
  const FreeFlight f = media.sampleFreeFlight(ray, kInfinity, rng, *ctx);
  EXPECT_EQ(f.event, FreeFlight::Event::Absorbed);
  EXPECT_EQ(ctx->stalledFlights, 1u);
  EXPECT_LT(ctx->trackingSteps, 1000u);  // not 1e17 x 1000 steps
  // (Transmittance through a homogeneous box is exact, exp(-sigma_t d): no
  // tracking steps; ratio tracking has the same guard.)
  EXPECT_EQ(media.transmittance(ray, kInfinity, rng, *ctx).maxComponent(), 0.0);
}

TEST(FlightGuard, OrdinaryMediaNeverTriggerIt) {
  MediaSystem media;
  BBox box;
  box.lo = Vec3(-1e3);
  box.hi = Vec3(1e3);
  media.add(std::make_unique<HomogeneousMedium>(RGB(0.01), RGB(0.5, 2.0, 8.0), PhaseFunction::isotropic(), box));
  auto ctx = media.makeContext();
  RNG rng(5);
  int scattered = 0;
  for (int i = 0; i < 20000; ++i) {
    const Ray ray{Vec3(0.0), normalize(Vec3(1, 0.3 * (i % 7), 0.1))};
    scattered += media.sampleFreeFlight(ray, kInfinity, rng, *ctx).event == FreeFlight::Event::Scattered;
    media.transmittance(ray, 3.0, rng, *ctx);
  }
  EXPECT_EQ(ctx->stalledFlights, 0u);
  EXPECT_GT(scattered, 19000);
}

}  // namespace
}  // namespace murk
