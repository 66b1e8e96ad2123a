#include "media/procedural.h"

#include <cmath>

#include "core/math.h"
#include "core/rng.h"
#include "media/vdb_medium.h"

namespace murk {

namespace {

double lattice(int x, int y, int z, uint64_t seed) {
  const uint64_t h = hashValues(seed, uint64_t(uint32_t(x)), uint64_t(uint32_t(y)), uint64_t(uint32_t(z)));
  return double(h >> 11) * 0x1.0p-53;
}

double smooth(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }

double valueNoise(double x, double y, double z, uint64_t seed) {
  const int ix = int(std::floor(x)), iy = int(std::floor(y)), iz = int(std::floor(z));
  const double fx = smooth(x - ix), fy = smooth(y - iy), fz = smooth(z - iz);
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz);
    v += w * lattice(ix + dx, iy + dy, iz + dz, seed);
  }
  return v;  // in [0, 1]
}

}  // namespace

std::vector<float> makeCloudDensity(const CloudParams& p, int* nx, int* ny, int* nz) {
  *nx = p.resolution;
  *ny = std::max(1, int(std::lround(p.resolution * 0.7)));
  *nz = p.resolution;
  std::vector<float> d(size_t(*nx) * *ny * *nz, 0.0f);
  for (int z = 0; z < *nz; ++z)
    for (int y = 0; y < *ny; ++y)
      for (int x = 0; x < *nx; ++x) {
        // Normalised coordinates in [-1, 1] over the box.
        const double u = (x + 0.5) / *nx * 2 - 1, v = (y + 0.5) / *ny * 2 - 1, w = (z + 0.5) / *nz * 2 - 1;
        // Flattened base: clouds are broader below than above.
        const double r = std::sqrt(u * u + w * w + sqr(v * (v < 0 ? 1.3 : 1.0)));
        double fbm = 0, amp = 0.5, freq = 3.0, norm = 0;
        for (int o = 0; o < p.octaves; ++o) {
          fbm += amp * valueNoise(u * freq + 17.3 * o, v * freq, w * freq, p.seed + o);
          norm += amp;
          amp *= 0.5;
          freq *= 2.03;
        }
        fbm /= norm;  // ~[0, 1], mean 0.5
        // Envelope minus noise erosion, mapped smoothly to [0, 1].
        const double shape = 1.0 - r * 1.05 - (fbm - 0.5) * 0.9;
        const double t = clamp(shape / 0.35, 0.0, 1.0);
        d[(size_t(z) * *ny + y) * *nx + x] = float(t * t * (3 - 2 * t));
      }
  return d;
}

uint64_t writeCloudVdb(const std::string& path, const CloudParams& p) {
  int nx, ny, nz;
  const std::vector<float> d = makeCloudDensity(p, &nx, &ny, &nz);
  uint64_t active = 0;
  for (float v : d) active += v != 0.0f;
  const Vec3 origin(-0.5 * (nx - 1) * p.voxelSize, -0.5 * (ny - 1) * p.voxelSize, -0.5 * (nz - 1) * p.voxelSize);
  writeDenseAsVdb(path, "density", d.data(), nx, ny, nz, p.voxelSize, origin);
  return active;
}

}  // namespace murk
