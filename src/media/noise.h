// Value noise for the procedural grids (the cloud and the fireball): a
// hashed lattice in [0, 1) interpolated with the quintic fade, so results
// are the same on every machine and for any seed.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/rng.h"

namespace murk::noise {

inline double lattice(int x, int y, int z, uint64_t seed) {
  const uint64_t h = hashValues(seed, uint64_t(uint32_t(x)), uint64_t(uint32_t(y)), uint64_t(uint32_t(z)));
  return double(h >> 11) * 0x1.0p-53;
}

// 6t^5 - 15t^4 + 10t^3 (Perlin 2002).
inline double quintic(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }

// In [0, 1].
inline double valueNoise(double x, double y, double z, uint64_t seed) {
  const int ix = int(std::floor(x)), iy = int(std::floor(y)), iz = int(std::floor(z));
  const double fx = quintic(x - ix), fy = quintic(y - iy), fz = quintic(z - iz);
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz);
    v += w * lattice(ix + dx, iy + dy, iz + dz, seed);
  }
  return v;
}

}  // namespace murk::noise
