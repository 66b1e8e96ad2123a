#include "media/blackbody.h"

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
  below_ = blackbodyExact(30.0, false);
  spectrumColour(1.0, true, &aboveInf_);
}

double Blackbody::tableCoord(double kelvin) const {
  return std::log(kelvin / kTableMin) / std::log(kTableMax / kTableMin) * (kTableSize - 1);
}

RGB Blackbody::eval(double kelvin, bool physical) const {
  if (!(kelvin > 0)) return RGB(0.0);
  RGB c;
  if (kelvin < kTableMin || kelvin > kTableMax) {
    c = blackbodyExact(kelvin, false);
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
  if (lo < kTableMin) m = std::max({m, below_.maxComponent(), table_[0].maxComponent()});
  // Above: between the last entry and the Rayleigh-Jeans limit (each
  // component is monotone there).
  if (hi > kTableMax) m = std::max({m, table_.back().maxComponent(), aboveInf_.maxComponent()});
  const double a = std::max(lo, kTableMin), b = std::min(hi, kTableMax);
  if (a <= b) {
    m = std::max({m, eval(a, false).maxComponent(), eval(b, false).maxComponent()});
    const int i0 = int(std::ceil(tableCoord(a))), i1 = int(std::floor(tableCoord(b)));
    for (int i = std::max(0, i0); i <= std::min(kTableSize - 1, i1); ++i) m = std::max(m, table_[i].maxComponent());
  }
  return physical ? m * physicalScale(hi) : m;
}

}  // namespace murk
