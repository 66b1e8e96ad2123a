// Header-only statistical test toolkit for samplers (chi-square goodness of
// fit), in the spirit of pbrt-v4's src/pbrt/bsdfs_test.cpp and Mitsuba's
// mi.chi2.ChiSquareTest:
//
//   * regularised incomplete gamma P(a, x), Q(a, x) (Numerical Recipes style:
//     power series for x < a + 1, modified-Lentz continued fraction otherwise)
//     and the chi-square CDF / p-value built on them;
//   * chi2Test(): Pearson's statistic with pooling of low-expected cells
//     (as pbrt's chi2test), returning {statistic, dof, pValue};
//   * chi2TestSphere(): histogram of sampled directions over
//     (cos theta in [-1,1]) x (phi in [0, 2 pi)) around an axis, with the
//     expected counts obtained by integrating the pdf over each cell with
//     nested adaptive Simpson quadrature;
//   * chi2Test1D(): histogram of scalar samples on [a, b] (plus one overflow
//     cell for samples outside, e.g. "escaped" free flights), expected counts
//     by adaptive Simpson per bin;
//   * sidakAlpha(): per-test significance for a suite of independent tests.
//
// Everything is deterministic: each test owns an RNG seeded from a fixed
// value (overridable through the options).
//
// Caveat: the pdf functors must be finite at every point they are evaluated
// at (quadrature nodes include cell boundaries); integrable singularities are
// not supported.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "core/math.h"
#include "core/rng.h"

namespace murk {
namespace test {

// ---------------------------------------------------------------------------
// Special functions
// ---------------------------------------------------------------------------

namespace detail {

constexpr double kGammaEps = 1e-15;    // relative accuracy target
constexpr double kGammaTiny = 1e-300;  // guards the Lentz recurrences

inline int gammaMaxIterations(double a) {
  // Both expansions need O(sqrt(a)) terms near x ~ a; be generous.
  return 1000 + int(20.0 * std::sqrt(a));
}

// exp(-x + a ln x - lnGamma(a)), the common prefactor of P and Q.
inline double gammaPrefactor(double a, double x) { return std::exp(-x + a * std::log(x) - std::lgamma(a)); }

// P(a, x) by its power series; converges quickly for x < a + 1.
inline double gammaPSeries(double a, double x) {
  double ap = a, del = 1.0 / a, sum = del;
  const int maxIt = gammaMaxIterations(a);
  for (int n = 0; n < maxIt; ++n) {
    ap += 1.0;
    del *= x / ap;
    sum += del;
    if (std::abs(del) < std::abs(sum) * kGammaEps) break;
  }
  return sum * gammaPrefactor(a, x);
}

// Q(a, x) by its continued fraction (modified Lentz); for x >= a + 1.
inline double gammaQContinuedFraction(double a, double x) {
  double b = x + 1.0 - a;
  double c = 1.0 / kGammaTiny;
  double d = 1.0 / b;
  double h = d;
  const int maxIt = gammaMaxIterations(a);
  for (int i = 1; i <= maxIt; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kGammaTiny) d = kGammaTiny;
    c = b + an / c;
    if (std::abs(c) < kGammaTiny) c = kGammaTiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < kGammaEps) break;
  }
  return gammaPrefactor(a, x) * h;
}

}  // namespace detail

// Regularised lower incomplete gamma P(a, x) = gamma(a, x) / Gamma(a), a > 0.
inline double regularizedGammaP(double a, double x) {
  if (!(a > 0) || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0) return 0.0;
  if (std::isinf(x)) return 1.0;
  if (x < a + 1.0) return detail::gammaPSeries(a, x);
  return 1.0 - detail::gammaQContinuedFraction(a, x);
}

// Regularised upper incomplete gamma Q(a, x) = 1 - P(a, x). Computed directly
// (not as 1 - P) where it is small, so tiny p-values keep their precision.
inline double regularizedGammaQ(double a, double x) {
  if (!(a > 0) || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0) return 1.0;
  if (std::isinf(x)) return 0.0;
  if (x < a + 1.0) return 1.0 - detail::gammaPSeries(a, x);
  return detail::gammaQContinuedFraction(a, x);
}

// CDF of the chi-square distribution with `dof` degrees of freedom.
inline double chi2CDF(double x, double dof) { return regularizedGammaP(0.5 * dof, 0.5 * x); }

// Probability of a statistic at least as large as `statistic` under H0.
inline double chi2PValue(double statistic, double dof) { return regularizedGammaQ(0.5 * dof, 0.5 * statistic); }

// Sidak correction: the per-test significance level such that a suite of
// `numTests` independent tests has family-wise false-failure rate `alpha`.
inline double sidakAlpha(double alpha, int numTests) {
  if (numTests <= 1) return alpha;
  return -std::expm1(std::log1p(-alpha) / double(numTests));
}

// Default significance of a whole test suite (as pbrt's bsdfs_test uses).
constexpr double kDefaultSuiteAlpha = 0.01;

// ---------------------------------------------------------------------------
// Quadrature
// ---------------------------------------------------------------------------

namespace detail {

template <typename F>
double adaptiveSimpsonRec(F& f, double a, double b, double fa, double fm, double fb, double whole, double eps,
                          int depth) {
  const double m = 0.5 * (a + b);
  const double lm = 0.5 * (a + m), rm = 0.5 * (m + b);
  const double flm = f(lm), frm = f(rm);
  const double left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
  const double right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
  const double sum = left + right;
  const double delta = sum - whole;
  if (depth <= 0 || std::abs(delta) <= 15.0 * eps || !(lm > a && rm < b))
    return sum + delta / 15.0;  // Richardson extrapolation
  return adaptiveSimpsonRec(f, a, m, fa, flm, fm, left, 0.5 * eps, depth - 1) +
         adaptiveSimpsonRec(f, m, b, fm, frm, fb, right, 0.5 * eps, depth - 1);
}

}  // namespace detail

// Adaptive Simpson quadrature of f over [a, b] to absolute tolerance `eps`.
// The interval is first split into `initialPieces` panels so that a narrow
// feature is not missed by the first five nodes.
template <typename F>
double adaptiveSimpson(F&& f, double a, double b, double eps = 1e-10, int maxDepth = 30, int initialPieces = 4) {
  if (!(b > a)) return 0.0;
  double total = 0.0;
  const int n = std::max(1, initialPieces);
  const double h = (b - a) / n;
  double x0 = a, f0 = f(a);
  for (int i = 0; i < n; ++i) {
    const double x1 = (i + 1 == n) ? b : a + (i + 1) * h;
    const double xm = 0.5 * (x0 + x1);
    const double fm = f(xm), f1 = f(x1);
    const double whole = (x1 - x0) / 6.0 * (f0 + 4.0 * fm + f1);
    total += detail::adaptiveSimpsonRec(f, x0, x1, f0, fm, f1, whole, eps / n, maxDepth);
    x0 = x1;
    f0 = f1;
  }
  return total;
}

// Nested adaptive Simpson over [x0, x1] x [y0, y1] (x outer, y inner), to an
// absolute tolerance of roughly `eps`.
template <typename F>
double adaptiveSimpson2D(F&& f, double x0, double x1, double y0, double y1, double eps = 1e-10, int maxDepthOuter = 30,
                         int maxDepthInner = 16) {
  const double w = std::max(x1 - x0, 1e-300);
  // The inner error acts as noise on the outer integrand; keep it well below
  // what the outer refinement test can resolve.
  const double innerEps = 1e-3 * eps / w;
  auto inner = [&](double x) {
    return adaptiveSimpson([&](double y) { return f(x, y); }, y0, y1, innerEps, maxDepthInner, 2);
  };
  return adaptiveSimpson(inner, x0, x1, eps, maxDepthOuter, 4);
}

// ---------------------------------------------------------------------------
// Pearson chi-square with pooling
// ---------------------------------------------------------------------------

struct Chi2Result {
  double statistic = 0;
  int dof = 0;
  double pValue = 0;         // 0 on a hard failure (see message)
  double expectedTotal = 0;  // sum of expected counts (diagnostic)
  double observedTotal = 0;  // sum of observed counts (diagnostic)
  std::string message;       // empty on success; reason / worst cell otherwise

  // Passes at per-test significance level `alpha`.
  bool passes(double alpha) const { return std::isfinite(pValue) && pValue >= alpha; }
};

// Pearson's chi-square test of observed against expected cell counts.
// Cells are visited in increasing order of expected count; cells with an
// expected count below `minExpected` are pooled together (and the pool keeps
// absorbing cells until it reaches `minExpected`), as pbrt-v4's chi2test does.
// Observed counts in cells with zero expected count are a hard failure
// (pValue = 0) once they exceed `zeroExpectedTolerance` times the total
// observed count (pbrt uses 1e-5 of the sample count).
inline Chi2Result chi2Test(const std::vector<double>& observed, const std::vector<double>& expected,
                           double minExpected = 5.0, double zeroExpectedTolerance = 1e-5) {
  Chi2Result r;
  const size_t n = std::min(observed.size(), expected.size());
  if (observed.size() != expected.size()) {
    r.message = "observed/expected size mismatch";
    return r;
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(expected[i]) || expected[i] < 0) {
      r.message = "invalid expected count in cell " + std::to_string(i);
      return r;
    }
    r.expectedTotal += expected[i];
    r.observedTotal += observed[i];
  }
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return expected[a] < expected[b]; });

  double pooledObs = 0, pooledExp = 0, stat = 0, worst = -1;
  size_t worstCell = 0;
  int dof = 0;
  for (size_t i : order) {
    const double o = observed[i], e = expected[i];
    if (e == 0) {
      if (o > zeroExpectedTolerance * r.observedTotal) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%.0f samples in cell %zu whose expected count is 0", o, i);
        r.message = buf;
        r.pValue = 0;
        return r;
      }
    } else if (e < minExpected || (pooledExp > 0 && pooledExp < minExpected)) {
      pooledObs += o;
      pooledExp += e;
    } else {
      const double term = (o - e) * (o - e) / e;
      if (term > worst) {
        worst = term;
        worstCell = i;
      }
      stat += term;
      ++dof;
    }
  }
  if (pooledExp > 0 || pooledObs > 0) {
    const double term = (pooledObs - pooledExp) * (pooledObs - pooledExp) / pooledExp;
    stat += term;
    ++dof;
  }
  dof -= 1;  // counts are constrained by the total; no fitted parameters
  r.statistic = stat;
  r.dof = dof;
  if (dof < 1) {
    r.message = "too few degrees of freedom";
    r.pValue = 0;
    return r;
  }
  r.pValue = chi2PValue(stat, dof);
  if (!std::isfinite(r.pValue)) r.pValue = 0;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "chi2 = %.6g, dof = %d, p = %.6g; worst cell %zu (observed %.0f, expected %.2f); "
                "observed total %.0f, expected total %.6g",
                stat, dof, r.pValue, worstCell, worst >= 0 ? observed[worstCell] : 0.0,
                worst >= 0 ? expected[worstCell] : 0.0, r.observedTotal, r.expectedTotal);
  r.message = buf;
  return r;
}

// ---------------------------------------------------------------------------
// Spherical directions
// ---------------------------------------------------------------------------

// Cell edges in cos theta for the spherical test (increasing, from -1 to 1).
inline std::vector<double> uniformCosEdges(int n) {
  std::vector<double> e(size_t(n) + 1);
  for (int i = 0; i <= n; ++i) e[size_t(i)] = -1.0 + 2.0 * i / n;
  e.front() = -1.0;
  e.back() = 1.0;
  return e;
}

// Edges concentrated towards cos = +1 (forward = true) or -1 with the given
// power (> 1), for strongly peaked lobes: c_i = 1 - 2 (1 - i/n)^power.
inline std::vector<double> peakedCosEdges(int n, double power, bool forward) {
  std::vector<double> e(size_t(n) + 1);
  for (int i = 0; i <= n; ++i) {
    const double t = double(i) / n;
    e[size_t(i)] = forward ? 1.0 - 2.0 * std::pow(1.0 - t, power) : -1.0 + 2.0 * std::pow(t, power);
  }
  e.front() = -1.0;
  e.back() = 1.0;
  return e;
}

struct SphereTestOptions {
  Vec3 axis{0, 0, 1};            // binning axis (unit)
  int cosBins = 32;              // used when cosEdges is empty
  std::vector<double> cosEdges;  // optional explicit edges in cos theta
  int phiBins = 32;
  int64_t samples = 1000000;
  uint64_t seed = 0x6d75726b63686932ULL;  // "murkchi2"
  double minExpected = 5.0;
  double integrationTolerance = 1e-9;  // absolute, per unit solid angle of a cell
  double unitTolerance = 1e-6;         // |length(w) - 1| allowed for samples
};

// Chi-square test of a direction sampler `Vec3 sampler(RNG&)` against a pdf
// `double pdf(const Vec3&)` with respect to solid angle. The sampler may
// return a zero vector to signal a failed sample (counted in an extra cell
// whose expected count is N (1 - integral of pdf)). Non-finite or non-unit
// directions are a hard failure.
template <typename Sampler, typename Pdf>
Chi2Result chi2TestSphere(Sampler&& sampler, Pdf&& pdf, const SphereTestOptions& opt = {}) {
  const std::vector<double> edges = opt.cosEdges.empty() ? uniformCosEdges(opt.cosBins) : opt.cosEdges;
  const int nc = int(edges.size()) - 1, np = opt.phiBins;
  Chi2Result bad;
  if (nc < 1 || np < 1 || opt.samples <= 0) {
    bad.message = "bad sphere test options";
    return bad;
  }
  const Frame frame(normalize(opt.axis));
  const size_t cells = size_t(nc) * size_t(np);
  std::vector<double> observed(cells + 1, 0.0), expected(cells + 1, 0.0);

  RNG rng(opt.seed);
  for (int64_t i = 0; i < opt.samples; ++i) {
    const Vec3 w = sampler(rng);
    if (!isFinite(w)) {
      bad.message = "non-finite sample direction";
      return bad;
    }
    const double len = length(w);
    if (len == 0) {
      observed[cells] += 1;
      continue;
    }
    if (std::abs(len - 1.0) > opt.unitTolerance) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "sample direction of length %.17g", len);
      bad.message = buf;
      return bad;
    }
    const Vec3 l = frame.toLocal(w / len);
    const double c = clamp(l.z, -1.0, 1.0);
    double phi = std::atan2(l.y, l.x);
    if (phi < 0) phi += 2.0 * kPi;
    int ic = int(std::upper_bound(edges.begin(), edges.end(), c) - edges.begin()) - 1;
    ic = std::min(std::max(ic, 0), nc - 1);
    int ip = int(phi * (np / (2.0 * kPi)));
    ip = std::min(std::max(ip, 0), np - 1);
    observed[size_t(ic) * size_t(np) + size_t(ip)] += 1;
  }

  double mass = 0;
  const double dphi = 2.0 * kPi / np;
  for (int ic = 0; ic < nc; ++ic) {
    const double c0 = edges[size_t(ic)], c1 = edges[size_t(ic) + 1];
    for (int ip = 0; ip < np; ++ip) {
      const double p0 = ip * dphi, p1 = (ip + 1 == np) ? 2.0 * kPi : (ip + 1) * dphi;
      auto f = [&](double c, double phi) {
        const double s = safeSqrt(1.0 - c * c);
        return pdf(frame.toWorld({s * std::cos(phi), s * std::sin(phi), c}));
      };
      const double eps = opt.integrationTolerance * (c1 - c0) * (p1 - p0);
      const double m = std::max(0.0, adaptiveSimpson2D(f, c0, c1, p0, p1, eps));
      mass += m;
      expected[size_t(ic) * size_t(np) + size_t(ip)] = m * double(opt.samples);
    }
  }
  expected[cells] = std::max(0.0, 1.0 - mass) * double(opt.samples);
  if (expected[cells] < 1e-6 * double(opt.samples)) expected[cells] = 0;  // quadrature noise
  return chi2Test(observed, expected, opt.minExpected);
}

// Convenience: the p-value only.
template <typename Sampler, typename Pdf>
double chi2SpherePValue(Sampler&& sampler, Pdf&& pdf, const SphereTestOptions& opt = {}) {
  return chi2TestSphere(sampler, pdf, opt).pValue;
}

// ---------------------------------------------------------------------------
// One-dimensional distributions
// ---------------------------------------------------------------------------

struct Test1DOptions {
  uint64_t seed = 0x6d75726b31646368ULL;  // "murk1dch"
  double minExpected = 5.0;
  double integrationTolerance = 1e-10;  // absolute, relative to the pdf's unit mass
};

// Chi-square test of a scalar sampler `double sampler(RNG&)` against a pdf
// `double pdf(double)` on [a, b], histogrammed into `bins` equal bins. Samples
// outside [a, b] (including +-infinity, e.g. a free flight that escaped the
// medium) fall into one extra overflow cell whose expected count is
// samples * (1 - integral of pdf over [a, b]); so the pdf must be normalised
// over the whole line (plus any discrete "escape" probability), not over
// [a, b]. A NaN sample is a hard failure.
template <typename Sampler, typename Pdf>
Chi2Result chi2Test1D(Sampler&& sampler, Pdf&& pdf, double a, double b, int bins, int64_t samples,
                      const Test1DOptions& opt = {}) {
  Chi2Result bad;
  if (!(b > a) || bins < 1 || samples <= 0) {
    bad.message = "bad 1-D test arguments";
    return bad;
  }
  std::vector<double> observed(size_t(bins) + 1, 0.0), expected(size_t(bins) + 1, 0.0);
  const double h = (b - a) / bins;
  RNG rng(opt.seed);
  for (int64_t i = 0; i < samples; ++i) {
    const double x = sampler(rng);
    if (std::isnan(x)) {
      bad.message = "NaN sample";
      return bad;
    }
    if (x < a || x > b) {
      observed[size_t(bins)] += 1;
      continue;
    }
    int k = int((x - a) / h);
    k = std::min(std::max(k, 0), bins - 1);
    observed[size_t(k)] += 1;
  }
  double mass = 0;
  for (int k = 0; k < bins; ++k) {
    const double x0 = a + k * h, x1 = (k + 1 == bins) ? b : a + (k + 1) * h;
    const double m = std::max(0.0, adaptiveSimpson(pdf, x0, x1, opt.integrationTolerance / bins));
    mass += m;
    expected[size_t(k)] = m * double(samples);
  }
  expected[size_t(bins)] = std::max(0.0, 1.0 - mass) * double(samples);
  if (expected[size_t(bins)] < 1e-7 * double(samples)) expected[size_t(bins)] = 0;
  return chi2Test(observed, expected, opt.minExpected);
}

}  // namespace test
}  // namespace murk
