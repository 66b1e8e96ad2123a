// Sampling tests for everything the path tracer draws towards: each light's
// direction sampling (Lights::sampleLight), the light selection
// (LightSampler), diffuse BSDF sampling and glass's reflect / refract choice.
//
// Every sampler is tested twice: a chi-square test of its samples against
// the density it claims (chi2.h), with a negative control that must fail,
// and a pdf-equals-value check (the pdf a sample reports is the density
// evaluated independently at that sample). Delta lights have no density:
// their check is that the one direction, distance and radiance are exact.
// Points "in a medium" are contexts without a normal (light from every
// direction counts), points "on a surface" carry one.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "chi2.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "lights/light_sampler.h"
#include "lights/lights.h"
#include "materials/bsdf.h"

namespace murk {
namespace {

using test::Chi2Result;
using test::SphereTestOptions;

// Positive chi-square tests in this file (Sidak correction).
constexpr int kNumChi2Tests = 14;
const double kAlpha = test::sidakAlpha(test::kDefaultSuiteAlpha, kNumChi2Tests);

LightDesc quadLight(const Vec3& corner, const Vec3& u, const Vec3& v, double L) {
  LightDesc l;
  l.type = LightDesc::Type::Quad;
  l.corner = corner;
  l.u = u;
  l.v = v;
  l.radiance = RGB(L);
  return l;
}
LightDesc envLight(double L) {
  LightDesc l;
  l.type = LightDesc::Type::Environment;
  l.radiance = RGB(L);
  return l;
}
LightDesc pointLight(const Vec3& p, double I) {
  LightDesc l;
  l.type = LightDesc::Type::Point;
  l.position = p;
  l.intensity = RGB(I);
  return l;
}
LightDesc directionalLight(const Vec3& d, double E) {
  LightDesc l;
  l.type = LightDesc::Type::Directional;
  l.direction = normalize(d);
  l.irradiance = RGB(E);
  return l;
}

BBox unitBounds(double r) {
  BBox b;
  b.expand(Vec3(-r, -r, -r));
  b.expand(Vec3(r, r, r));
  return b;
}

// The quad light faces -y (cross(u, v) = (0, -1, 0) * area), 1.2 x 0.8, at y = 1.
const LightDesc kQuad = quadLight(Vec3(-0.5, 1, -0.3), Vec3(1.2, 0, 0), Vec3(0, 0, 0.8), 5.0);

// Solid-angle density of uniform-area sampling of quad l seen from p, along
// w, computed from the ray-plane intersection (independent of lights.cpp):
// t^2 / (cos theta_L A) where the ray hits the front of the parallelogram.
double quadSolidAnglePdf(const LightDesc& l, const Vec3& p, const Vec3& w) {
  const Vec3 nc = cross(l.u, l.v);
  const double area = length(nc);
  const Vec3 n = nc / area;
  const double cosL = -dot(n, w);
  if (cosL <= 0) return 0;
  const double t = dot(n, l.corner - p) / dot(n, w);
  if (!(t > 0)) return 0;
  const Vec3 d = p + w * t - l.corner;
  // Solve d = a u + b v in the plane (Cramer's rule on the Gram matrix).
  const double uu = dot(l.u, l.u), uv = dot(l.u, l.v), vv = dot(l.v, l.v);
  const double du = dot(d, l.u), dv = dot(d, l.v), det = uu * vv - uv * uv;
  const double a = (du * vv - dv * uv) / det, b = (dv * uu - du * uv) / det;
  if (a < 0 || a > 1 || b < 0 || b > 1) return 0;
  return t * t / (cosL * area);
}

// Draws a direction from light li alone, as the path tracer does; the zero
// vector marks a failed sample (the chi-square toolkit counts those apart).
auto lightSampler(const Lights& lights, int li, const Vec3& p) {
  return [&lights, li, p](RNG& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    LightSample s;
    return lights.sampleLight(li, p, u1, u2, &s) ? s.wi : Vec3(0, 0, 0);
  };
}

SphereTestOptions towards(const Vec3& axis, uint64_t seed, bool peaked) {
  SphereTestOptions o;
  o.axis = axis;
  o.phiBins = 24;
  o.cosEdges = peaked ? test::peakedCosEdges(32, 3.0, true) : test::uniformCosEdges(24);
  o.samples = 400000;
  o.seed = seed;
  o.integrationTolerance = 1e-7;  // the quad's pdf jumps at its edges
  return o;
}

// ---------------------------------------------------------------------------
// Quad lights: uniform area, converted to solid angle
// ---------------------------------------------------------------------------

// Where the ray from p along w meets the plane of quad l, in the quad's own
// coordinates (a, b) (q = corner + a u + b v), with the ray distance t;
// false when it misses the plane.
bool quadCoordinates(const LightDesc& l, const Vec3& p, const Vec3& w, double* a, double* b, double* t) {
  const Vec3 n = normalize(cross(l.u, l.v));
  const double dn = dot(n, w);
  if (dn == 0) return false;
  *t = dot(n, l.corner - p) / dn;
  if (!(*t > 0)) return false;
  const Vec3 d = p + w * *t - l.corner;
  const double uu = dot(l.u, l.u), uv = dot(l.u, l.v), vv = dot(l.v, l.v);
  const double du = dot(d, l.u), dv = dot(d, l.v), det = uu * vv - uv * uv;
  *a = (du * vv - dv * uv) / det;
  *b = (dv * uu - du * uv) / det;
  return true;
}

// Chi-square test of the directions light li samples from p against a
// solid-angle density pdfW, binned where the directions meet the quad, on
// a grid over (a, b) in [0, 1]^2 whose cells follow the quad's edges (on the
// sphere the density jumps at the quad's outline, and quadrature over cells
// cut by it is not accurate enough). The expected count of a cell is
// N * integral of pdfW(w) |dw/dA| dA, with dw/dA = cos theta_L / t^2.
// Directions that miss the quad land in a cell whose expected count is 0.
template <class PdfW>
Chi2Result chi2QuadByArea(const Lights& lights, int li, const Vec3& p, const PdfW& pdfW, uint64_t seed) {
  const LightDesc& l = lights.desc(size_t(li));
  const int n = 16;
  const int64_t samples = 300000;
  std::vector<double> observed(size_t(n * n) + 1, 0.0), expected(size_t(n * n) + 1, 0.0);
  RNG rng(seed);
  for (int64_t i = 0; i < samples; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    LightSample s;
    double a, b, t;
    if (!lights.sampleLight(li, p, u1, u2, &s) || !quadCoordinates(l, p, s.wi, &a, &b, &t) || a < 0 || a > 1 || b < 0 ||
        b > 1) {
      observed[size_t(n * n)] += 1;
      continue;
    }
    const int ia = std::min(n - 1, int(a * n)), ib = std::min(n - 1, int(b * n));
    observed[size_t(ia * n + ib)] += 1;
  }
  const Vec3 nc = cross(l.u, l.v);
  const double area = length(nc);
  auto density = [&](double a, double b) {  // per unit (a, b): pdfW * cos theta_L / t^2 * area
    const Vec3 d = l.corner + l.u * a + l.v * b - p;
    const double t2 = length2(d);
    const Vec3 w = d / std::sqrt(t2);
    const double cosL = std::abs(dot(nc / area, w));
    return pdfW(w) * cosL / t2 * area;
  };
  for (int ia = 0; ia < n; ++ia)
    for (int ib = 0; ib < n; ++ib)
      expected[size_t(ia * n + ib)] = samples * test::adaptiveSimpson2D(density, double(ia) / n, double(ia + 1) / n,
                                                                        double(ib) / n, double(ib + 1) / n, 1e-10);
  return test::chi2Test(observed, expected);
}

TEST(QuadLightSampling, ChiSquareFromANearPoint) {
  const Lights lights({kQuad}, unitBounds(2));
  const Vec3 p(0.2, 0.55, 0.1);  // in front, close: strongly varying distance and cosine
  const Chi2Result r = chi2QuadByArea(
      lights, 0, p, [&](const Vec3& w) { return quadSolidAnglePdf(kQuad, p, w); }, 101);
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-6) << r.message;
}

TEST(QuadLightSampling, ChiSquareFromAFarObliquePoint) {
  const Lights lights({kQuad}, unitBounds(2));
  const Vec3 p(-2.5, -1.5, 1.5);  // far and oblique: a small, foreshortened solid angle
  const Chi2Result r = chi2QuadByArea(
      lights, 0, p, [&](const Vec3& w) { return quadSolidAnglePdf(kQuad, p, w); }, 102);
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-6) << r.message;
}

TEST(QuadLightSamplingNegative, UniformAreaIsNotUniformSolidAngle) {
  // The same samples against the density uniform over the quad's solid
  // angle (1 / Omega, normalised by the same quadrature): must fail.
  const Lights lights({kQuad}, unitBounds(2));
  const Vec3 p(0.2, 0.55, 0.1);
  const Vec3 nc = cross(kQuad.u, kQuad.v);
  const double area = length(nc);
  const double omega = test::adaptiveSimpson2D(
      [&](double a, double b) {
        const Vec3 d = kQuad.corner + kQuad.u * a + kQuad.v * b - p;
        return std::abs(dot(nc / area, normalize(d))) / length2(d) * area;
      },
      0, 1, 0, 1, 1e-10);
  const Chi2Result r = chi2QuadByArea(
      lights, 0, p, [&](const Vec3&) { return 1 / omega; }, 103);
  EXPECT_LT(r.pValue, 1e-6) << r.message;
}

TEST(QuadLightSampling, PdfEqualsValueAndEmission) {
  const Lights lights({kQuad, envLight(0.1)}, unitBounds(2));
  RNG rng(104);
  for (const Vec3& p : {Vec3(0.2, 0.55, 0.1), Vec3(-2.5, -1.5, 1.5), Vec3(3, 0.999, 3)}) {
    for (int i = 0; i < 5000; ++i) {
      LightSample s;
      const double u1 = rng.uniform(), u2 = rng.uniform();
      ASSERT_TRUE(lights.sampleLight(0, p, u1, u2, &s));
      const double expected = quadSolidAnglePdf(kQuad, p, s.wi);
      ASSERT_GT(expected, 0);
      ASSERT_NEAR(s.pdf, expected, 1e-9 * expected);
      ASSERT_FALSE(s.isDelta);
      ASSERT_EQ(s.Li.r, 5.0);
      // The point sampled lies on the quad at distance dist along wi.
      const Vec3 q = p + s.wi * s.dist;
      ASSERT_NEAR(dot(q - kQuad.corner, normalize(cross(kQuad.u, kQuad.v))), 0.0, 1e-9);
      // Lights::quadPdf (the MIS pdf of a BSDF-sampled hit) is the same, times the power selection.
      ASSERT_NEAR(lights.quadPdf(0, p, q), lights.selectionProbability(0) * expected, 1e-9 * expected);
    }
  }
  // Behind the quad nothing is emitted.
  LightSample s;
  EXPECT_FALSE(lights.sampleLight(0, Vec3(0, 1.5, 0), 0.5, 0.5, &s));
}

// ---------------------------------------------------------------------------
// Environment: uniform directions
// ---------------------------------------------------------------------------

TEST(EnvironmentLightSampling, ChiSquareUniformSphere) {
  const Lights lights({envLight(0.3)}, unitBounds(1));
  const Chi2Result r = test::chi2TestSphere(
      lightSampler(lights, 0, Vec3(0.1, 0.2, 0.3)), [](const Vec3&) { return kInv4Pi; },
      towards(normalize(Vec3(0.3, 0.4, -0.5)), 105, false));
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
}

TEST(EnvironmentLightSampling, PdfEqualsValue) {
  const Lights lights({envLight(0.3), kQuad}, unitBounds(1));
  RNG rng(106);
  for (int i = 0; i < 5000; ++i) {
    LightSample s;
    const double u1 = rng.uniform(), u2 = rng.uniform();
    ASSERT_TRUE(lights.sampleLight(0, Vec3(0.1, 0.2, 0.3), u1, u2, &s));
    ASSERT_EQ(s.pdf, kInv4Pi);
    ASSERT_TRUE(std::isinf(s.dist));
    ASSERT_NEAR(length(s.wi), 1.0, 1e-12);
    ASSERT_EQ(s.Li.r, 0.3);
  }
  EXPECT_EQ(lights.environmentPdf(), lights.selectionProbability(0) * kInv4Pi);
}

// ---------------------------------------------------------------------------
// Delta lights: one direction, exact radiance
// ---------------------------------------------------------------------------

TEST(DeltaLightSampling, PointLightIsExact) {
  const Vec3 x(0.3, 2, -0.4);
  const Lights lights({pointLight(x, 7.0)}, unitBounds(1));
  RNG rng(107);
  for (const Vec3& p : {Vec3(0, 0, 0), Vec3(0.5, -0.5, 0.2), Vec3(0.3, 1.9, -0.4)}) {
    LightSample s;
    ASSERT_TRUE(lights.sampleLight(0, p, rng.uniform(), rng.uniform(), &s));
    EXPECT_TRUE(s.isDelta);
    EXPECT_EQ(s.pdf, 1.0);  // no density: just the selection probability
    EXPECT_NEAR(length(s.wi), 1.0, 1e-12);
    EXPECT_NEAR(length(p + s.wi * s.dist - x), 0.0, 1e-12);
    EXPECT_NEAR(s.Li.r, 7.0 / length2(x - p), 1e-12 * s.Li.r);
  }
}

TEST(DeltaLightSampling, DirectionalLightIsExact) {
  const Vec3 d = normalize(Vec3(-0.5, -0.7, -0.5));
  const Lights lights({directionalLight(d, 4.0)}, unitBounds(1));
  LightSample s;
  ASSERT_TRUE(lights.sampleLight(0, Vec3(0.2, 0.1, 0), 0.3, 0.7, &s));
  EXPECT_TRUE(s.isDelta);
  EXPECT_EQ(s.pdf, 1.0);
  EXPECT_TRUE(std::isinf(s.dist));
  EXPECT_NEAR(length(s.wi + d), 0.0, 1e-15);  // towards the light: against its travel direction
  EXPECT_EQ(s.Li.r, 4.0);
}

// ---------------------------------------------------------------------------
// Light selection (LightSampler)
// ---------------------------------------------------------------------------

std::vector<LightDesc> fourLights() {
  return {kQuad, envLight(0.05), pointLight(Vec3(2, 0, 0), 3.0), directionalLight(Vec3(0, -1, 0.2), 0.5)};
}

struct Where {
  const char* name;
  LightSampleContext ctx;
};
std::vector<Where> places() {
  return {
      {"medium, under the quad", {Vec3(0.1, 0.5, 0.1), Vec3(0, 0, 0)}},
      {"medium, far", {Vec3(-3, -4, 2), Vec3(0, 0, 0)}},
      {"surface facing the quad", {Vec3(0.1, 0, 0.1), Vec3(0, 1, 0)}},
      {"surface facing away", {Vec3(1.5, 0.2, 0), normalize(Vec3(1, -0.2, 0))}},
      {"medium, behind the quad", {Vec3(0, 3, 0), Vec3(0, 0, 0)}},
  };
}

TEST(LightSelection, FrequenciesMatchPmf) {
  const Lights lights(fourLights(), unitBounds(5));
  const LightSampler sampler(lights);
  int k = 0;
  for (const Where& w : places()) {
    std::vector<double> observed(4, 0.0), expected(4, 0.0);
    double sum = 0;
    for (int i = 0; i < 4; ++i) {
      expected[size_t(i)] = sampler.pmf(w.ctx, i);
      sum += expected[size_t(i)];
    }
    ASSERT_NEAR(sum, 1.0, 1e-12) << w.name;
    RNG rng(200 + uint64_t(k++));
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
      double pmf = 0;
      const int li = sampler.select(w.ctx, rng.uniform(), &pmf);
      ASSERT_GE(li, 0) << w.name;
      ASSERT_EQ(pmf, sampler.pmf(w.ctx, li)) << w.name;  // pdf equals value
      ASSERT_GT(pmf, 0) << w.name;
      observed[size_t(li)] += 1;
    }
    for (double& e : expected) e *= n;
    const Chi2Result r = test::chi2Test(observed, expected);
    // One positive test per place, all counted in kNumChi2Tests.
    EXPECT_TRUE(r.passes(kAlpha)) << w.name << ": " << r.message;
  }
}

TEST(LightSelectionNegative, FrequenciesAreNotPowerProportional) {
  // The old selection (by power, the environment's growing with the scene
  // radius) differs from the per-point one under the quad: the counts must
  // reject it.
  const Lights lights(fourLights(), unitBounds(5));
  const LightSampler sampler(lights);
  const LightSampleContext ctx{Vec3(0.1, 0.5, 0.1), Vec3(0, 0, 0)};
  std::vector<double> observed(4, 0.0), expected(4, 0.0);
  RNG rng(300);
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    double pmf = 0;
    observed[size_t(sampler.select(ctx, rng.uniform(), &pmf))] += 1;
  }
  for (int i = 0; i < 4; ++i) expected[size_t(i)] = n * lights.selectionProbability(i);
  EXPECT_LT(test::chi2Test(observed, expected).pValue, 1e-6);
}

TEST(LightSelection, ZeroOnlyWhereALightCannotContribute) {
  const Lights lights(fourLights(), unitBounds(5));
  const LightSampler sampler(lights);
  // In front of the quad (even barely, far to the side) it has importance.
  for (const Vec3& p : {Vec3(0, 0.999, 50), Vec3(40, 0.5, 0), Vec3(0.1, 0.99, 0.1), Vec3(0, -30, 0)}) {
    EXPECT_GT(sampler.importance(0, {p, Vec3(0, 0, 0)}), 0) << p.x << " " << p.y << " " << p.z;
    LightSample s;
    EXPECT_TRUE(lights.sampleLight(0, p, 0.5, 0.5, &s));
  }
  // Well behind it, none (and sampling it fails there anyway).
  EXPECT_EQ(sampler.importance(0, {Vec3(0.1, 5, 0.1), Vec3(0, 0, 0)}), 0);
  LightSample s;
  EXPECT_FALSE(lights.sampleLight(0, Vec3(0.1, 5, 0.1), 0.5, 0.5, &s));
  // The environment and the point light reach everywhere; the environment's
  // weight is pi L at a surface and 4 pi L in a medium.
  EXPECT_NEAR(sampler.importance(1, {Vec3(0, 0, 0), Vec3(0, 0, 0)}), 4 * kPi * 0.05, 1e-15);
  EXPECT_NEAR(sampler.importance(1, {Vec3(0, 0, 0), Vec3(0, 0, 1)}), kPi * 0.05, 1e-15);
  EXPECT_NEAR(sampler.importance(2, {Vec3(0, 0, 0), Vec3(0, 0, 0)}), 3.0 / 4, 1e-12);
}

TEST(LightSelection, OneLightIsAlwaysChosen) {
  // With one light the selection probability is exactly 1 wherever the point
  // is: single-light images do not change with the selection rule.
  for (const LightDesc& l : fourLights()) {
    const Lights lights({l}, unitBounds(5));
    const LightSampler sampler(lights);
    for (const Where& w : places()) {
      double pmf = 0;
      EXPECT_EQ(sampler.select(w.ctx, 0.999, &pmf), 0);
      EXPECT_EQ(pmf, 1.0);
      EXPECT_EQ(sampler.pmf(w.ctx, 0), 1.0);
      EXPECT_EQ(lights.selectionProbability(0), 1.0);
    }
  }
}

// The directions LightSampler::sample produces (select, then sample that
// light) follow the mixture sum_i P(i | x) p_i(w) over the non-delta lights.
double mixturePdf(const Lights& lights, const LightSampler& sampler, const LightSampleContext& ctx, const Vec3& w) {
  double pdf = 0;
  for (int i = 0; i < int(lights.size()); ++i) {
    const LightDesc& l = lights.desc(size_t(i));
    if (l.type == LightDesc::Type::Quad) pdf += sampler.pmf(ctx, i) * quadSolidAnglePdf(l, ctx.p, w);
    if (l.type == LightDesc::Type::Environment) pdf += sampler.pmf(ctx, i) * kInv4Pi;
  }
  return pdf;
}

TEST(LightSelection, ChiSquareMixtureInAMediumAndOnASurface) {
  const Lights lights({kQuad, envLight(0.2)}, unitBounds(5));
  const LightSampler sampler(lights);
  const LightSampleContext inMedium{Vec3(0.3, -0.2, 0.4), Vec3(0, 0, 0)};
  const LightSampleContext onSurface{Vec3(0.3, -0.2, 0.4), normalize(Vec3(0.2, 1, 0))};
  uint64_t seed = 400;
  for (const LightSampleContext& ctx : {inMedium, onSurface}) {
    auto draw = [&](RNG& rng) {
      const double uSel = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
      LightSample s;
      if (!sampler.sample(ctx, uSel, u1, u2, &s)) return Vec3(0, 0, 0);
      return s.wi;
    };
    const Vec3 axis = normalize(kQuad.corner + (kQuad.u + kQuad.v) * 0.5 - ctx.p);
    const Chi2Result r = test::chi2TestSphere(
        draw, [&](const Vec3& w) { return mixturePdf(lights, sampler, ctx, w); }, towards(axis, seed++, false));
    EXPECT_TRUE(r.passes(kAlpha)) << r.message;
    // pdf equals value: the pdf reported is P(i | x) times light i's density.
    RNG rng(seed++);
    for (int i = 0; i < 5000; ++i) {
      LightSample s;
      const double uSel = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
      ASSERT_TRUE(sampler.sample(ctx, uSel, u1, u2, &s));
      const double pLight = s.light == 0 ? quadSolidAnglePdf(kQuad, ctx.p, s.wi) : kInv4Pi;
      ASSERT_NEAR(s.pdf, sampler.pmf(ctx, s.light) * pLight, 1e-9 * s.pdf);
    }
  }
}

TEST(LightSelectionNegative, MixtureWithPowerSelectionFails) {
  // The mixture weighted by the power selection instead of the per-point one.
  const Lights lights({kQuad, envLight(0.2)}, unitBounds(5));
  const LightSampler sampler(lights);
  const LightSampleContext ctx{Vec3(0.3, -0.2, 0.4), Vec3(0, 0, 0)};
  ASSERT_GT(std::abs(sampler.pmf(ctx, 0) - lights.selectionProbability(0)), 0.1);
  auto draw = [&](RNG& rng) {
    const double uSel = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    LightSample s;
    return sampler.sample(ctx, uSel, u1, u2, &s) ? s.wi : Vec3(0, 0, 0);
  };
  auto wrong = [&](const Vec3& w) {
    return lights.selectionProbability(0) * quadSolidAnglePdf(kQuad, ctx.p, w) +
           lights.selectionProbability(1) * kInv4Pi;
  };
  const Vec3 axis = normalize(kQuad.corner + (kQuad.u + kQuad.v) * 0.5 - ctx.p);
  EXPECT_LT(test::chi2TestSphere(draw, wrong, towards(axis, 410, false)).pValue, 1e-6);
}

// ---------------------------------------------------------------------------
// Diffuse BSDF
// ---------------------------------------------------------------------------

std::shared_ptr<const Material> diffuse(double albedo) {
  MaterialDesc m;
  m.type = MaterialDesc::Type::Diffuse;
  m.albedo = RGB(albedo);
  return makeMaterial(m);
}

auto diffuseSampler(const std::shared_ptr<const Material>& m, const Vec3& wo, const Vec3& ns, const Vec3& ng) {
  return [m, wo, ns, ng](RNG& rng) {
    const double uc = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    BSDFSample s;
    return m->sample(wo, ns, ng, uc, u1, u2, TransportMode::Radiance, &s) ? s.wi : Vec3(0, 0, 0);
  };
}

struct DiffuseCase {
  const char* name;
  Vec3 wo, ns, ng;
};
std::vector<DiffuseCase> diffuseCases() {
  const Vec3 ng = normalize(Vec3(0.1, 0.2, 1));
  return {
      {"shading normal = geometric", normalize(Vec3(0.4, -0.3, 0.8)), ng, ng},
      // A tilted shading normal: some cosine-lobe samples cross the geometric
      // plane and fail (the toolkit expects 1 - the pdf's mass there).
      {"tilted shading normal", normalize(Vec3(0.4, -0.3, 0.8)), normalize(Vec3(0.6, 0.2, 0.8)), ng},
      {"from below (two-sided)", normalize(Vec3(-0.2, 0.1, -0.9)), ng, ng},
  };
}

TEST(DiffuseBSDFSampling, ChiSquareCosineLobe) {
  const auto m = diffuse(0.7);
  uint64_t seed = 500;
  for (const DiffuseCase& c : diffuseCases()) {
    const Chi2Result r = test::chi2TestSphere(
        diffuseSampler(m, c.wo, c.ns, c.ng), [&](const Vec3& w) { return m->pdf(c.wo, w, c.ns, c.ng); },
        towards(c.ns, seed++, false));
    EXPECT_TRUE(r.passes(kAlpha)) << c.name << ": " << r.message;
  }
}

TEST(DiffuseBSDFSampling, PdfEqualsValueAndWeight) {
  const auto m = diffuse(0.7);
  RNG rng(510);
  for (const DiffuseCase& c : diffuseCases()) {
    int ok = 0;
    for (int i = 0; i < 20000; ++i) {
      const double uc = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
      BSDFSample s;
      if (!m->sample(c.wo, c.ns, c.ng, uc, u1, u2, TransportMode::Radiance, &s)) continue;
      ++ok;
      ASSERT_FALSE(s.specular);
      const double pdf = m->pdf(c.wo, s.wi, c.ns, c.ng);
      ASSERT_NEAR(s.pdf, pdf, 1e-9 * pdf) << c.name;
      // weight = f |cos| / pdf, f |cos| from Material::eval.
      const RGB f = m->eval(c.wo, s.wi, c.ns, c.ng);
      ASSERT_NEAR(s.weight.g, f.g / pdf, 1e-9) << c.name;
    }
    EXPECT_GT(ok, 15000) << c.name;
  }
}

TEST(DiffuseBSDFSamplingNegative, CosineLobeIsNotUniformHemisphere) {
  const auto m = diffuse(0.7);
  const Vec3 n(0, 0, 1), wo = normalize(Vec3(0.3, 0.1, 0.9));
  const Chi2Result r = test::chi2TestSphere(
      diffuseSampler(m, wo, n, n), [](const Vec3& w) { return w.z > 0 ? 1 / (2 * kPi) : 0.0; }, towards(n, 520, false));
  EXPECT_LT(r.pValue, 1e-6) << r.message;
}

// ---------------------------------------------------------------------------
// Glass: reflection is chosen with probability F (Fresnel)
// ---------------------------------------------------------------------------

// Exact Fresnel for an unpolarised wave (Born and Wolf), written out apart
// from bsdf.h: eta = eta_t / eta_i, cosI > 0 on the incident side.
double fresnelReference(double cosI, double eta) {
  const double sinT = std::sqrt(std::max(0.0, 1 - cosI * cosI)) / eta;
  if (sinT >= 1) return 1;
  const double cosT = std::sqrt(1 - sinT * sinT);
  const double rs = (cosI - eta * cosT) / (cosI + eta * cosT);
  const double rp = (eta * cosI - cosT) / (eta * cosI + cosT);
  return 0.5 * (rs * rs + rp * rp);
}

// Counts reflections among n samples of glass from wo (ng = ns = +z).
double reflectedFraction(double ior, const Vec3& wo, int n, uint64_t seed, std::vector<double>* counts) {
  MaterialDesc gd;
  gd.type = MaterialDesc::Type::Glass;
  gd.ior = ior;
  const std::unique_ptr<Material> g = makeMaterial(gd);
  const Vec3 nrm(0, 0, 1);
  RNG rng(seed);
  double refl = 0, refr = 0;
  for (int i = 0; i < n; ++i) {
    BSDFSample s;
    const double uc = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    if (!g->sample(wo, nrm, nrm, uc, u1, u2, TransportMode::Radiance, &s)) continue;
    const bool reflected = (s.wi.z > 0) == (wo.z > 0);
    (reflected ? refl : refr) += 1;
  }
  if (counts) *counts = {refl, refr};
  return refl / n;
}

TEST(GlassBSDFSampling, ReflectionFrequencyIsFresnel) {
  // Outside (entering, eta = 1.5) at several angles, and inside (leaving,
  // eta = 1 / 1.5) below and beyond the critical angle (41.8 degrees).
  const double ior = 1.5;
  const int n = 200000;
  uint64_t seed = 600;
  std::vector<double> all_obs, all_exp;
  for (double cosI : {0.95, 0.6, 0.2, -0.95, -0.8, -0.7}) {
    const Vec3 wo(std::sqrt(1 - cosI * cosI), 0, cosI);
    const double F = cosI > 0 ? fresnelReference(cosI, ior) : fresnelReference(-cosI, 1 / ior);
    std::vector<double> counts;
    reflectedFraction(ior, wo, n, seed++, &counts);
    if (F >= 1) {  // total internal reflection: every sample reflects
      EXPECT_EQ(counts[1], 0) << "cos " << cosI;
      continue;
    }
    all_obs.insert(all_obs.end(), counts.begin(), counts.end());
    all_exp.push_back(n * F);
    all_exp.push_back(n * (1 - F));
    // pdf equals value: the reported pdf is F for reflection, 1 - F for refraction.
    MaterialDesc gd;
    gd.type = MaterialDesc::Type::Glass;
    gd.ior = ior;
    const std::unique_ptr<Material> g = makeMaterial(gd);
    BSDFSample s;
    ASSERT_TRUE(g->sample(wo, Vec3(0, 0, 1), Vec3(0, 0, 1), 0.5 * F, 0.5, 0.5, TransportMode::Radiance, &s));
    EXPECT_NEAR(s.pdf, F, 1e-12);
    ASSERT_TRUE(g->sample(wo, Vec3(0, 0, 1), Vec3(0, 0, 1), F + 0.5 * (1 - F), 0.5, 0.5, TransportMode::Radiance, &s));
    EXPECT_NEAR(s.pdf, 1 - F, 1e-12);
    // Snell: sin theta_t = sin theta_i / eta.
    const double eta = cosI > 0 ? ior : 1 / ior;
    EXPECT_NEAR(std::sqrt(1 - s.wi.z * s.wi.z), std::sqrt(1 - cosI * cosI) / eta, 1e-12);
  }
  // Each angle is a two-cell test; chi2Test on the concatenation would treat
  // them as one distribution, so sum the statistics (dof 1 each) instead.
  double stat = 0;
  int dof = 0;
  for (size_t i = 0; i < all_obs.size(); ++i)
    stat += (all_obs[i] - all_exp[i]) * (all_obs[i] - all_exp[i]) / all_exp[i];
  dof = int(all_obs.size() / 2);
  const double p = test::chi2PValue(stat, dof);
  EXPECT_GT(p, kAlpha) << "chi2 " << stat << ", dof " << dof;
}

TEST(GlassBSDFSamplingNegative, WrongIorIsRejected) {
  // Frequencies of ior 1.5 against Fresnel of ior 1.6 at normal-ish and
  // grazing incidence: must fail.
  const int n = 200000;
  double stat = 0;
  int dof = 0;
  uint64_t seed = 650;
  for (double cosI : {0.95, 0.3}) {
    std::vector<double> counts;
    reflectedFraction(1.5, Vec3(std::sqrt(1 - cosI * cosI), 0, cosI), n, seed++, &counts);
    const double F = fresnelReference(cosI, 1.6);
    stat += (counts[0] - n * F) * (counts[0] - n * F) / (n * F) +
            (counts[1] - n * (1 - F)) * (counts[1] - n * (1 - F)) / (n * (1 - F));
    ++dof;
  }
  EXPECT_LT(test::chi2PValue(stat, dof), 1e-6);
}

TEST(GlassBSDFSampling, FresnelMatchesReference) {
  for (double c = 0.01; c <= 1.0; c += 0.01) {
    EXPECT_NEAR(fresnelDielectric(c, 1.5), fresnelReference(c, 1.5), 1e-12) << c;
    EXPECT_NEAR(fresnelDielectric(-c, 1.5), fresnelReference(c, 1 / 1.5), 1e-12) << c;
  }
}

}  // namespace
}  // namespace murk
