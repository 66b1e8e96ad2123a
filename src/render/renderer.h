// The camera pass: tiles over TBB, one RNG stream per (pixel, sample), box
// filter. The image depends on the scene and seed only, not on threads.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <atomic>
#include <functional>

#include "core/error.h"
#include "image/image.h"

namespace murk {

struct Scene;
class Integrator;

struct RenderOptions {
  int threads = 0;        // 0 = all cores
  bool progress = false;  // progress bar on stderr
  // Polled per pixel; when it becomes true the render stops and throws
  // murk::Interrupted (Ctrl-C from Python, a farm's kill request).
  const std::atomic<bool>* cancel = nullptr;
  // Also produce the passes (docs/pipeline.md) and the depth as image layers.
  bool passes = false;
  // Render only pixels x in [crop[0], crop[2]), y in [crop[1], crop[3]); the
  // rest stays 0. Pixels do not depend on the crop, so tiles rendered
  // apart (on a cluster) assemble into exactly the full image.
  int crop[4] = {0, 0, -1, -1};
  // Called from the worker thread that finished the pixels [x0, x1) x
  // [y0, y1) of the image being rendered (a tile; with adaptive sampling a
  // tile is reported after each round). It must be quick (a live display
  // copies the pixels and returns); it may read only that rectangle.
  std::function<void(const Image& img, int x0, int y0, int x1, int y1)> onTile;
  // Progressive renders (render.progressive, render.time_limit): after a
  // pass, when checkpointSeconds have passed since the last call, checkpoint
  // gets the running image (the mean of `passes` passes) to write out.
  double checkpointSeconds = 0;
  std::function<void(const Image& image, int passes, double wallSeconds)> checkpoint;
  // Continue from `resume`, the image of the first resumePasses passes of
  // the same scene (a checkpoint or a finished render): the result is the
  // image of an uninterrupted render. Not with passes (layers) or adaptive.
  const Image* resume = nullptr;
  int resumePasses = 0;
};

struct Interrupted : Error {
  Interrupted() : Error("render interrupted") {}
};

struct RenderStats {
  double renderSeconds = 0, preprocessSeconds = 0, loadSeconds = 0;
  uint64_t samples = 0, rays = 0, cameraPaths = 0, scatterEvents = 0;
  uint64_t trackingSteps = 0, flights = 0, nanSamples = 0;
  uint64_t marchRays = 0, marchSteps = 0, marchMaxSteps = 0, marchRejected = 0;
  uint64_t lookups = 0, lookupPhotons = 0, cacheLookups = 0;
  uint64_t maxPixelSamples = 0;  // adaptive sampling: the most any pixel took
  int passes = 1;           // progressive passes completed (render.progressive, render.time_limit)
  int passesDiscarded = 0;  // a later pass cut off by render.time_limit (its work is not in the image)
  double wallSeconds = 0;   // load + preprocess + camera passes
  double timeLimit = 0;     // render.time_limit, 0 = none
  size_t peakRssBytes = 0;
  int threads = 1;
};

struct RenderResult {
  Image image;
  RenderStats stats;
  std::map<std::string, std::string> settings;    // effective settings
  std::map<std::string, std::string> integratorStats;
};

RenderResult render(const Scene& scene, Integrator& integrator, const RenderOptions& opt);

size_t peakRssBytes();

}  // namespace murk
