// Limits on what murk accepts, in one place, so that every number that
// reaches geometry, the camera, Embree, the majorants or an allocation is
// known to be renderable (docs/status.md lists them). Values past these are
// refused when the scene is read, naming the file and JSON path.
#pragma once

#include <cstdint>

namespace murk::limits {

// World coordinates, edge lengths and radii. Embree asserts on ray origins
// or directions above 1.844e18 (its FLT_LARGE); surfaces are stored in float,
// and products (areas, squared distances) must stay far from overflow.
constexpr double kMaxCoordinate = 1e12;
// A radiance, intensity or irradiance component; the emitted power of a quad
// light (radiance x area x pi) below kMaxPower, so that photon powers and
// pixel values, stored in float (max 3.4e38), never overflow.
constexpr double kMaxRadiance = 1e20;
constexpr double kMaxPower = 1e30;
// Extinction coefficients (sigma_a, sigma_s, times density_scale), per world
// unit; the optical depth across a medium's bounding box (majorant x
// diagonal) is bounded so free-flight sampling takes bounded steps.
constexpr double kMaxSigma = 1e12;
// Format 1.1: shutter times (seconds), blackbody temperature scale/offset
// (kelvin), and motion blur's displacement over the shutter in voxels (the
// majorant grid is dilated by it, so its cost grows with its cube).
constexpr double kMaxShutterSeconds = 1e6;
constexpr double kMaxTemperature = 1e9;
constexpr double kMaxDisplacementVoxels = 4096;
// Emitting voxels in one medium's next-event sampler (~20 bytes each).
constexpr uint64_t kMaxEmissiveVoxels = uint64_t(1) << 28;
// Majorant cells (8^3 voxels) after widening by the displacement over the
// shutter, estimated as min(box, active cells x (2 d + 1)^3).
constexpr double kMaxDilatedMajorantCells = double(uint64_t(1) << 25);
// Leaf nodes (8^3 majorant cells, ~2 KB each) along the faces of a grid's
// active tiles' cell boxes: ~2 GB; a 4096^3 tile needs 12,481 (~27 MB).
constexpr double kMaxMajorantTileLeaves = double(uint64_t(1) << 20);
constexpr double kMaxOpticalDepth = 1e7;
// Index coordinates of a grid's active voxels and tiles (density, emission):
// the majorant's box (min - 1, max + 1, widened by the displacement) and the
// emissive sampler's box extents (max - min + 1) are int arithmetic, which
// overflowed at a voxel near INT_MIN (fuzzing, session 10); 2^28 leaves them
// a factor of 8 of headroom and is 2.7e5 km at 1 mm voxels.
constexpr int kMaxIndexCoordinate = 1 << 28;
// Ray-march steps across a medium's bounding box diagonal.
constexpr double kMaxMarchSteps = 1e6;

// Counts.
constexpr int64_t kMaxResolution = 65536;         // each of width, height
constexpr int64_t kMaxPixels = int64_t(1) << 30;  // width x height
constexpr int64_t kMaxSpp = int64_t(1) << 20;     // spp and adaptive.max_spp
constexpr int64_t kMaxDepth = 100000;
constexpr int64_t kMaxGatherK = 100000;
constexpr int64_t kMaxFinalGatherRays = 4096;
constexpr int64_t kMaxShadowRays = 1024;
constexpr int64_t kMaxLights = 10000;
constexpr int64_t kMaxShapes = 1000000;
constexpr int64_t kMaxMaterials = 100000;
// Photons stored per map (the memory estimate usually refuses far fewer).
constexpr int64_t kMaxPhotons = 100000000000;  // 1e11
constexpr int kMaxThreads = 4096;

// JSON nesting depth (scenes need about 5).
constexpr int kMaxJsonDepth = 256;

}  // namespace murk::limits
