// The first pass of photon mapping: photons leave the lights in proportion to
// their power and are traced through media and surfaces (Jensen &
// Christensen 1998; lrt's surface maps). Each stored photon goes to one map
// by the history of its path:
//   direct          L D      first hit is a diffuse surface
//   caustic         L S+ D   only specular bounces before a diffuse hit
//   indirect        L ..(D|V).. D
//   volume          L ..(D|V).. V   (plus L V when volume_direct = photons)
//   volume_direct   L V      first interaction in a medium (kept only where
//                            needed: final gathering in explicit mode)
//   volume_caustic  L S+ V
// Each map is its own estimator: it keeps the photons of the first n_i
// emissions, where n_i is the emission at which it reached its budget, and
// its photons carry flux / n_i.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "photons/photon_map.h"

namespace murk {

struct Scene;

enum MapKind { kDirect = 0, kIndirect, kCaustic, kVolume, kVolumeCaustic, kVolumeDirect, kNumMaps };
const char* mapName(int kind);

struct PhotonTraceSettings {
  std::array<int64_t, kNumMaps> budget{};  // photons to store; 0 = do not build
  bool volumeDirectInGlobal = false;       // volume_direct = "photons"
  int maxDepth = 64;
  uint64_t seed = 0;
  int64_t maxEmitted = 0;      // stop emitting here even if a map is not full
  bool targetCaustics = true;  // shoot caustic photons at specular shapes (off: by chance, for tests)
  bool targetMedia = true;     // a pass aimed at bounded scattering media (off: by chance, for tests)
  // Motion blur: the part [from, to) of the camera's shutter (as fractions
  // of it) whose times the photon paths take, uniformly; and this trace's
  // share of a pass's photons (time strata, photons/progressive.h), by which
  // the default emission cap's floor scales, as the budgets do.
  double shutterFrom = 0, shutterTo = 1;
  double share = 1;
};

struct PhotonTraceResult {
  std::array<std::vector<Photon>, kNumMaps> photons;
  std::array<int64_t, kNumMaps> emitted{};  // n_i: emissions the map's flux is divided by
  int64_t totalEmitted = 0;                 // all passes
  int64_t mainEmitted = 0;                  // main pass (everywhere else)
  int64_t mediaEmitted = 0;                 // media pass (towards bounded scattering media)
  int64_t causticEmitted = 0;               // caustic pass (towards specular shapes)
  double seconds = 0;
};

PhotonTraceResult tracePhotons(const Scene& scene, const PhotonTraceSettings& s, int threads);

}  // namespace murk
