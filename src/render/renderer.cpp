#include "render/renderer.h"

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <memory>
#include <optional>

#include <sys/resource.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "core/limits.h"
#include "core/lowdiscrepancy.h"
#include "core/progress.h"
#include "integrators/integrator.h"
#include "render/resources.h"
#include "world/scene.h"

namespace murk {

// The render loop's counters (core/stats.h).
static const StatCounter kSamples("samples", StatKind::Sum, "samples", "camera samples taken (a crop's margin not counted)");
static const StatCounter kPixelSamplesMax("pixel_samples_max", StatKind::Max, "samples",
                                          "the most samples any pixel took (adaptive sampling)");
static const StatCounter kNanSamples("nan_samples", StatKind::Sum, "samples", "samples that were NaN or infinite, dropped");

size_t peakRssBytes() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return size_t(ru.ru_maxrss) * 1024;
}

RenderResult render(const Scene& scene, Integrator& integrator, const RenderOptions& opt) {
  RenderResult res;
  if (opt.threads > limits::kMaxThreads) fail("threads: at most ", limits::kMaxThreads, ", got ", opt.threads);
  const int threads = opt.threads > 0 ? opt.threads : int(tbb::info::default_concurrency());
  // Before any work: refuse a render whose memory would pass the limit.
  checkMemory(scene, integrator.effectiveSettings(), opt.passes);
  tbb::task_arena arena(threads);

  const auto t0 = std::chrono::steady_clock::now();
  arena.execute([&] { integrator.preprocess(threads, opt.progress); });
  const auto t1 = std::chrono::steady_clock::now();
  const double preprocessSeconds = std::chrono::duration<double>(t1 - t0).count();

  const Camera& cam = *scene.camera;
  const int W = cam.width(), H = cam.height();
  const RenderDesc& rd = scene.desc.render;
  const int spp = rd.spp;
  const uint64_t seed = rd.seed;
  // Adaptive sampling: doubling rounds from spp to maxSpp while the standard
  // error of a pixel's mean luminance exceeds threshold x max(mean, kFloor).
  // A pixel whose first spp samples all missed a thin feature (a small
  // light's edge) sees no variance of its own, so a first extra round also
  // goes to every neighbour of a pixel that needs one. Decisions depend on
  // the pixel and its 3x3 neighbourhood's first spp samples only: images
  // are independent of threads, and crops render a one-pixel margin.
  // Stopping on an estimated variance is slightly biased (a pixel whose
  // samples happen to agree stops early), as in any renderer that does it.
  const int maxSpp = rd.adaptive ? std::max(spp, rd.adaptiveMaxSpp ? *rd.adaptiveMaxSpp : 16 * spp) : spp;
  auto needsMore = [&](int n, double lum, double lum2) {
    constexpr double kFloor = 0.05;
    if (n < 2) return true;
    const double mean = lum / n, var = std::max(0.0, (lum2 - lum * lum / n) / (n - 1));
    return std::sqrt(var / n) > rd.adaptiveThreshold * std::max(mean, kFloor);
  };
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
  // Progressive passes (render.progressive, render.time_limit): pass p
  // renders samples [p spp, (p + 1) spp) of every pixel after
  // integrator.beginPass(p), and the image is the running mean of the
  // passes. With a time limit, passes continue while the time used so far
  // (load included) plus the last pass's duration fits the budget; the image
  // depends only on the number of passes completed.
  const std::optional<double> timeLimit = rd.timeLimit;
  // Tiles rendered apart must assemble into one image, so each must do the
  // same work: a time budget would give each tile its own pass count.
  if (timeLimit && (opt.crop[0] > 0 || opt.crop[1] > 0 || opt.crop[2] >= 0 || opt.crop[3] >= 0))
    fail("render.time_limit cannot be combined with a crop (tiles on a cluster): each tile would run its own number "
         "of passes; set render.progressive.passes instead");
  const int maxPasses = timeLimit && rd.progressivePasses <= 1 ? INT_MAX : rd.progressivePasses;
  auto progressLabel = [&](int pass, double left) {
    if (maxPasses == 1) return std::string("render");
    std::string l = "pass " + std::to_string(pass + 1);
    if (maxPasses < INT_MAX) l += "/" + std::to_string(maxPasses);
    if (timeLimit) l += " (" + strCat(std::max(0.0, std::round(left * 10) / 10)) + "s of budget left)";
    return l;
  };
  auto elapsed = [&] { return scene.loadSeconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  std::unique_ptr<Progress> progressBar = std::make_unique<Progress>(
      uint64_t(tilesX) * tilesY * (rd.adaptive ? 2 : 1), opt.progress, progressLabel(0, timeLimit ? *timeLimit - elapsed() : 0));
  Progress& progress0 = *progressBar;
  Progress* progressNow = &progress0;
  tbb::enumerable_thread_specific<ThreadState> states([&] {
    ThreadState ts;
    ts.media = scene.media.makeContext();
    return ts;
  });

  // One pixel's running sums.
  struct PixelSums {
    double L[3] = {0, 0, 0}, alpha = 0, depth = 0, lum = 0, lum2 = 0;
    int depthCount = 0, n = 0;
    RGB pass[kPassCount];
  };
  // Samples [s0, s0 + count) of pixel (x, y): one block of the pixel's sets.
  // Samples of the adaptive margin around a crop are not counted (not output).
  // Motion blur (format 1.1 camera.shutter): the time takes a 2D set of its
  // own, past those of PathSamples.
  const double shutterOpen = scene.desc.camera.shutterOpen, shutterClose = scene.desc.camera.shutterClose;
  constexpr uint32_t kTimeSet = PathSamples::kSets;
  auto sample = [&](int x, int y, int s0, int count, PixelSums& acc, ThreadState& ts, bool counted = true) {
    const uint64_t pixelHash = hashValues(seed, uint64_t(y) * W + x, 0x70697865ULL);
    for (int s = s0; s < s0 + count; ++s) {
      RNG rng(hashValues(seed, uint64_t(y) * W + x, uint64_t(s)));
      PixelSample ps{pixelHash, uint32_t(s), uint32_t(count), uint32_t(s0)};
      double jx, jy;
      ps.get2D(0, &jx, &jy);
      PathSamples samples(ps, rng);
      if (shutterOpen != shutterClose) {  // format 1.1: a time per sample, stratified over the pixel's samples
        double ut, unused;
        ps.get2D(kTimeSet, &ut, &unused);
        scene.media.setTime(*ts.media, shutterOpen + (shutterClose - shutterOpen) * ut);
      } else if (shutterOpen != 0) {
        scene.media.setTime(*ts.media, shutterOpen);
      }
      const RadianceSample r = integrator.Li(cam.generate(x + jx, y + jy), samples, rng, ts);
      if (!r.L.isFinite()) { ts.stats.add(kNanSamples); continue; }
      for (int c = 0; c < 3; ++c) acc.L[c] += r.L[c];
      const double l = r.L.luminance();
      acc.lum += l, acc.lum2 += l * l;
      acc.alpha += r.alpha;
      if (opt.passes) {
        for (int p = 0; p < kPassCount; ++p) acc.pass[p] += r.pass[p];
        if (r.depth >= 0) { acc.depth += r.depth; ++acc.depthCount; }
      }
    }
    acc.n += count;
    if (counted) ts.stats.add(kSamples, uint64_t(count));
  };
  auto store = [&](int x, int y, const PixelSums& acc, ThreadState& ts) {
    const double n = std::max(1, acc.n);
    ts.stats.max(kPixelSamplesMax, uint64_t(acc.n));
    float* px = img.pixel(x, y);
    for (int c = 0; c < 3; ++c) px[c] = float(acc.L[c] / n);
    const size_t pi = size_t(y) * W + x;
    img.alpha[pi] = float(acc.alpha / n);
    if (opt.passes) {
      for (int p = 0; p < kPassCount; ++p)
        for (int c = 0; c < 3; ++c) img.layers[p].data[pi * 3 + c] = float(acc.pass[p][c] / n);
      // Mean over the samples that met something; 0 where none did.
      img.layers[kPassCount].data[pi] = acc.depthCount ? float(acc.depth / acc.depthCount) : 0.0f;
    }
  };
  // A later pass that would end past the time budget is cut off at the
  // next tile and discarded (the image goes back to the passes before it),
  // so the budget holds to within a tile and the image still depends only
  // on the number of whole passes.
  std::atomic<bool> overBudget{false};
  bool budgetWatch = false;  // true during the later passes of a budgeted render
  // Calls f(x, y, ts) for every pixel of [x0, x1) x [y0, y1), tile by tile.
  auto forPixels = [&](int x0, int y0, int x1, int y1, const auto& f) {
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, tilesX * tilesY, 1), [&](const tbb::blocked_range<int>& range) {
        ThreadState& ts = states.local();
        for (int tile = range.begin(); tile != range.end(); ++tile) {
          if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return;
          if (budgetWatch && (overBudget.load(std::memory_order_relaxed) || elapsed() > *timeLimit)) {
            overBudget.store(true, std::memory_order_relaxed);
            return;
          }
          const int tx = (tile % tilesX) * kTile, ty = (tile / tilesX) * kTile;
          for (int y = std::max(ty, y0); y < std::min({H, ty + kTile, y1}); ++y)
            for (int x = std::max(tx, x0); x < std::min({W, tx + kTile, x1}); ++x) {
              if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) return;
              f(x, y, ts);
            }
          if (opt.onTile)
            opt.onTile(img, std::max(tx, x0), std::max(ty, y0), std::min({W, tx + kTile, x1}), std::min({H, ty + kTile, y1}));
          progressNow->add(1);
        }
      });
    });
  };

  int passesDone = 0, passesCutOff = 0;
  if (!rd.adaptive) {
    // Later passes: the sums come back from the stored means (mean x n), as
    // the adaptive rounds do; the depth layer's counts are kept per pixel.
    std::vector<uint32_t> depthCounts;
    if (opt.passes && maxPasses > 1) depthCounts.assign(size_t(W) * H, 0);
    if (opt.resume) {
      if (opt.passes) fail("resuming a render with passes (image layers) is not supported");
      if (opt.resume->width != W || opt.resume->height != H || opt.resume->rgb.size() != img.rgb.size() ||
          opt.resume->alpha.size() != img.alpha.size())
        fail("the image to resume is ", opt.resume->width, "x", opt.resume->height, ", the scene renders ", W, "x", H);
      if (opt.resumePasses < 1) fail("the image to resume records ", opt.resumePasses, " passes");
      img.rgb = opt.resume->rgb;
      img.alpha = opt.resume->alpha;
      passesDone = opt.resumePasses;
    } else {
      forPixels(cx0, cy0, cx1, cy1, [&](int x, int y, ThreadState& ts) {
        PixelSums acc;
        sample(x, y, 0, spp, acc, ts);
        store(x, y, acc, ts);
        if (!depthCounts.empty()) depthCounts[size_t(y) * W + x] = uint32_t(acc.depthCount);
      });
      passesDone = 1;
    }
    double lastPass = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto lastCheckpoint = std::chrono::steady_clock::now();
    auto maybeCheckpoint = [&] {
      if (!opt.checkpoint || std::chrono::duration<double>(std::chrono::steady_clock::now() - lastCheckpoint).count() <
                                 opt.checkpointSeconds)
        return;
      opt.checkpoint(img, passesDone, elapsed());
      lastCheckpoint = std::chrono::steady_clock::now();
    };
    if (!opt.resume) maybeCheckpoint();
    // Sample indices (and the per-pixel counts) are 32-bit: a time budget
    // long enough to pass 2^31 samples per pixel stops there.
    while (passesDone < maxPasses && int64_t(passesDone + 1) * spp <= int64_t(INT_MAX) &&
           !(opt.cancel && opt.cancel->load())) {
      if (timeLimit && elapsed() + lastPass > *timeLimit) break;
      const auto tp = std::chrono::steady_clock::now();
      const int p = passesDone;
      progressNow->finish();
      progressBar = std::make_unique<Progress>(uint64_t(tilesX) * tilesY, opt.progress,
                                               progressLabel(p, timeLimit ? *timeLimit - elapsed() : 0));
      progressNow = progressBar.get();
      arena.execute([&] { integrator.beginPass(p, threads); });
      std::optional<Image> before;
      std::vector<uint32_t> depthBefore;
      if (timeLimit) {
        before = img;
        depthBefore = depthCounts;
        budgetWatch = true;
      }
      forPixels(cx0, cy0, cx1, cy1, [&](int x, int y, ThreadState& ts) {
        PixelSums acc;
        const int n = p * spp;
        const size_t pi = size_t(y) * W + x;
        acc.n = n;
        for (int c = 0; c < 3; ++c) acc.L[c] = double(img.pixel(x, y)[c]) * n;
        acc.alpha = double(img.alpha[pi]) * n;
        if (opt.passes) {
          for (int q = 0; q < kPassCount; ++q)
            for (int c = 0; c < 3; ++c) acc.pass[q][c] = double(img.layers[q].data[pi * 3 + c]) * n;
          acc.depthCount = int(depthCounts[pi]);
          acc.depth = double(img.layers[kPassCount].data[pi]) * acc.depthCount;
        }
        sample(x, y, n, spp, acc, ts);
        if (opt.passes) depthCounts[pi] = uint32_t(acc.depthCount);
        store(x, y, acc, ts);
      });
      budgetWatch = false;
      if (opt.cancel && opt.cancel->load()) break;
      if (overBudget.load()) {  // cut off by the budget: back to the whole passes
        img = std::move(*before);
        depthCounts = std::move(depthBefore);
        passesCutOff = 1;
        break;
      }
      ++passesDone;
      lastPass = std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
      if (passesDone < maxPasses) maybeCheckpoint();
    }
  } else {
    // Round one over the crop and its margin: the crop's pixels are stored
    // as for a plain render, and every pixel keeps what the stopping rule
    // needs (24 bytes; the sums come back from the image, mean x n). Then
    // each pixel of the crop continues on its own.
    struct FirstRound {
      int n = 0, depthCount = 0;
      double lum = 0, lum2 = 0;
    };
    const int mx0 = std::max(0, cx0 - 1), my0 = std::max(0, cy0 - 1);
    const int mx1 = std::min(W, cx1 + 1), my1 = std::min(H, cy1 + 1);
    const int mw = std::max(0, mx1 - mx0);
    std::vector<FirstRound> first(size_t(mw) * std::max(0, my1 - my0));
    auto at = [&](int x, int y) -> FirstRound& { return first[size_t(y - my0) * mw + (x - mx0)]; };
    auto inCrop = [&](int x, int y) { return x >= cx0 && x < cx1 && y >= cy0 && y < cy1; };
    forPixels(mx0, my0, mx1, my1, [&](int x, int y, ThreadState& ts) {
      PixelSums acc;
      const bool inside = inCrop(x, y);
      sample(x, y, 0, spp, acc, ts, inside);
      if (inside) store(x, y, acc, ts);
      at(x, y) = {acc.n, acc.depthCount, acc.lum, acc.lum2};
    });
    forPixels(cx0, cy0, cx1, cy1, [&](int x, int y, ThreadState& ts) {
      const FirstRound& f = at(x, y);
      bool more = needsMore(f.n, f.lum, f.lum2);
      for (int dy = -1; dy <= 1 && !more; ++dy)
        for (int dx = -1; dx <= 1 && !more; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < mx0 || nx >= mx1 || ny < my0 || ny >= my1) continue;
          const FirstRound& nb = at(nx, ny);
          more = needsMore(nb.n, nb.lum, nb.lum2);
        }
      if (!more || f.n >= maxSpp) return;
      PixelSums acc;  // the first round's sums, from its stored means
      acc.n = f.n, acc.depthCount = f.depthCount, acc.lum = f.lum, acc.lum2 = f.lum2;
      const size_t pi = size_t(y) * W + x;
      for (int c = 0; c < 3; ++c) acc.L[c] = double(img.pixel(x, y)[c]) * f.n;
      acc.alpha = double(img.alpha[pi]) * f.n;
      if (opt.passes) {
        for (int p = 0; p < kPassCount; ++p)
          for (int c = 0; c < 3; ++c) acc.pass[p][c] = double(img.layers[p].data[pi * 3 + c]) * f.n;
        acc.depth = double(img.layers[kPassCount].data[pi]) * f.depthCount;
      }
      while (more && acc.n < maxSpp) {
        sample(x, y, acc.n, std::min(acc.n, maxSpp - acc.n), acc, ts);  // doubles the pixel's samples
        more = needsMore(acc.n, acc.lum, acc.lum2);
      }
      store(x, y, acc, ts);
    });
  }
  progressNow->finish();
  if (opt.cancel && opt.cancel->load()) throw Interrupted();
  const auto t2 = std::chrono::steady_clock::now();
  const double renderSeconds = std::chrono::duration<double>(t2 - t1).count();
  // Every thread's counters, merged (integers: exact for any thread count).
  StatAccumulator total;
  uint64_t trackingSteps = 0, flights = 0;
  for (const ThreadState& ts : states) {
    total.merge(ts.stats);
    trackingSteps += ts.media->trackingSteps;
    flights += ts.media->flights;
  }
  Statistics& st = res.stats;
  st.addCounters(&total);
  st.setInteger("tracking_steps", "steps", trackingSteps, "tentative collisions evaluated by delta and ratio tracking");
  st.setInteger("flights", "flights", flights, "free-flight and transmittance queries");
  st.setInteger("passes", "passes", uint64_t(passesDone), "progressive passes completed", !timeLimit);
  st.setInteger("passes_discarded", "passes", uint64_t(passesCutOff),
                "a later pass cut off by render.time_limit (its work is not in the image)", !timeLimit);
  st.setInteger("threads", "threads", uint64_t(threads), "worker threads", false);
  st.setReal("load_seconds", "s", scene.loadSeconds, "time loading the scene (VDB files, majorants, Embree)", false);
  st.setReal("preprocess_seconds", "s", preprocessSeconds, "time of the integrator's preprocess (photon maps)", false);
  st.setReal("render_seconds", "s", renderSeconds, "time of the camera passes", false);
  st.setReal("wall_seconds", "s", elapsed(), "load, preprocess and camera passes", false);
  st.setReal("samples_per_second", "samples/s", double(st.integer("samples")) / std::max(1e-9, renderSeconds),
             "samples over render_seconds", false);
  st.setInteger("peak_rss_bytes", "bytes", peakRssBytes(), "peak resident memory of the process", false);
  st.setInteger("media_memory_bytes", "bytes", scene.media.memoryBytes(), "memory of the media (grids and majorants)");
  integrator.statistics(st);
  res.settings = integrator.effectiveSettings();
  if (maxPasses > 1) res.settings["progressive.passes"] = std::to_string(passesDone);
  if (timeLimit) res.settings["time_limit"] = strCat(*timeLimit);
  if (rd.adaptive) {
    res.settings["adaptive.max_spp"] = std::to_string(maxSpp);
    res.settings["adaptive.threshold"] = strCat(rd.adaptiveThreshold);
  }
  return res;
}

}  // namespace murk
