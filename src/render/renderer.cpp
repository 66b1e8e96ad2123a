#include "render/renderer.h"

#include <atomic>
#include <chrono>

#include <sys/resource.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/lowdiscrepancy.h"
#include "core/progress.h"
#include "integrators/integrator.h"
#include "render/scene.h"

namespace murk {

size_t peakRssBytes() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return size_t(ru.ru_maxrss) * 1024;
}

RenderResult render(const Scene& scene, Integrator& integrator, const RenderOptions& opt) {
  RenderResult res;
  const int threads = opt.threads > 0 ? opt.threads : int(tbb::info::default_concurrency());
  res.stats.threads = threads;
  res.stats.loadSeconds = scene.loadSeconds;
  tbb::task_arena arena(threads);

  const auto t0 = std::chrono::steady_clock::now();
  arena.execute([&] { integrator.preprocess(threads, opt.progress); });
  const auto t1 = std::chrono::steady_clock::now();
  res.stats.preprocessSeconds = std::chrono::duration<double>(t1 - t0).count();

  const Camera& cam = *scene.camera;
  const int W = cam.width(), H = cam.height();
  const int spp = scene.desc.render.spp;
  const uint64_t seed = scene.desc.render.seed;
  Image& img = res.image;
  img.width = W;
  img.height = H;
  img.rgb.assign(size_t(W) * H * 3, 0.0f);
  img.alpha.assign(size_t(W) * H, 0.0f);
  if (opt.passes) {
    for (int p = 0; p < kPassCount; ++p) img.layers.push_back({passName(p), 3, std::vector<float>(size_t(W) * H * 3, 0.0f)});
    img.layers.push_back({"depth", 1, std::vector<float>(size_t(W) * H, 0.0f)});
  }

  const int cx0 = std::max(0, opt.crop[0]), cy0 = std::max(0, opt.crop[1]);
  const int cx1 = opt.crop[2] < 0 ? W : std::min(W, opt.crop[2]), cy1 = opt.crop[3] < 0 ? H : std::min(H, opt.crop[3]);
  constexpr int kTile = 16;
  const int tilesX = (W + kTile - 1) / kTile, tilesY = (H + kTile - 1) / kTile;
  Progress progress(uint64_t(tilesX) * tilesY, opt.progress, "render");
  tbb::enumerable_thread_specific<ThreadState> states([&] {
    ThreadState ts;
    ts.media = scene.media.makeContext();
    return ts;
  });

  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tilesX * tilesY, 1), [&](const tbb::blocked_range<int>& range) {
      ThreadState& ts = states.local();
      for (int tile = range.begin(); tile != range.end(); ++tile) {
        if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return;
        const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
        for (int y = std::max(y0, cy0); y < std::min({H, y0 + kTile, cy1}); ++y)
          for (int x = std::max(x0, cx0); x < std::min({W, x0 + kTile, cx1}); ++x) {
            if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return;
            const uint64_t pixelHash = hashValues(seed, uint64_t(y) * W + x, 0x70697865ULL);
            double sum[3] = {0, 0, 0}, alpha = 0, depthSum = 0;
            int depthCount = 0;
            RGB passSum[kPassCount];
            for (int s = 0; s < spp; ++s) {
              RNG rng(hashValues(seed, uint64_t(y) * W + x, uint64_t(s)));
              PixelSample ps{pixelHash, uint32_t(s), uint32_t(spp)};
              double jx, jy;
              ps.get2D(0, &jx, &jy);
              PathSamples samples(ps, rng);
              const RadianceSample r = integrator.Li(cam.generate(x + jx, y + jy), samples, rng, ts);
              if (!r.L.isFinite()) { ++ts.nanSamples; continue; }
              for (int c = 0; c < 3; ++c) sum[c] += r.L[c];
              alpha += r.alpha;
              if (opt.passes) {
                for (int p = 0; p < kPassCount; ++p) passSum[p] += r.pass[p];
                if (r.depth >= 0) { depthSum += r.depth; ++depthCount; }
              }
            }
            float* px = img.pixel(x, y);
            for (int c = 0; c < 3; ++c) px[c] = float(sum[c] / spp);
            const size_t pi = size_t(y) * W + x;
            img.alpha[pi] = float(alpha / spp);
            if (opt.passes) {
              for (int p = 0; p < kPassCount; ++p)
                for (int c = 0; c < 3; ++c) img.layers[p].data[pi * 3 + c] = float(passSum[p][c] / spp);
              // Mean over the samples that met something; 0 where none did.
              img.layers[kPassCount].data[pi] = depthCount ? float(depthSum / depthCount) : 0.0f;
            }
          }
        progress.add(1);
      }
    });
  });
  progress.finish();
  if (opt.cancel && opt.cancel->load()) throw Interrupted();
  const auto t2 = std::chrono::steady_clock::now();
  res.stats.renderSeconds = std::chrono::duration<double>(t2 - t1).count();
  res.stats.samples = uint64_t(std::max(0, cx1 - cx0)) * std::max(0, cy1 - cy0) * spp;
  for (const ThreadState& ts : states) {
    res.stats.rays += ts.rays;
    res.stats.cameraPaths += ts.cameraPaths;
    res.stats.scatterEvents += ts.scatterEvents;
    res.stats.nanSamples += ts.nanSamples;
    res.stats.trackingSteps += ts.media->trackingSteps;
    res.stats.flights += ts.media->flights;
    res.stats.marchRays += ts.marchRays;
    res.stats.marchSteps += ts.marchSteps;
    res.stats.marchMaxSteps = std::max(res.stats.marchMaxSteps, ts.marchMaxSteps);
    res.stats.marchRejected += ts.marchRejected;
    res.stats.lookups += ts.lookups;
    res.stats.lookupPhotons += ts.lookupPhotons;
    res.stats.cacheLookups += ts.cacheLookups;
  }
  res.stats.peakRssBytes = peakRssBytes();
  res.settings = integrator.effectiveSettings();
  res.integratorStats = integrator.statistics();
  return res;
}

}  // namespace murk
