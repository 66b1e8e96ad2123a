// Progressive photon mapping, the probabilistic formulation of Knaus &
// Zwicker 2011 ("Progressive photon mapping: a probabilistic approach"):
// pass i (1-based) is an independent photon-mapping render with fresh
// photons and kernel radius r_i; the image is the mean of the passes. With
//   r_{i+1}^2 = r_i^2 (i + alpha) / (i + 1)   (surface, 2-D kernels; KZ eq. 15)
//   r_{i+1}^3 = r_i^3 (i + alpha) / (i + 1)   (volume, 3-D kernels; KZ sec. 4.3)
// and alpha in (0, 1), the variance of the mean and its bias both vanish:
// r_i^d falls as i^(alpha - 1), the mean's variance as i^(-alpha) and its
// bias as i^((alpha - 1) 2/d).
#pragma once

#include <cstdint>

#include "core/math.h"

namespace murk {

// r_{pass+1}^d / r_1^d for the 0-based pass index (1 for pass 0): the
// product over j = 1 .. pass of (j + alpha) / (j + 1).
double progressiveRadiusRatio(int pass, double alpha);

// Seed of pass `pass`'s photons: the scene's seed for pass 0 (so one pass
// is the non-progressive render), a hash of (seed, pass) after.
uint64_t progressivePassSeed(uint64_t seed, int pass);

// Motion blur (format 1.1 camera.shutter) under progressive passes. A
// pass's maps hold photons from its time interval, and a camera ray at time
// t gathers their average over it: where the medium moves, the ray's
// transmittance at t and the in-scattered light are correlated over the
// interval, a bias that grows with its width w (as w^2 where the field is
// smooth, as w at a moving face). So pass p and its camera rays share one
// interval: level L = floor(log2(p + 1)) cuts the shutter into 2^L strata
// and its 2^L passes visit each once, stratum = the L-bit reversal of
// p + 1 - 2^L (van der Corput order: a level cut short still spreads over
// the shutter). Time stays uniform over the shutter, pass 0 keeps the whole
// shutter (one pass is the non-progressive render), and after P = 2^L - 1
// passes the bias is at most 2 / P (w^2) or L / P (w) of one whole-shutter
// pass's (tests/test_motion_blur_photon.cpp: a slab moving along the view,
// -28% at 1 pass, -10% at 15, -24% at 15 with the whole shutter).
TimeInterval progressiveShutter(int pass, double open, double close);

}  // namespace murk
