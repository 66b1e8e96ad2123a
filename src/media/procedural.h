// A deterministic procedural cloud: fBm value noise shaped by an ellipsoid
// that falls smoothly to zero, so the grid has a sparse, soft boundary.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace murk {

struct CloudParams {
  int resolution = 160;          // voxels along x and z; y is 0.7 of it
  double voxelSize = 2.0 / 160;  // world units: the cloud is about 2 wide
  uint64_t seed = 1;
  int octaves = 5;
};

// Dense densities (x fastest), values in [0, 1]; zero outside the envelope.
std::vector<float> makeCloudDensity(const CloudParams& p, int* nx, int* ny, int* nz);

// Writes the cloud as a sparse VDB float grid named "density", centred on
// the origin. Returns the number of active voxels.
uint64_t writeCloudVdb(const std::string& path, const CloudParams& p);

}  // namespace murk
