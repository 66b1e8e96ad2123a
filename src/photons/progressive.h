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

namespace murk {

// r_{pass+1}^d / r_1^d for the 0-based pass index (1 for pass 0): the
// product over j = 1 .. pass of (j + alpha) / (j + 1).
double progressiveRadiusRatio(int pass, double alpha);

// Seed of pass `pass`'s photons: the scene's seed for pass 0 (so one pass
// is the non-progressive render), a hash of (seed, pass) after.
uint64_t progressivePassSeed(uint64_t seed, int pass);

// Motion blur: the number m_i of time strata of pass `pass` (0-based). A
// map averages the in-scattered field over its photons' times while a camera
// ray sees its own time, a bias that no radius removes; so a pass after the
// first splits the shutter into m_i equal strata, each with its own photons
// (1/m_i of the budget), and every camera sample gathers from the stratum
// of its own time. Each pass then weighs the shutter uniformly (the camera's
// times are uniform), and its time-averaging bias falls as 1/m_i. m_i is
// i = pass + 1 while the pass's samples per pixel can visit every stratum
// (m_i <= spp: the variance stays that of one map of the whole budget);
// beyond, a pixel sees spp of the m_i strata and the pass's variance grows
// as m_i / spp, so m_i = spp (i / spp)^(2/9): the time bias then falls as
// the kernel's, r_i^2 ~ i^(-2/9) at alpha = 2/3, and the variance of the
// mean as P^(-4/9) (bias^2 and variance balanced: m ~ P^(alpha / 3)). At
// most 256 strata (memory: a view cache each), where the time bias stops
// at 1/256 of one map's. The first pass keeps one stratum (its k-NN radius
// would grow as m^(1/3)).
int progressiveTimeStrata(int pass, int spp);

}  // namespace murk
