// Blackbody colours for volume emission (scene format 1.1, "emission" with
// "blackbody"): Planck's law integrated against the CIE 1931 2-degree
// observer over 360-830 nm, XYZ -> linear Rec.709 (sRGB primaries, D65
// white, no chromatic adaptation), negatives set to 0, luminance
// 0.2126 R + 0.7152 G + 0.0722 B scaled to 1; `physical` multiplies by
// (T / 6500)^4 (Stefan-Boltzmann relative to 6500 K). T <= 0 emits nothing.
#pragma once

#include <vector>

#include "core/math.h"

namespace murk {

// b(T) computed from the spectrum (471 wavelengths): the reference the table
// is checked against; slow, use Blackbody::eval for rendering.
RGB blackbodyExact(double kelvin, bool physical = false);

// b(T) tabulated over log T (linear interpolation): the main table over
// [kTableMin, kTableMax], finer ones below (down to kLowMin, under which the
// colour is its T -> 0 limit to double precision) and above (up to
// kHighMax, over which it is the Rayleigh-Jeans limit to ~2e-5); each
// within 1e-4 of blackbodyExact. (Outside the main table eval computed the
// spectrum per call: a temperature grid left in 0..1 made a medium's
// construction take 85 s of CPU, fuzzing in session 9.)
// Thread-safe after construction; one shared instance.
class Blackbody {
 public:
  static const Blackbody& instance();
  RGB eval(double kelvin, bool physical) const;
  // An upper bound of max(r, g, b) of eval(T) over T in [lo, hi] (for
  // majorant cells). Exact for the interpolant inside the table.
  double maxComponentBound(double lo, double hi, bool physical) const;

  static constexpr double kTableMin = 100, kTableMax = 100000;
  static constexpr int kTableSize = 2048;
  static constexpr double kLowMin = 30, kHighMax = 1e9;
  static constexpr int kLowSize = 256, kHighSize = 1024;

 private:
  Blackbody();
  double tableCoord(double kelvin) const;  // continuous index
  std::vector<RGB> table_;                 // normalised colours (not physical)
  std::vector<RGB> low_, high_;            // over [kLowMin, kTableMin] and [kTableMax, kHighMax]
  RGB below_, aboveInf_;                   // limit T -> 0 (the colour at kLowMin); limit T -> infinity
};

}  // namespace murk
