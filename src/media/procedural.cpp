#include "media/procedural.h"

#include <cmath>

#include "core/math.h"
#include "core/rng.h"
#include "media/noise.h"
#include "media/vdb_medium.h"

namespace murk {

namespace {

using noise::valueNoise;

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
