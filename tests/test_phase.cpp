// Statistical and analytic tests of the phase functions in media/phase.h.
// Convention under test: cos t = dot(travel direction before, after), and
// PhaseFunction::sample(d, ...) returns the new travel direction around d.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "chi2.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "media/phase.h"

namespace murk {
namespace {

using test::Chi2Result;
using test::SphereTestOptions;

// Arbitrary, non-axis-aligned incident travel direction.
const Vec3 kDir = normalize(Vec3(0.3, -0.55, 0.78));

struct PhaseCase {
  std::string name;
  PhaseFunction phase;
};

std::vector<PhaseCase> allCases() {
  std::vector<PhaseCase> c;
  c.push_back({"Isotropic", PhaseFunction::isotropic()});
  const char* hgNames[] = {"HG_m0p9", "HG_m0p5", "HG_0p0", "HG_0p3", "HG_0p7", "HG_0p95"};
  const double hgG[] = {-0.9, -0.5, 0.0, 0.3, 0.7, 0.95};
  for (int i = 0; i < 6; ++i) c.push_back({hgNames[i], PhaseFunction::hg(hgG[i])});
  const char* sNames[] = {"Schlick_m0p9", "Schlick_m0p5", "Schlick_0p0", "Schlick_0p5", "Schlick_0p95"};
  const double sK[] = {-0.9, -0.5, 0.0, 0.5, 0.95};
  for (int i = 0; i < 5; ++i) c.push_back({sNames[i], PhaseFunction::schlick(sK[i])});
  return c;
}

// Number of positive chi-square tests in this file (for the Sidak correction).
const int kNumChi2Tests = int(allCases().size());
const double kAlpha = test::sidakAlpha(test::kDefaultSuiteAlpha, kNumChi2Tests);

// Binning around the incident direction; cos-theta cells are graded towards
// the peak for strongly anisotropic lobes so the test keeps its power there.
SphereTestOptions optionsFor(const PhaseFunction& ph, uint64_t seed) {
  SphereTestOptions o;
  o.axis = kDir;
  o.phiBins = 16;
  o.samples = 500000;
  o.seed = seed;
  const double g = ph.type == PhaseFunction::Type::Isotropic ? 0.0 : ph.g;
  if (std::abs(g) >= 0.45)
    o.cosEdges = test::peakedCosEdges(32, std::abs(g) > 0.8 ? 3.0 : 2.0, g > 0);
  else
    o.cosEdges = test::uniformCosEdges(32);
  return o;
}

auto phaseSampler(const PhaseFunction& ph, const Vec3& d) {
  return [ph, d](RNG& rng) {
    const double u1 = rng.uniform();
    const double u2 = rng.uniform();
    return ph.sample(d, u1, u2, nullptr);
  };
}
auto phasePdf(const PhaseFunction& ph, const Vec3& d) {
  return [ph, d](const Vec3& w) { return ph.eval(dot(w, d)); };
}

// Composite Simpson of 2 pi p(c) c^k over c in [-1, 1] (independent of the
// toolkit's adaptive quadrature). 2^18 panels resolve even the g = 0.95 lobe
// (angular width ~ (1 - g)^2 / (2 g) ~ 1.3e-3 in cos t).
double cosMoment(const PhaseFunction& ph, int k, int n = 1 << 18) {
  const double h = 2.0 / n;
  double s = 0;
  for (int i = 0; i <= n; ++i) {
    const double c = -1.0 + i * h;
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    s += w * ph.eval(c) * std::pow(c, k);
  }
  return 2.0 * kPi * s * h / 3.0;
}

// Fixed per-case seed (FNV-1a of the case name; portable, unlike std::hash).
uint64_t seedFor(const std::string& name) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char ch : name) h = (h ^ ch) * 0x100000001b3ULL;
  return h;
}

class PhaseTest : public ::testing::TestWithParam<PhaseCase> {};

TEST_P(PhaseTest, ChiSquareSampleMatchesEval) {
  const PhaseFunction ph = GetParam().phase;
  const Chi2Result r =
      test::chi2TestSphere(phaseSampler(ph, kDir), phasePdf(ph, kDir), optionsFor(ph, seedFor(GetParam().name)));
  EXPECT_TRUE(r.passes(kAlpha)) << GetParam().name << ": " << r.message << " (alpha " << kAlpha << ")";
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-6) << r.message;
}

TEST_P(PhaseTest, SamplePdfEqualsEval) {
  const PhaseFunction ph = GetParam().phase;
  RNG rng(7);
  for (int i = 0; i < 20000; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    double pdf = -1;
    const Vec3 w = ph.sample(kDir, u1, u2, &pdf);
    ASSERT_NEAR(length(w), 1.0, 1e-12);
    const double ev = ph.eval(dot(w, kDir));
    ASSERT_GT(pdf, 0);
    ASSERT_NEAR(pdf, ev, 1e-9 * ev) << "u1 = " << u1 << ", u2 = " << u2;
  }
}

TEST_P(PhaseTest, IntegratesToOne) { EXPECT_NEAR(cosMoment(GetParam().phase, 0), 1.0, 1e-4); }

TEST_P(PhaseTest, MeanCosineMatchesQuadrature) {
  const PhaseFunction ph = GetParam().phase;
  const double expectedMean = cosMoment(ph, 1);
  EXPECT_NEAR(ph.meanCosine(), expectedMean, 1e-6) << GetParam().name;
  EXPECT_EQ(ph.g1, ph.meanCosine()) << GetParam().name;  // kept by the factories
  if (ph.type == PhaseFunction::Type::HenyeyGreenstein) {
    EXPECT_NEAR(expectedMean, ph.g, 1e-6);
  } else if (ph.type == PhaseFunction::Type::Isotropic) {
    EXPECT_NEAR(expectedMean, 0.0, 1e-9);
  }
  RNG rng(0xc051);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    const double c = dot(ph.sample(kDir, u1, u2, nullptr), kDir);
    sum += c;
    sum2 += c * c;
  }
  const double mean = sum / n;
  const double var = std::max(0.0, sum2 / n - mean * mean);
  const double se = std::sqrt(var / (n - 1));
  EXPECT_NEAR(mean, ph.type == PhaseFunction::Type::HenyeyGreenstein ? ph.g : expectedMean, 3 * se) << GetParam().name;
}

TEST_P(PhaseTest, ForwardFractionFollowsSign) {
  const PhaseFunction ph = GetParam().phase;
  const double g = ph.type == PhaseFunction::Type::Isotropic ? 0.0 : ph.g;
  RNG rng(0xf0f0);
  const int n = 100000;
  int forward = 0;
  for (int i = 0; i < n; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    if (dot(ph.sample(kDir, u1, u2, nullptr), kDir) > 0) ++forward;
  }
  const double frac = double(forward) / n;
  if (g > 0) {
    EXPECT_GT(frac, 0.5) << GetParam().name;
  } else if (g < 0) {
    EXPECT_LT(frac, 0.5) << GetParam().name;
  } else {
    EXPECT_NEAR(frac, 0.5, 4 * std::sqrt(0.25 / n)) << GetParam().name;
  }
}

INSTANTIATE_TEST_SUITE_P(AllPhaseFunctions, PhaseTest, ::testing::ValuesIn(allCases()),
                         [](const ::testing::TestParamInfo<PhaseCase>& info) { return info.param.name; });

// Forward-scattering eval is larger in the forward direction for g, k > 0.
TEST(PhaseSign, EvalPeaksForwardForPositiveG) {
  for (double g : {0.3, 0.7, 0.95}) {
    EXPECT_GT(PhaseFunction::hg(g).eval(1.0), PhaseFunction::hg(g).eval(-1.0));
    EXPECT_GT(PhaseFunction::schlick(g).eval(1.0), PhaseFunction::schlick(g).eval(-1.0));
    EXPECT_LT(PhaseFunction::hg(-g).eval(1.0), PhaseFunction::hg(-g).eval(-1.0));
    EXPECT_LT(PhaseFunction::schlick(-g).eval(1.0), PhaseFunction::schlick(-g).eval(-1.0));
  }
}

// Schlick's mean cosine in closed form, for k != 0:
//   <c> = 1/k - (1 - k^2) / (2 k^2) ln((1 + k) / (1 - k))   (~ 2k/3 for small k)
// cross-checks the quadrature that MeanCosineMatchesQuadrature relies on.
TEST(PhaseSchlick, MeanCosineClosedForm) {
  for (double k : {-0.9, -0.5, 0.5, 0.95}) {
    const double closed = 1.0 / k - (1.0 - k * k) / (2.0 * k * k) * std::log((1.0 + k) / (1.0 - k));
    EXPECT_NEAR(cosMoment(PhaseFunction::schlick(k), 1), closed, 1e-6) << "k = " << k;
  }
}

// The small-k series and the closed form meet without a jump.
TEST(PhaseSchlick, MeanCosineContinuousNearZero) {
  for (double k : {-2e-3, -9.99e-4, -1e-6, 1e-6, 9.99e-4, 1.001e-3, 2e-3})
    EXPECT_NEAR(PhaseFunction::schlick(k).meanCosine(), cosMoment(PhaseFunction::schlick(k), 1), 1e-9) << "k = " << k;
}

void expectSampleCosIncreasing(const PhaseFunction& ph, double k) {
  EXPECT_NEAR(ph.sampleCos(0.0), -1.0, 1e-12) << "k = " << k;
  EXPECT_NEAR(ph.sampleCos(1.0), 1.0, 1e-12) << "k = " << k;
  double prev = ph.sampleCos(0.0);
  for (int i = 1; i <= 4096; ++i) {
    const double c = ph.sampleCos(i / 4096.0);
    ASSERT_GE(c, prev) << "k = " << k << ", u = " << i / 4096.0;
    prev = c;
  }
}

TEST(PhaseSchlick, SampleCosEndpointsAndMonotone) {
  for (double k : {-0.95, -0.9, -0.5, -0.01, -2e-6, 2e-6, 0.01, 0.3, 0.5, 0.9, 0.95})
    expectSampleCosIncreasing(PhaseFunction::schlick(k), k);
}

// The same orientation must hold for k = 0 and |k| below the isotropic
// fallback threshold, otherwise the u -> cos t map flips as k crosses 1e-6
// (harmless for plain Monte Carlo, but it breaks stratification/QMC and
// correlated sampling between nearby k).
TEST(PhaseSchlick, SampleCosOrientationNearZeroK) {
  for (double k : {-1e-7, 0.0, 1e-7}) expectSampleCosIncreasing(PhaseFunction::schlick(k), k);
}

// The inverse CDF really is the inverse of the CDF of eval: CDF(sampleCos(u)) = u.
TEST(PhaseInverseCdf, CdfOfSampleCosIsIdentity) {
  std::vector<PhaseCase> cases = allCases();
  for (const PhaseCase& pc : cases) {
    const PhaseFunction& ph = pc.phase;
    for (double u : {0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99}) {
      const double c = ph.sampleCos(u);
      const double cdf =
          test::adaptiveSimpson([&](double x) { return 2.0 * kPi * ph.eval(x); }, -1.0, c, 1e-12, 40, 16);
      // The isotropic maps (isotropic, g = 0) may run in either direction.
      const bool isotropic = ph.type == PhaseFunction::Type::Isotropic || ph.g == 0;
      const double err = isotropic ? std::min(std::abs(cdf - u), std::abs(cdf - (1 - u))) : std::abs(cdf - u);
      EXPECT_LT(err, 1e-7) << pc.name << " u = " << u << ", CDF(sampleCos(u)) = " << cdf;
    }
  }
}

// ---------------------------------------------------------------------------
// Negative controls: the test must be able to fail.
// ---------------------------------------------------------------------------

TEST(PhaseChi2Negative, HgSamplesAgainstWrongG) {
  const PhaseFunction s = PhaseFunction::hg(0.5), p = PhaseFunction::hg(0.3);
  const Chi2Result r = test::chi2TestSphere(phaseSampler(s, kDir), phasePdf(p, kDir), optionsFor(p, 99));
  EXPECT_LT(r.pValue, 1e-6) << r.message;
}

TEST(PhaseChi2Negative, SchlickSampledWithKPdfWithMinusK) {
  for (double k : {0.5, -0.5}) {
    const PhaseFunction s = PhaseFunction::schlick(k), p = PhaseFunction::schlick(-k);
    const Chi2Result r = test::chi2TestSphere(phaseSampler(s, kDir), phasePdf(p, kDir), optionsFor(p, 98));
    EXPECT_LT(r.pValue, 1e-6) << "k = " << k << ": " << r.message;
  }
}

// A subtly biased azimuth (the polar distribution is right) must also fail.
TEST(PhaseChi2Negative, BiasedAzimuth) {
  const PhaseFunction ph = PhaseFunction::hg(0.3);
  auto sampler = [&](RNG& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    return directionAround(kDir, ph.sampleCos(u1), u2 * (0.9 + 0.1 * u2));
  };
  const Chi2Result r = test::chi2TestSphere(sampler, phasePdf(ph, kDir), optionsFor(ph, 97));
  EXPECT_LT(r.pValue, 1e-6) << r.message;
}

// Sampling about -d (the classic convention mix-up) must fail for g != 0.
TEST(PhaseChi2Negative, WrongConventionFails) {
  const PhaseFunction ph = PhaseFunction::hg(0.3);
  const Chi2Result r = test::chi2TestSphere(phaseSampler(ph, -kDir), phasePdf(ph, kDir), optionsFor(ph, 96));
  EXPECT_LT(r.pValue, 1e-6) << r.message;
}

}  // namespace
}  // namespace murk
