#include "media/blackbody.h"

#include <algorithm>
#include <cmath>

namespace murk {

namespace {

// x-bar, y-bar, z-bar at 360, 361, ..., 830 nm.
const double kCmf[471][3] = {
#include "media/cie1931_cmf.inc"
};

// XYZ -> linear sRGB / Rec.709, IEC 61966-2-1 (the matrix colour-science
// uses for "sRGB"; no chromatic adaptation, so D65 white maps to (1,1,1)).
const double kXyzToRgb[3][3] = {{3.2406, -1.5372, -0.4986}, {-0.9689, 1.8758, 0.0415}, {0.0557, -0.2040, 1.0570}};

// Planck's law up to a constant: B(lambda, T) ~ lambda^-5 / (exp(c2 / (lambda T)) - 1),
// with c2 = h c / k_B = 1.438776877e-2 m K. The constant cancels in the
// luminance normalisation.
double planckRelative(double lambdaNm, double kelvin) {
  constexpr double c2 = 1.438776877e-2;
  const double lambda = lambdaNm * 1e-9;
  const double x = c2 / (lambda * kelvin);
  if (x > 700) return 0;                           // exp overflows; the radiance is 0 in double
  const double l5 = std::pow(lambdaNm * 1e-3, 5);  // in micrometres^5: keeps the sums O(1)
  return 1.0 / (l5 * std::expm1(x));
}

// Normalised b(T) from the spectrum; for x -> infinity at every wavelength
// (T -> 0) the spectrum vanishes, and the caller substitutes a limit.
bool spectrumColour(double kelvin, bool rayleighJeans, RGB* out) {
  double X = 0, Y = 0, Z = 0;
  for (int i = 0; i < 471; ++i) {
    const double lambdaNm = 360 + i;
    // Rayleigh-Jeans limit T -> infinity: B ~ T / lambda^4.
    const double B = rayleighJeans ? 1.0 / std::pow(lambdaNm * 1e-3, 4) : planckRelative(lambdaNm, kelvin);
    X += B * kCmf[i][0];
    Y += B * kCmf[i][1];
    Z += B * kCmf[i][2];
  }
  RGB c;
  for (int k = 0; k < 3; ++k) c[k] = std::max(0.0, kXyzToRgb[k][0] * X + kXyzToRgb[k][1] * Y + kXyzToRgb[k][2] * Z);
  const double lum = c.luminance();
  if (!(lum > 0) || !std::isfinite(lum)) return false;
  *out = c * (1.0 / lum);
  return true;
}

double physicalScale(double kelvin) {
  const double r = kelvin / 6500.0;
  return (r * r) * (r * r);
}

}  // namespace

RGB blackbodyExact(double kelvin, bool physical) {
  if (!(kelvin > 0)) return RGB(0.0);
  RGB c;
  if (!spectrumColour(kelvin, false, &c)) {
    // Too cold for double precision at every wavelength: the colour's limit
    // is that of the longest wavelength, which the spectrum at 30 K already
    // is to within double precision of the others.
    spectrumColour(30.0, false, &c);
  }
  return physical ? c * physicalScale(kelvin) : c;
}

namespace {

std::vector<RGB> logTable(double t0, double t1, int n) {
  std::vector<RGB> t(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) t[size_t(i)] = blackbodyExact(t0 * std::pow(t1 / t0, double(i) / (n - 1)), false);
  return t;
}

RGB lerpLog(const std::vector<RGB>& t, double t0, double t1, double kelvin) {
  const int n = int(t.size());
  const double u = std::log(kelvin / t0) / std::log(t1 / t0) * (n - 1);
  const int i = std::min(n - 2, std::max(0, int(u)));
  const double f = std::min(1.0, std::max(0.0, u - i));
  return t[size_t(i)] * (1 - f) + t[size_t(i + 1)] * f;
}

// The largest component of the interpolant of t over [a, b] (within [t0, t1]).
double tableMax(const std::vector<RGB>& t, double t0, double t1, double a, double b) {
  if (!(a <= b)) return 0;
  const int n = int(t.size());
  double m = std::max(lerpLog(t, t0, t1, a).maxComponent(), lerpLog(t, t0, t1, b).maxComponent());
  const double k = (n - 1) / std::log(t1 / t0);
  const int i0 = int(std::ceil(std::log(a / t0) * k)), i1 = int(std::floor(std::log(b / t0) * k));
  for (int i = std::max(0, i0); i <= std::min(n - 1, i1); ++i) m = std::max(m, t[size_t(i)].maxComponent());
  return m;
}

}  // namespace

const Blackbody& Blackbody::instance() {
  static const Blackbody b;
  return b;
}

Blackbody::Blackbody() {
  table_.resize(kTableSize);
  for (int i = 0; i < kTableSize; ++i) {
    const double T = kTableMin * std::pow(kTableMax / kTableMin, double(i) / (kTableSize - 1));
    table_[i] = blackbodyExact(T, false);
  }
  below_ = blackbodyExact(kLowMin, false);
  spectrumColour(1.0, true, &aboveInf_);
  low_ = logTable(kLowMin, kTableMin, kLowSize);
  high_ = logTable(kTableMax, kHighMax, kHighSize);
}

double Blackbody::tableCoord(double kelvin) const {
  return std::log(kelvin / kTableMin) / std::log(kTableMax / kTableMin) * (kTableSize - 1);
}

RGB Blackbody::eval(double kelvin, bool physical) const {
  if (!(kelvin > 0)) return RGB(0.0);
  RGB c;
  if (kelvin < kTableMin) {
    c = kelvin <= kLowMin ? below_ : lerpLog(low_, kLowMin, kTableMin, kelvin);
  } else if (kelvin > kTableMax) {
    c = kelvin >= kHighMax ? aboveInf_ : lerpLog(high_, kTableMax, kHighMax, kelvin);
  } else {
    const double u = tableCoord(kelvin);
    const int i = std::min(kTableSize - 2, std::max(0, int(u)));
    const double f = u - i;
    c = table_[i] * (1 - f) + table_[i + 1] * f;
  }
  return physical ? c * physicalScale(kelvin) : c;
}

double Blackbody::maxComponentBound(double lo, double hi, bool physical) const {
  if (!(hi > 0)) return 0;
  lo = std::max(lo, 0.0);
  double m = 0;
  // Below the table: colours between the T -> 0 limit and the table's first entry.
  // Outside the main table: the low / high table's entries over the range
  // (and the interpolant at its ends), and the limits beyond them.
  if (lo < kTableMin) {
    if (lo <= kLowMin) m = std::max(m, below_.maxComponent());
    m = std::max(m, tableMax(low_, kLowMin, kTableMin, std::max(lo, kLowMin), std::min(hi, kTableMin)));
  }
  if (hi > kTableMax) {
    if (hi >= kHighMax) m = std::max(m, aboveInf_.maxComponent());
    m = std::max(m, tableMax(high_, kTableMax, kHighMax, std::max(lo, kTableMax), std::min(hi, kHighMax)));
  }
  const double a = std::max(lo, kTableMin), b = std::min(hi, kTableMax);
  if (a <= b) {
    m = std::max({m, eval(a, false).maxComponent(), eval(b, false).maxComponent()});
    const int i0 = int(std::ceil(tableCoord(a))), i1 = int(std::floor(tableCoord(b)));
    for (int i = std::max(0, i0); i <= std::min(kTableSize - 1, i1); ++i) m = std::max(m, table_[i].maxComponent());
  }
  return physical ? m * physicalScale(hi) : m;
}

}  // namespace murk
