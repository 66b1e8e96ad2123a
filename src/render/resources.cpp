#include "render/resources.h"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "integrators/integrator.h"
#include "photons/photon_map.h"
#include "world/scene.h"

namespace murk {

double physicalMemoryBytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGESIZE);
  return pages > 0 && size > 0 ? double(pages) * double(size) : 0.0;
}

MemoryEstimate estimateMemory(const Scene& scene, const std::map<std::string, std::string>& settings, bool passes) {
  MemoryEstimate e;
  const double pixels = double(scene.desc.camera.width) * double(scene.desc.camera.height);
  // RGB + alpha floats, layers if asked; adaptive sampling keeps 24 bytes a
  // pixel between rounds; writing the file makes one interleaved copy.
  const int channels = 4 + (passes ? 3 * kPassCount + 1 : 0);
  e.image = pixels * (2.0 * 4 * channels + (scene.desc.render.adaptive ? 24 : 0));
  // Each stored photon: the traced record, the map's sorted copy while it is
  // built, and about 8 bytes of cell index and cache.
  double photons = 0;
  for (const auto& [key, value] : settings)
    if (key.rfind("photons.", 0) == 0 && key.find('.', 8) == std::string::npos)
      photons += std::strtod(value.c_str(), nullptr);
  e.photons = photons * (2.0 * sizeof(Photon) + 8);
  // Progressive passes keep the first pass's maps (their radii r_1) beside
  // each later pass's own.
  const RenderDesc& rd = scene.desc.render;
  if (rd.integrator == "photon" && (rd.progressivePasses > 1 || rd.timeLimit)) e.photons *= 2;
  e.media = double(scene.media.memoryBytes());
  e.surfaces = scene.geometry ? double(scene.geometry->triangleCount()) * 160.0 : 0.0;
  char dims[64];
  std::snprintf(dims, sizeof dims, "%dx%d", scene.desc.camera.width, scene.desc.camera.height);
  e.text = strCat("image ", dims, " x ", channels, " channels ", formatBytes(e.image));
  if (photons > 0) e.text += strCat(", photon maps ", int64_t(photons), " photons ", formatBytes(e.photons));
  if (e.media > 0) e.text += ", media " + formatBytes(e.media);
  if (e.surfaces > 0) e.text += ", surfaces " + formatBytes(e.surfaces);
  return e;
}

void checkMemory(const Scene& scene, const std::map<std::string, std::string>& settings, bool passes) {
  const MemoryEstimate e = estimateMemory(scene, settings, passes);
  const std::optional<double>& set = scene.desc.render.memoryLimit;
  const double physical = physicalMemoryBytes();
  const double limit = set ? *set : kDefaultMemoryFraction * physical;
  if (!(limit > 0) || e.total() <= limit) return;
  const std::string which =
      set ? "render.memory_limit (or --memory-limit) " + formatBytes(limit)
          : strCat("the default limit ", formatBytes(limit), " (", int(kDefaultMemoryFraction * 100), "% of ",
                   formatBytes(physical), " physical memory; raise it with render.memory_limit or --memory-limit)");
  fail(scene.desc.sourceName, ": render.memory_limit: the render needs about ", formatBytes(e.total()), " (", e.text,
       "), more than ", which);
}

}  // namespace murk
