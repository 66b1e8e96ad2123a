#include "photons/progressive.h"

#include <algorithm>
#include <cmath>

#include "core/rng.h"

namespace murk {

double progressiveRadiusRatio(int pass, double alpha) {
  double ratio = 1;
  for (int j = 1; j <= pass; ++j) ratio *= (j + alpha) / (j + 1.0);
  return ratio;
}

uint64_t progressivePassSeed(uint64_t seed, int pass) {
  return pass == 0 ? seed : hashValues(seed, 0x7070617373ULL, uint64_t(pass));  // "ppass"
}

int progressiveTimeStrata(int pass, int spp) {
  if (pass <= 0) return 1;
  constexpr int kMaxStrata = 256;  // memory: one view cache per stratum
  const int n = std::max(1, spp);
  const double m = pass + 1 <= n ? pass + 1.0 : std::round(n * std::pow((pass + 1.0) / n, 2.0 / 9.0));
  return int(std::min<double>(m, kMaxStrata));
}

}  // namespace murk
