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

// b(T) tabulated over log T (linear interpolation), exact outside the table.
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

 private:
  Blackbody();
  double tableCoord(double kelvin) const;  // continuous index
  std::vector<RGB> table_;                 // normalised colours (not physical)
  RGB below_, aboveInf_;                   // colour at the table's low end; limit T -> infinity
};

}  // namespace murk
