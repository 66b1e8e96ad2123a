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

TimeInterval progressiveShutter(int pass, double open, double close) {
  constexpr int kMaxLevel = 20;  // 2^20 strata; later passes cycle through them again
  const uint64_t q = uint64_t(pass < 0 ? 0 : pass) + 1;
  int level = 0;
  while (level < kMaxLevel && (q >> (level + 1)) != 0) ++level;
  const uint64_t n = uint64_t(1) << level, m = (q - n) % n;
  uint64_t stratum = 0;
  for (int b = 0; b < level; ++b) stratum |= ((m >> b) & 1) << (level - 1 - b);
  const double w = (close - open) / double(n);
  // The last stratum ends exactly at close.
  return {open + w * double(stratum), stratum + 1 == n ? close : open + w * double(stratum + 1)};
}

}  // namespace murk
