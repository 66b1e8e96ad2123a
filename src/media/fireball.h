// A deterministic procedural fireball (scene format 1.1 test data, like the
// cloud): one VDB file with the grids a pyro cache holds, "density" (smoke),
// "temperature" (normalised, 0..1), "flame" (0..1) and "vel" (vec3,
// world units per second: rising and expanding).
#pragma once

#include <cstdint>
#include <string>

namespace murk {

struct FireballParams {
  int resolution = 96;          // voxels per axis
  double voxelSize = 2.0 / 96;  // the fireball is about 2 wide, centred on the origin
  uint64_t seed = 3;
  int octaves = 4;
};

// Returns the number of active density voxels.
uint64_t writeFireballVdb(const std::string& path, const FireballParams& p);

}  // namespace murk
