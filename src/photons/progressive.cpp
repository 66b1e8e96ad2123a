#include "photons/progressive.h"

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

}  // namespace murk
