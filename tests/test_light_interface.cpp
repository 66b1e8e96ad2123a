// The Light interface (lights/light.h) agrees with itself for every light
// type: the pdf a sample reports equals pdfLi of that direction, the
// radiance a sample carries equals Le along the ray that reaches the light,
// and aimed photon emission (emitTowards) is unbiased for the flux that
// plain emission (emit) sends through a target sphere.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/rng.h"
#include "lights/lights.h"
#include "media/media.h"

namespace murk {
namespace {

LightDesc quad() {
  LightDesc l;
  l.type = LightDesc::Type::Quad;
  l.corner = Vec3(-0.5, 1, -0.3);
  l.u = Vec3(1.2, 0, 0);
  l.v = Vec3(0, 0, 0.8);
  l.radiance = RGB(5.0);
  return l;
}
LightDesc env() {
  LightDesc l;
  l.type = LightDesc::Type::Environment;
  l.radiance = RGB(0.3);
  return l;
}
LightDesc point() {
  LightDesc l;
  l.type = LightDesc::Type::Point;
  l.position = Vec3(0.2, 1.5, 0.1);
  l.intensity = RGB(7.0);
  return l;
}
LightDesc directional() {
  LightDesc l;
  l.type = LightDesc::Type::Directional;
  l.direction = normalize(Vec3(-0.3, -1, -0.2));
  l.irradiance = RGB(4.0);
  return l;
}
BBox box(double r) {
  BBox b;
  b.expand(Vec3(-r));
  b.expand(Vec3(r));
  return b;
}

TEST(LightInterface, SamplePdfEqualsPdfLiAndLiEqualsLe) {
  for (const LightDesc& d : {quad(), env(), point(), directional()}) {
    const Lights lights({d}, box(2));
    const Light& L = lights.light(0);
    RNG rng(31);
    int ok = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 p(2 * rng.uniform() - 1, 2 * rng.uniform() - 1, 2 * rng.uniform() - 1);
      LightSample s;
      if (!L.sampleLi(p, rng.uniform(), rng.uniform(), &s)) continue;
      ++ok;
      ASSERT_EQ(s.isDelta, L.isDelta());
      if (L.isDelta()) {
        ASSERT_EQ(s.pdf, 1.0);
        ASSERT_EQ(L.pdfLi(p, s.wi, p + s.wi * s.dist), 0.0);
        continue;
      }
      const Vec3 q = std::isinf(s.dist) ? p : p + s.wi * s.dist;
      const double pdf = L.pdfLi(p, s.wi, q);
      ASSERT_NEAR(pdf, s.pdf, 1e-9 * s.pdf) << int(d.type);
      // A ray leaving p along wi reaches the light travelling wi.
      ASSERT_EQ(L.Le(s.wi).g, s.Li.g) << int(d.type);
    }
    EXPECT_GT(ok, 5000) << int(d.type);
  }
}

TEST(LightInterface, AimedEmissionIsUnbiasedForTheFluxThroughATarget) {
  const std::vector<BoundingSphere> targets = {{Vec3(0.3, -0.4, 0.2), 0.35}};
  for (const LightDesc& d : {quad(), env(), point(), directional()}) {
    const Lights lights({d}, box(2));
    MediaSystem noMedia;  // the lights here read no media
    auto mctx = noMedia.makeContext();
    const int n = 400000;
    // Plain emission: flux times "reaches the target".
    RNG rng(7);
    double s1 = 0, s1sq = 0;
    for (int i = 0; i < n; ++i) {
      PhotonRay pr;
      double f = 0;
      if (lights.emitPhoton(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng, *mctx,
                            &pr) &&
          rayMeetsAny(targets, pr.ray))
        f = pr.flux.g;
      s1 += f;
      s1sq += f * f;
    }
    // Aimed: every ray is drawn towards the target, flux divided by that pdf.
    double s2 = 0, s2sq = 0;
    int missed = 0;
    for (int i = 0; i < n; ++i) {
      PhotonRay pr;
      double f = 0;
      if (lights.emitTowards(targets, Lights::Aimed::kAllLights, rng, *mctx, &pr)) {
        f = pr.flux.g;
        if (!rayMeetsAny(targets, pr.ray)) ++missed;
      }
      s2 += f;
      s2sq += f * f;
    }
    const double m1 = s1 / n, m2 = s2 / n;
    const double se = std::sqrt((s1sq / n - m1 * m1) / n + (s2sq / n - m2 * m2) / n);
    EXPECT_GT(m1, 0) << int(d.type);
    EXPECT_NEAR(m2, m1, 4 * se) << int(d.type);
    EXPECT_EQ(missed, 0) << int(d.type);
  }
}

// Negative control: the aimed flux without its 1/pdf is far from the plain
// estimate, so the comparison above can fail.
TEST(LightInterfaceNegative, AimedFluxWithoutPdfIsBiased) {
  const std::vector<BoundingSphere> targets = {{Vec3(0.3, -0.4, 0.2), 0.35}};
  const Lights lights({point()}, box(2));
  MediaSystem noMedia;  // the lights here read no media
  auto mctx = noMedia.makeContext();
  RNG rng(9);
  const int n = 200000;
  double plain = 0, wrong = 0;
  for (int i = 0; i < n; ++i) {
    PhotonRay pr;
    if (lights.emitPhoton(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng, *mctx, &pr) &&
        rayMeetsAny(targets, pr.ray))
      plain += pr.flux.g;
    PhotonRay pa;
    if (lights.emitTowards(targets, Lights::Aimed::kAllLights, rng, *mctx, &pa))
      wrong += point().intensity.g * 4 * kPi;  // power, no 1/pdf
  }
  EXPECT_GT(std::abs(wrong - plain) / plain, 0.5);
}

}  // namespace
}  // namespace murk
