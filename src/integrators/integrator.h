// What every integrator provides to the render loop.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "core/lowdiscrepancy.h"
#include "core/math.h"
#include "core/rng.h"
#include "core/stats.h"
#include "media/media.h"

namespace murk {

struct Scene;

// Per-thread state handed to Li. Statistics go into `stats` by counters
// defined where they are counted (core/stats.h); the render loop merges them.
struct ThreadState {
  std::unique_ptr<MediaContext> media;
  StatAccumulator stats;
};

// Counted by every integrator (defined in integrator.cpp).
extern const StatCounter kStatRays;         // surface intersection + occlusion queries
extern const StatCounter kStatCameraPaths;  // camera rays started

// The split of radiance into passes (docs/pipeline.md). Every contribution
// goes to exactly one pass, so the passes add up to the beauty.
enum Pass {
  kPassEmission = 0,     // lights and sky seen directly or through specular surfaces
  kPassVolumeDirect,     // single scattering at the first non-specular event (a medium)
  kPassVolumeIndirect,   // multiple scattering after a first event in a medium
  kPassSurfaceDirect,    // direct light on the first diffuse surface
  kPassSurfaceIndirect,  // indirect light on the first diffuse surface
  kPassCaustics,         // light reaching the first event through specular surfaces
  kPassCount
};
const char* passName(int pass);

struct RadianceSample {
  RGB L;  // beauty: the sum of the passes
  RGB pass[kPassCount];
  double alpha = 0;   // 1 on a surface hit, else 1 - transmittance
  double depth = -1;  // distance to the first interaction (expected in media), < 0: none
  void add(int p, const RGB& v) {
    pass[p] += v;
    L += v;
  }
};

// The 2D samples of one camera path's first events (light and direction
// samples, in the order the integrator asks): sets 1.. of the pixel's padded
// Sobol points, stratified across its samples; past kSets, the path's RNG.
class PathSamples {
 public:
  static constexpr uint32_t kSets = 9;  // set 0 is the position in the pixel
  PathSamples(const PixelSample& px, RNG& rng) : px_(px), rng_(rng) {}
  void get2D(double* u0, double* u1) {
    if (next_ < kSets) {
      px_.get2D(next_++, u0, u1);
    } else {
      *u0 = rng_.uniform();
      *u1 = rng_.uniform();
    }
  }

 private:
  const PixelSample& px_;
  RNG& rng_;
  uint32_t next_ = 1;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual std::string name() const = 0;
  // Work before the camera pass (photon maps); threads as for the render.
  virtual void preprocess(int threads, bool progress) {}
  // Progressive rendering (render.progressive, render.time_limit): before
  // camera pass `pass` >= 1 the render loop calls this (pass 0 follows
  // preprocess). The photon integrator traces fresh photons and shrinks
  // its radii (photons/progressive.h); others need nothing.
  virtual void beginPass(int pass, int threads) {}
  virtual RadianceSample Li(const Ray& cameraRay, PathSamples& samples, RNG& rng, ThreadState& ts) const = 0;
  // Settings the integrator actually used, for the summary and EXR header.
  virtual std::map<std::string, std::string> effectiveSettings() const { return {}; }
  // Its own statistics known once per render (photon counts, map memory),
  // added to the render's registry (core/stats.h).
  virtual void statistics(Statistics& out) const {}
};

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene);

}  // namespace murk
