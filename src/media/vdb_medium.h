// Heterogeneous medium from an OpenVDB scalar grid. OpenVDB headers stay in
// the .cpp; this header is safe to include anywhere.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "media/medium.h"
#include "scene/scene_desc.h"

namespace murk {

PhaseFunction makePhase(const PhaseDesc& d);

// Loads desc.file / desc.grid (float, double or half-on-disk), validates it
// (background 0, densities finite and >= 0; errors name file, grid, voxel),
// and builds the sparse majorant. `displayName` is how the file is named in
// messages (the path as written in the scene).
// Format 1.1: also the emission, temperature and velocity grids the desc
// names; maxAbsTime = max(|open|, |close|) of the shutter dilates the
// majorant for motion blur. escapeSampler (render.emission_sampler
// "escape"): the emissive-voxel sampler's weights take the voxels' escape
// visibility through the medium's own extinction (else the raw emission).
std::unique_ptr<Medium> loadVdbMedium(const MediumDesc& desc, const std::string& context, double maxAbsTime = 0,
                                      bool escapeSampler = false);

struct VdbGridInfo {
  std::string name, type, gridClass;
  uint64_t activeVoxels = 0;
  int64_t indexMin[3] = {0, 0, 0}, indexMax[3] = {0, 0, 0};  // active voxel bbox
  Vec3 worldMin, worldMax;
  Vec3 voxelSize;
  bool hasRange = false;
  double minValue = 0, maxValue = 0;
  double background = 0;
  // vec3 grids (format 1.1 velocity): range of |v| over the active values.
  bool hasMagnitude = false;
  double minMagnitude = 0, maxMagnitude = 0;
  size_t memoryBytes = 0;
};
std::vector<VdbGridInfo> inspectVdbFile(const std::string& path);

// Writes a float grid built from a dense array (x fastest) with the given
// voxel size and world origin of voxel (0,0,0). Zeros stay inactive, so a
// sparse array stays sparse. Used by the cloud generator and tests.
void writeDenseAsVdb(const std::string& path, const std::string& gridName, const float* data, int nx, int ny, int nz,
                     double voxelSize, const Vec3& origin, bool saveAsHalf = false);

// A scalar grid read into a dense array over its active bounding box.
struct DenseGrid {
  int64_t indexMin[3] = {0, 0, 0};  // index of element (0, 0, 0)
  int dims[3] = {0, 0, 0};          // nx, ny, nz
  std::vector<float> values;        // x fastest
  Affine indexToWorld;
};
DenseGrid readVdbDense(const std::string& path, const std::string& grid);

void initVdb();  // openvdb::initialize(), once

// The isolated reader's entry point (tools/vdb_read, murk-vdb-read): reads
// what argv names the way murk does, in a fresh process; see vdb_medium.cpp.
int vdbReadChildMain(int argc, char** argv);

}  // namespace murk
