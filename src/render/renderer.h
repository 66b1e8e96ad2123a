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
#include "core/stats.h"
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

struct RenderResult {
  Image image;
  // Every statistic of the render (core/stats.h; names in docs/statistics.md):
  // the integrators' counters, the render loop's (samples, passes, timings,
  // memory) and the integrator's own (photon counts).
  Statistics stats;
  std::map<std::string, std::string> settings;  // effective settings
};

RenderResult render(const Scene& scene, Integrator& integrator, const RenderOptions& opt);

size_t peakRssBytes();

}  // namespace murk
