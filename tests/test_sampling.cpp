// Tests of core/sampling.h (warps, Frame, MIS weights) and self-tests of the
// chi-square toolkit in chi2.h.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "chi2.h"
#include "core/lowdiscrepancy.h"
#include "core/math.h"
#include "core/rng.h"
#include "core/sampling.h"
#include "materials/bsdf.h"

namespace murk {
namespace {

using test::Chi2Result;
using test::SphereTestOptions;

// Positive chi-square tests of warps in this file (Sidak correction).
constexpr int kNumChi2Tests = 5;
const double kAlpha = test::sidakAlpha(test::kDefaultSuiteAlpha, kNumChi2Tests);

const Vec3 kTilted = normalize(Vec3(0.48, -0.36, 0.8));

auto uniformSphereSampler = [](RNG& rng) {
  const double u1 = rng.uniform(), u2 = rng.uniform();
  return sampleUniformSphere(u1, u2);
};
auto cosineHemisphereSampler = [](RNG& rng) {
  const double u1 = rng.uniform(), u2 = rng.uniform();
  return sampleCosineHemisphere(u1, u2);
};

SphereTestOptions opts(const Vec3& axis, uint64_t seed) {
  SphereTestOptions o;
  o.axis = axis;
  o.cosBins = 24;
  o.phiBins = 24;
  o.samples = 400000;
  o.seed = seed;
  return o;
}

// ---------------------------------------------------------------------------
// Warps
// ---------------------------------------------------------------------------

TEST(SamplingChi2, UniformSphereAboutZ) {
  const Chi2Result r = test::chi2TestSphere(
      uniformSphereSampler, [](const Vec3&) { return uniformSpherePdf(); }, opts(Vec3(0, 0, 1), 1));
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-9);
}

TEST(SamplingChi2, UniformSphereAboutTiltedAxis) {
  const Chi2Result r = test::chi2TestSphere(
      uniformSphereSampler, [](const Vec3&) { return uniformSpherePdf(); }, opts(kTilted, 2));
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
}

TEST(SamplingChi2, CosineHemisphereAboutZ) {
  const Chi2Result r = test::chi2TestSphere(
      cosineHemisphereSampler, [](const Vec3& w) { return cosineHemispherePdf(w.z); }, opts(Vec3(0, 0, 1), 3));
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-6);
}

// Binned about a tilted axis the pdf varies with phi and has a kink across
// cells: exercises the 2-D quadrature of the expected counts.
TEST(SamplingChi2, CosineHemisphereAboutTiltedAxis) {
  const Chi2Result r = test::chi2TestSphere(
      cosineHemisphereSampler, [](const Vec3& w) { return cosineHemispherePdf(w.z); }, opts(kTilted, 4));
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-6);
}

// directionAround about an arbitrary axis with uniform cos is uniform.
TEST(SamplingChi2, DirectionAroundUniformCos) {
  auto sampler = [](RNG& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    return directionAround(kTilted, 1.0 - 2.0 * u1, u2);
  };
  const Chi2Result r = test::chi2TestSphere(
      sampler, [](const Vec3&) { return kInv4Pi; }, opts(Vec3(0, 0, 1), 5));
  EXPECT_TRUE(r.passes(kAlpha)) << r.message;
}

TEST(SamplingChi2Negative, UniformSphereIsNotCosine) {
  const Chi2Result r = test::chi2TestSphere(
      uniformSphereSampler, [](const Vec3& w) { return 0.5 * kInv4Pi + 0.5 * cosineHemispherePdf(w.z); },
      opts(Vec3(0, 0, 1), 6));
  EXPECT_LT(r.pValue, 1e-6) << r.message;
}

TEST(SamplingChi2Negative, SamplesWhereThePdfIsZeroFail) {
  // Uniform-sphere samples against the hemisphere pdf: half land in cells
  // whose expected count is 0.
  const Chi2Result r = test::chi2TestSphere(
      uniformSphereSampler, [](const Vec3& w) { return cosineHemispherePdf(w.z); }, opts(Vec3(0, 0, 1), 7));
  EXPECT_EQ(r.pValue, 0.0) << r.message;
}

TEST(SamplingChi2Negative, NonUnitSampleIsAHardFailure) {
  auto sampler = [](RNG& rng) { return 1.01 * sampleUniformSphere(rng.uniform(), 0.5); };
  const Chi2Result r = test::chi2TestSphere(
      sampler, [](const Vec3&) { return kInv4Pi; }, opts(Vec3(0, 0, 1), 8));
  EXPECT_EQ(r.pValue, 0.0);
  EXPECT_NE(r.message.find("length"), std::string::npos) << r.message;
}

TEST(SamplingWarps, HemisphereSamplesAreUnitAndUpper) {
  RNG rng(11);
  for (int i = 0; i < 100000; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    const Vec3 w = sampleCosineHemisphere(u1, u2);
    ASSERT_NEAR(length(w), 1.0, 1e-12);
    ASSERT_GE(w.z, 0.0);
    const Vec3 s = sampleUniformSphere(u1, u2);
    ASSERT_NEAR(length(s), 1.0, 1e-12);
  }
  // Corners and centre of the square.
  for (double u1 : {0.0, 0.5, 1.0})
    for (double u2 : {0.0, 0.5, 1.0}) EXPECT_NEAR(length(sampleCosineHemisphere(u1, u2)), 1.0, 1e-12);
  EXPECT_NEAR(sampleCosineHemisphere(0.5, 0.5).z, 1.0, 1e-15);
}

// ---------------------------------------------------------------------------
// Frame
// ---------------------------------------------------------------------------

void expectOrthonormal(const Vec3& n, double tol = 1e-12) {
  const Frame f(n);
  EXPECT_NEAR(length(f.s), 1.0, tol) << n.x << " " << n.y << " " << n.z;
  EXPECT_NEAR(length(f.t), 1.0, tol) << n.x << " " << n.y << " " << n.z;
  EXPECT_NEAR(dot(f.s, f.t), 0.0, tol) << n.x << " " << n.y << " " << n.z;
  EXPECT_NEAR(dot(f.s, f.n), 0.0, tol) << n.x << " " << n.y << " " << n.z;
  EXPECT_NEAR(dot(f.t, f.n), 0.0, tol) << n.x << " " << n.y << " " << n.z;
  // Right-handed: s x t = n.
  const Vec3 c = cross(f.s, f.t);
  EXPECT_NEAR(length(c - n), 0.0, tol) << n.x << " " << n.y << " " << n.z;
  // toLocal inverts toWorld; the normal maps to +z.
  const Vec3 v(0.3, -0.7, 0.2);
  EXPECT_NEAR(length(f.toLocal(f.toWorld(v)) - v), 0.0, tol);
  EXPECT_NEAR(length(f.toLocal(n) - Vec3(0, 0, 1)), 0.0, tol);
}

TEST(FrameTest, OrthonormalForRandomNormals) {
  RNG rng(21);
  for (int i = 0; i < 20000; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    expectOrthonormal(sampleUniformSphere(u1, u2));
    if (HasFailure()) return;
  }
}

TEST(FrameTest, OrthonormalNearMinusZ) {
  expectOrthonormal(Vec3(0, 0, -1));
  expectOrthonormal(Vec3(0, 0, 1));
  expectOrthonormal(Vec3(-0.0, 0.0, -1.0));
  expectOrthonormal(Vec3(1, 0, 0));
  expectOrthonormal(Vec3(0, -1, 0));
  expectOrthonormal(normalize(Vec3(1e-300, -1e-300, -1)));
  for (double e : {1e-1, 1e-3, 1e-5, 1e-7, 1e-8, 1e-9, 1e-12, 1e-16, 1e-20}) {
    expectOrthonormal(normalize(Vec3(e, e, -1)));
    expectOrthonormal(normalize(Vec3(-e, 0.5 * e, -1)));
    expectOrthonormal(normalize(Vec3(e, -e, 1)));
  }
  // Equator, where the sign switch happens (n.z = +-0).
  expectOrthonormal(Vec3(0.6, 0.8, 0.0));
  expectOrthonormal(Vec3(0.6, 0.8, -0.0));
  RNG rng(22);
  for (int i = 0; i < 5000; ++i) {
    // Random normals within ~1e-4 rad of -z.
    const double u1 = rng.uniform(), u2 = rng.uniform();
    expectOrthonormal(directionAround(Vec3(0, 0, -1), 1.0 - 1e-8 * u1, u2));
    if (HasFailure()) return;
  }
}

// ---------------------------------------------------------------------------
// MIS
// ---------------------------------------------------------------------------

TEST(PowerHeuristicTest, BasicProperties) {
  EXPECT_DOUBLE_EQ(powerHeuristic(1.0, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(powerHeuristic(1.0, 3.0), 0.1);
  EXPECT_DOUBLE_EQ(powerHeuristic(3.0, 1.0), 0.9);
  EXPECT_DOUBLE_EQ(powerHeuristic(2.0, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(powerHeuristic(0.0, 2.0), 0.0);
  EXPECT_DOUBLE_EQ(powerHeuristic(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(powerHeuristic(kInfinity, 5.0), 1.0);  // delta lobe
  EXPECT_DOUBLE_EQ(powerHeuristic(5.0, kInfinity), 0.0);
  RNG rng(31);
  for (int i = 0; i < 10000; ++i) {
    const double f = 10.0 * rng.uniform() + 1e-6, g = 10.0 * rng.uniform() + 1e-6;
    const double w = powerHeuristic(f, g);
    ASSERT_GE(w, 0.0);
    ASSERT_LE(w, 1.0);
    ASSERT_NEAR(w + powerHeuristic(g, f), 1.0, 1e-14);  // partition of unity
    ASSERT_NEAR(w, f * f / (f * f + g * g), 1e-14);
    ASSERT_GE(powerHeuristic(f * 1.5, g), w);  // monotone in own pdf
    // Sharper than the balance heuristic: favours whichever pdf is larger.
    if (f >= g)
      ASSERT_GE(w, f / (f + g) - 1e-15);
    else
      ASSERT_LE(w, f / (f + g) + 1e-15);
    ASSERT_NEAR(powerHeuristic(4.0 * f, 4.0 * g), w, 1e-14);  // scale invariant
  }
}

// ---------------------------------------------------------------------------
// Toolkit self-tests
// ---------------------------------------------------------------------------

// Chi-square survival function in closed form: even dof 2m gives
// exp(-x/2) sum_{i<m} (x/2)^i / i!; odd dof 2m+1 gives
// erfc(sqrt(x/2)) + exp(-x/2) sum_{i=1..m} (x/2)^(i-1/2) / Gamma(i+1/2).
double chi2SurvivalClosedForm(double x, int dof) {
  const double h = 0.5 * x;
  if (dof % 2 == 0) {
    double term = 1, sum = 0;
    for (int i = 0; i < dof / 2; ++i) {
      sum += term;
      term *= h / (i + 1);
    }
    return std::exp(-h) * sum;
  }
  double sum = std::erfc(std::sqrt(h));
  for (int i = 1; i <= dof / 2; ++i) sum += std::exp(-h + (i - 0.5) * std::log(h) - std::lgamma(i + 0.5));
  return sum;
}

TEST(Chi2Toolkit, PValueMatchesClosedForms) {
  for (int dof : {1, 2, 3, 4, 5, 7, 10, 21, 40, 101}) {
    for (double q : {0.01, 0.3, 0.9, 1.0, 1.1, 2.0, 5.0, 20.0}) {
      const double x = q * dof;
      const double ref = chi2SurvivalClosedForm(x, dof);
      const double p = test::chi2PValue(x, dof);
      EXPECT_NEAR(p, ref, 1e-12 + 1e-10 * ref) << "dof " << dof << " x " << x;
      EXPECT_NEAR(test::chi2CDF(x, dof) + p, 1.0, 1e-13);
    }
  }
  // Far tail keeps relative precision (computed as Q, not 1 - P).
  EXPECT_NEAR(test::chi2PValue(1000.0, 2) / std::exp(-500.0), 1.0, 1e-10);
  EXPECT_NEAR(test::chi2PValue(400.0, 10) / chi2SurvivalClosedForm(400.0, 10), 1.0, 1e-10);
}

TEST(Chi2Toolkit, PValueKnownQuantiles) {
  EXPECT_NEAR(test::chi2PValue(3.841458820694124, 1), 0.05, 1e-12);
  EXPECT_NEAR(test::chi2PValue(5.991464547107979, 2), 0.05, 1e-12);
  EXPECT_NEAR(test::chi2PValue(23.209251158954356, 10), 0.01, 1e-11);
  EXPECT_NEAR(test::chi2PValue(135.80672317102673, 100), 0.01, 1e-10);
  EXPECT_NEAR(test::chi2PValue(1106.9689821, 1000), 0.01, 1e-8);
  // Large dof: the median of chi2(k) is ~ k (1 - 2/(9k))^3.
  const double k = 20000;
  EXPECT_NEAR(test::chi2PValue(k * std::pow(1 - 2 / (9 * k), 3), k), 0.5, 1e-4);
  // Edges.
  EXPECT_EQ(test::chi2PValue(0.0, 5), 1.0);
  EXPECT_EQ(test::chi2PValue(kInfinity, 5), 0.0);
  EXPECT_TRUE(std::isnan(test::chi2PValue(std::nan(""), 5)));
}

TEST(Chi2Toolkit, IncompleteGammaSpecialValues) {
  // P(1, x) = 1 - exp(-x); P(1/2, x) = erf(sqrt(x)).
  for (double x : {1e-6, 0.1, 0.5, 1.0, 1.9, 2.1, 5.0, 30.0}) {
    EXPECT_NEAR(test::regularizedGammaP(1.0, x), -std::expm1(-x), 1e-14);
    EXPECT_NEAR(test::regularizedGammaP(0.5, x), std::erf(std::sqrt(x)), 1e-14);
    EXPECT_NEAR(test::regularizedGammaQ(0.5, x), std::erfc(std::sqrt(x)), 1e-14 + 1e-12 * std::erfc(std::sqrt(x)));
  }
}

TEST(Chi2Toolkit, Sidak) {
  EXPECT_DOUBLE_EQ(test::sidakAlpha(0.01, 1), 0.01);
  const double a = test::sidakAlpha(0.01, 12);
  EXPECT_NEAR(1.0 - std::pow(1.0 - a, 12), 0.01, 1e-15);
  EXPECT_LT(a, 0.01 / 12 * 1.01);
  EXPECT_GT(a, 0.01 / 12);  // Sidak is slightly less strict than Bonferroni
}

TEST(Chi2Toolkit, PoolingAndDof) {
  // Exact fit: statistic 0, p = 1.
  {
    const Chi2Result r = test::chi2Test({10, 20, 30}, {10, 20, 30});
    EXPECT_EQ(r.statistic, 0.0);
    EXPECT_EQ(r.dof, 2);
    EXPECT_NEAR(r.pValue, 1.0, 1e-15);
  }
  // Cells with expected 1, 2, 3 pool into one cell of expected 6 (observed 9).
  {
    const Chi2Result r = test::chi2Test({3, 3, 3, 40, 50}, {1, 2, 3, 44, 50});
    EXPECT_EQ(r.dof, 2);  // pooled + 44 + 50, minus one
    EXPECT_NEAR(r.statistic, 9.0 / 6.0 + 16.0 / 44.0, 1e-12);
    EXPECT_NEAR(r.pValue, std::exp(-0.5 * r.statistic), 1e-12);
  }
  // A pool that is still short keeps absorbing the next-smallest cells.
  {
    const Chi2Result r = test::chi2Test({1, 6, 50, 50}, {1, 6, 50, 50}, 10.0);
    EXPECT_EQ(r.dof, 1);  // {1, 6, 50} pooled (reaches 57), + 50, minus one
  }
  // Samples where nothing is expected: hard failure.
  {
    const Chi2Result r = test::chi2Test({5, 100, 100}, {0, 105, 100});
    EXPECT_EQ(r.pValue, 0.0);
    EXPECT_FALSE(r.passes(1e-9));
  }
  // Empty expected cells with no samples are simply ignored.
  {
    const Chi2Result r = test::chi2Test({0, 100, 100}, {0, 100, 100});
    EXPECT_EQ(r.dof, 1);
    EXPECT_NEAR(r.pValue, 1.0, 1e-15);
  }
}

TEST(Chi2Toolkit, AdaptiveSimpson) {
  EXPECT_NEAR(test::adaptiveSimpson([](double x) { return std::exp(x); }, 0.0, 1.0, 1e-13), std::exp(1.0) - 1.0, 1e-12);
  // Narrow peak (Lorentzian of width 1e-4) still integrated.
  const double w = 1e-4;
  EXPECT_NEAR(test::adaptiveSimpson([&](double x) { return w / kPi / (x * x + w * w); }, -1.0, 1.5, 1e-10, 50, 8),
              (std::atan(1.5 / w) + std::atan(1.0 / w)) / kPi, 1e-8);
  EXPECT_NEAR(
      test::adaptiveSimpson2D([](double x, double y) { return x * std::cos(y); }, 0.0, 2.0, 0.0, kPi / 2, 1e-12), 2.0,
      1e-10);
}

// 1-D: exponential free flights truncated by a slab of thickness L. The
// sampler returns +inf when the flight escapes; the overflow cell expects
// N exp(-sigma L) of them.
TEST(Chi2Toolkit, OneDimensionalFreeFlight) {
  const double sigma = 1.7, L = 2.0;
  auto sampler = [&](RNG& rng) {
    const double t = -std::log(1.0 - rng.uniform()) / sigma;
    return t < L ? t : kInfinity;
  };
  auto pdf = [&](double t) { return sigma * std::exp(-sigma * t); };
  const Chi2Result r = test::chi2Test1D(sampler, pdf, 0.0, L, 64, 300000);
  EXPECT_TRUE(r.passes(test::kDefaultSuiteAlpha)) << r.message;
  EXPECT_NEAR(r.expectedTotal / r.observedTotal, 1.0, 1e-9);

  // Negative controls: 3% wrong extinction; NaN samples.
  auto wrong = [&](double t) { return 1.03 * sigma * std::exp(-1.03 * sigma * t); };
  EXPECT_LT(test::chi2Test1D(sampler, wrong, 0.0, L, 64, 300000).pValue, 1e-6);
  auto nanSampler = [](RNG& rng) { return rng.uniform() < 0.999 ? rng.uniform() : std::nan(""); };
  EXPECT_EQ(test::chi2Test1D(
                nanSampler, [](double) { return 1.0; }, 0.0, 1.0, 10, 10000)
                .pValue,
            0.0);
}

}  // namespace
}  // namespace murk

namespace murk {
// A refraction's radiance weight is 1/eta^2 and it reports eta^2, so the
// path tracer's roulette sees the throughput without the radiance scale;
// entering and leaving glass restores both (Veach 1997, 5.2).
TEST(GlassBSDF, RefractionReportsEtaSquared) {
  MaterialDesc gd;
  gd.type = MaterialDesc::Type::Glass;
  gd.ior = 1.5;
  const std::unique_ptr<Material> glass = makeMaterial(gd);
  const Vec3 n(0, 0, 1);
  const Vec3 woOut = normalize(Vec3(0.3, 0, 1));  // outside, above the surface
  int refractions = 0;
  for (int i = 0; i < 64; ++i) {
    BSDFSample in;
    ASSERT_TRUE(glass->sample(woOut, n, n, (i + 0.5) / 64, 0.5, 0.5, TransportMode::Radiance, &in));
    if (in.wi.z > 0) {  // reflected
      EXPECT_EQ(in.etaSq, 1.0);
      continue;
    }
    ++refractions;
    EXPECT_NEAR(in.weight.r * in.etaSq, 1.0, 1e-12);
    EXPECT_NEAR(in.etaSq, 2.25, 1e-12);
    // Leaving again through the same face, from inside.
    BSDFSample out;
    const Vec3 woIn = -in.wi;
    if (!glass->sample(woIn, n, n, 0.999, 0.5, 0.5, TransportMode::Radiance, &out)) continue;
    if (out.wi.z > 0) {
      EXPECT_NEAR(in.weight.r * out.weight.r * in.etaSq * out.etaSq, 1.0, 1e-12);
    }
  }
  EXPECT_GT(refractions, 32);
}
}  // namespace murk

namespace murk {

// ---------------------------------------------------------------------------
// Owen-scrambled Sobol pixel samples (core/lowdiscrepancy.h)
// ---------------------------------------------------------------------------

// The first 2^m samples of a pixel's set put one point in every elementary
// interval of area 2^-m (a (0, m, 2)-net), in every padded set.
TEST(PixelSamples, PowerOfTwoPrefixesAreNets) {
  for (uint64_t pixel : {1ull, 77ull, 123456789ull}) {
    for (uint32_t dim : {0u, 1u, 5u}) {
      for (int m : {2, 4, 6}) {
        const uint32_t n = 1u << m;
        for (int a = 0; a <= m; ++a) {  // intervals 2^a x 2^(m-a)
          std::vector<int> count(n, 0);
          for (uint32_t i = 0; i < n; ++i) {
            PixelSample ps{pixel, i, n};
            double u0, u1;
            ps.get2D(dim, &u0, &u1);
            ASSERT_GE(u0, 0.0);
            ASSERT_LT(u0, 1.0);
            ASSERT_GE(u1, 0.0);
            ASSERT_LT(u1, 1.0);
            const int cx = int(u0 * (1 << a)), cy = int(u1 * (1 << (m - a)));
            ++count[size_t(cx) * (1u << (m - a)) + size_t(cy)];
          }
          for (int c : count) ASSERT_EQ(c, 1) << "pixel " << pixel << " dim " << dim << " n " << n << " a " << a;
        }
      }
    }
  }
}

// Over pixels, any one sample is uniform on the square (scrambling keeps the
// estimator unbiased), and two padded sets of one sample are independent.
TEST(PixelSamples, UniformOverPixelsChi2) {
  const int bins = 8;
  const int64_t pixels = 64000;
  for (uint32_t index : {0u, 3u, 12u}) {
    std::vector<double> obs(bins * bins, 0), pair(bins * bins, 0);
    for (int64_t p = 0; p < pixels; ++p) {
      PixelSample ps{hashValues(uint64_t(p), 99), index, 16};
      double u0, u1, v0, v1;
      ps.get2D(0, &u0, &u1);
      ps.get2D(2, &v0, &v1);
      obs[size_t(int(u0 * bins) * bins + int(u1 * bins))] += 1;
      pair[size_t(int(u0 * bins) * bins + int(v0 * bins))] += 1;
    }
    const std::vector<double> expect(bins * bins, double(pixels) / (bins * bins));
    EXPECT_TRUE(test::chi2Test(obs, expect).passes(1e-3)) << "sample " << index;
    EXPECT_TRUE(test::chi2Test(pair, expect).passes(1e-3)) << "sets 0 and 2, sample " << index;
  }
}

// Adaptive rounds add blocks [n, 2n): each block is a net of its own in
// every set, so the added samples are stratified too.
TEST(PixelSamples, DoublingBlocksAreNets) {
  for (uint32_t dim : {0u, 3u}) {
    for (uint32_t n : {8u, 16u}) {
      std::vector<int> count(n, 0);
      for (uint32_t i = n; i < 2 * n; ++i) {
        PixelSample ps{42, i, n, n};
        double u0, u1;
        ps.get2D(dim, &u0, &u1);
        ++count[size_t(u0 * 4) * (n / 4) + size_t(u1 * (n / 4))];  // 4 x n/4 intervals
      }
      for (int c : count) ASSERT_EQ(c, 1) << "dim " << dim << " block [" << n << ", " << 2 * n << ")";
    }
  }
}

// The fast path (scrambling in the reversed domain) equals the textbook one.
TEST(PixelSamples, ReversedDomainMatchesTheDefinition) {
  RNG rng(9);
  for (uint32_t i = 0; i < 5000; ++i) {
    ASSERT_EQ(reverseBits32(sobol1Reversed(i)), sobol1(i)) << i;
    const uint32_t seed = rng.next(), v = rng.next();
    ASSERT_EQ(reverseBits32(owenScrambleReversed(reverseBits32(v), seed)), owenScramble(v, seed));
  }
  // Sobol's second dimension, in index order: 1/2, 3/4, 1/4, 5/8.
  EXPECT_EQ(sobol1(1), 0x80000000u);
  EXPECT_EQ(sobol1(2), 0xc0000000u);
  EXPECT_EQ(sobol1(3), 0x40000000u);
  EXPECT_EQ(sobol1(4), 0xa0000000u);
}

TEST(PixelSamples, PermutationIsABijection) {
  for (uint32_t n : {1u, 2u, 7u, 16u, 100u}) {
    std::vector<int> seen(n, 0);
    for (uint32_t i = 0; i < n; ++i) ++seen[permutationElement(i, n, 0x1234567u)];
    for (int s : seen) EXPECT_EQ(s, 1) << "n " << n;
  }
}

}  // namespace murk
