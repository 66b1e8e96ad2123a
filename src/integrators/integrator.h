// What every integrator provides to the render loop.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "core/lowdiscrepancy.h"
#include "core/math.h"
#include "core/rng.h"
#include "media/media.h"

namespace murk {

struct Scene;

// Per-thread state handed to Li; counters are summed after the render.
struct ThreadState {
  std::unique_ptr<MediaContext> media;
  uint64_t rays = 0;           // surface intersection + occlusion queries
  uint64_t cameraPaths = 0;
  uint64_t scatterEvents = 0;  // real collisions in media
  uint64_t nanSamples = 0;
  // Photon integrator: ray-marcher steps and photon lookups.
  uint64_t marchRays = 0, marchSteps = 0, marchMaxSteps = 0, marchRejected = 0;
  uint64_t lookups = 0, lookupPhotons = 0, cacheLookups = 0;
  uint64_t pixelSamples = 0, maxPixelSamples = 0;  // camera samples taken (the render loop's)
};

// The split of radiance into passes (docs/pipeline.md). Every contribution
// goes to exactly one pass, so the passes add up to the beauty.
enum Pass {
  kPassEmission = 0,    // lights and sky seen directly or through specular surfaces
  kPassVolumeDirect,    // single scattering at the first non-specular event (a medium)
  kPassVolumeIndirect,  // multiple scattering after a first event in a medium
  kPassSurfaceDirect,   // direct light on the first diffuse surface
  kPassSurfaceIndirect, // indirect light on the first diffuse surface
  kPassCaustics,        // light reaching the first event through specular surfaces
  kPassCount
};
const char* passName(int pass);

struct RadianceSample {
  RGB L;                 // beauty: the sum of the passes
  RGB pass[kPassCount];
  double alpha = 0;      // 1 on a surface hit, else 1 - transmittance
  double depth = -1;     // distance to the first interaction (expected in media), < 0: none
  void add(int p, const RGB& v) { pass[p] += v; L += v; }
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
  virtual std::map<std::string, std::string> statistics() const { return {}; }
};

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene);

}  // namespace murk
