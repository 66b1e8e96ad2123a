// The density-estimation kernel of every photon estimate and cache: one rule,
// written once (issue 12, item 6).
//
// A gather at x either takes the k nearest photons within maxRadius (the
// first pass, Jensen 1996) or every photon within a fixed radius r_i(x)
// (progressive passes after the first, Knaus & Zwicker 2011). The estimate is
// the sum of the gathered flux divided by the kernel's measure: the ball
// 4/3 pi r^3 (times the fraction of it that scatters, for volume maps;
// Jensen & Christensen 1998, eq. 10) or the disc pi r^2 (surface maps).
//
// With k-NN the k-th photon sits on the kernel's boundary, and k / measure
// overestimates the density by k / (k - 1): the boundary factor (k - 1) / k
// scales it out. With fewer than k photons inside maxRadius the kernel is
// the whole ball of radius maxRadius and no factor applies; neither does it
// for a fixed radius.
#pragma once

#include <cmath>
#include <cstddef>

#include "core/math.h"

namespace murk {

struct PhotonKernel {
  // k-NN kernel radius^2: the k-th photon's distance^2 when k were found
  // (dist2Last), else maxRadius^2.
  static double knnRadius2(size_t found, int k, double dist2Last, double maxRadius) {
    return int(found) >= k ? dist2Last : maxRadius * maxRadius;
  }
  // (k - 1) / k when the k-th photon set the radius (found >= k, k > 1, not
  // fixedRadius), else 1.
  static double boundaryFactor(size_t found, int k, bool fixedRadius = false) {
    if (fixedRadius) return 1.0;
    return int(found) >= k && k > 1 ? double(k - 1) / double(k) : 1.0;
  }
  // numerator / (4/3 pi r^3 frac): frac is the scattering part of the ball.
  static double ball(double numerator, double r2, double frac = 1.0) {
    return numerator / (4.0 / 3.0 * kPi * r2 * std::sqrt(r2) * frac);
  }
  // numerator / (pi r^2).
  static double disc(double numerator, double r2) { return numerator / (kPi * r2); }
};

}  // namespace murk
