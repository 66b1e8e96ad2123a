// Memory needed by a render, estimated before any work starts and compared
// with render.memory_limit (--memory-limit; default a fraction of physical
// memory), so a render that cannot fit fails at once, naming the setting,
// the estimate and the limit, instead of allocating until it is killed.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>

#include "core/byte_size.h"

namespace murk {

struct Scene;

struct MemoryEstimate {
  double image = 0;     // beauty + alpha + layers, the working copy and the one written
  double photons = 0;   // photon maps while traced and built, their caches
  double media = 0;     // grids and majorants (already loaded)
  double surfaces = 0;  // triangles in murk and in Embree (already built)
  double total() const { return image + photons + media + surfaces; }
  std::string text;  // "image 640x480 x 4 channels 4.7 MiB, photon maps 300000 photons 21 MiB, ..."
};

// settings: the integrator's effectiveSettings() ("photons.<map>" budgets).
MemoryEstimate estimateMemory(const Scene& scene, const std::map<std::string, std::string>& settings, bool passes);

// Total physical memory of the machine (0 if unknown).
double physicalMemoryBytes();
// The default limit: this fraction of physical memory.
constexpr double kDefaultMemoryFraction = 0.75;

// Throws murk::Error "<file>: render.memory_limit: ..." when the estimate
// is past the limit (the scene's, else the default).
void checkMemory(const Scene& scene, const std::map<std::string, std::string>& settings, bool passes);

}  // namespace murk
