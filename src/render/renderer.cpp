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
static const StatCounter kSamples("samples", StatKind::Sum, "samples",
                                  "camera samples taken (a crop's margin not counted)");
static const StatCounter kPixelSamplesMax("pixel_samples_max", StatKind::Max, "samples",
                                          "the most samples any pixel took (adaptive sampling)");
static const StatCounter kNanSamples("nan_samples", StatKind::Sum, "samples",
                                     "samples that were NaN or infinite, dropped");

size_t peakRssBytes() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return size_t(ru.ru_maxrss) * 1024;
}

namespace {

using Clock = std::chrono::steady_clock;

// One pixel's running sums.
struct PixelSums {
  double L[3] = {0, 0, 0}, alpha = 0, depth = 0, lum = 0, lum2 = 0;
  int depthCount = 0, n = 0;
  RGB pass[kPassCount];
};

// The camera passes of one render: the image, its tiles over TBB, the
// samples of each pixel, and the three ways of taking them (one pass,
// progressive passes under a pass count or a time budget, adaptive rounds).
class CameraPass {
 public:
  CameraPass(const Scene& scene, Integrator& integrator, const RenderOptions& opt, int threads, tbb::task_arena& arena,
             Clock::time_point t0)
      : scene_(scene),
        integrator_(integrator),
        opt_(opt),
        threads_(threads),
        arena_(arena),
        t0_(t0),
        cam_(*scene.camera),
        W(cam_.width()),
        H(cam_.height()),
        rd_(scene.desc.render),
        spp_(rd_.spp),
        seed_(rd_.seed),
        maxSpp_(rd_.adaptive ? std::max(spp_, rd_.adaptiveMaxSpp ? *rd_.adaptiveMaxSpp : 16 * spp_) : spp_),
        timeLimit_(rd_.timeLimit),
        states_([sc = &scene] {
          ThreadState ts;
          ts.media = sc->media.makeContext();
          return ts;
        }) {}

  // Renders into img (allocated here); returns after the last pass or a cancel.
  void run(Image& img);

  int passesDone() const { return passesDone_; }
  int passesCutOff() const { return passesCutOff_; }
  int maxPasses() const { return maxPasses_; }
  int maxSpp() const { return maxSpp_; }
  const std::optional<double>& timeLimit() const { return timeLimit_; }
  double elapsed() const { return scene_.loadSeconds + std::chrono::duration<double>(Clock::now() - t0_).count(); }
  const tbb::enumerable_thread_specific<ThreadState>& states() const { return states_; }

 private:
  // Adaptive sampling: doubling rounds from spp to maxSpp while the standard
  // error of a pixel's mean luminance exceeds threshold x max(mean, kFloor).
  // A pixel whose first spp samples all missed a thin feature (a small
  // light's edge) sees no variance of its own, so a first extra round also
  // goes to every neighbour of a pixel that needs one. Decisions depend on
  // the pixel and its 3x3 neighbourhood's first spp samples only: images
  // are independent of threads, and crops render a one-pixel margin.
  // Stopping on an estimated variance is slightly biased (a pixel whose
  // samples happen to agree stops early), as in any renderer that does it.
  bool needsMore(int n, double lum, double lum2) const {
    constexpr double kFloor = 0.05;
    if (n < 2) return true;
    const double mean = lum / n, var = std::max(0.0, (lum2 - lum * lum / n) / (n - 1));
    return std::sqrt(var / n) > rd_.adaptiveThreshold * std::max(mean, kFloor);
  }
  std::string progressLabel(int pass, double left) const {
    if (maxPasses_ == 1) return std::string("render");
    std::string l = "pass " + std::to_string(pass + 1);
    if (maxPasses_ < INT_MAX) l += "/" + std::to_string(maxPasses_);
    if (timeLimit_) l += " (" + strCat(std::max(0.0, std::round(left * 10) / 10)) + "s of budget left)";
    return l;
  }
  bool cancelled() const { return opt_.cancel && opt_.cancel->load(std::memory_order_relaxed); }
  void sample(int x, int y, int s0, int count, PixelSums& acc, ThreadState& ts, bool counted = true);
  void store(int x, int y, const PixelSums& acc, ThreadState& ts);
  template <typename F>
  void forPixels(int x0, int y0, int x1, int y1, const F& f);
  void renderPasses();
  void renderAdaptive();

  const Scene& scene_;
  Integrator& integrator_;
  const RenderOptions& opt_;
  const int threads_;
  tbb::task_arena& arena_;
  const Clock::time_point t0_;
  const Camera& cam_;
  const int W, H;
  const RenderDesc& rd_;
  const int spp_;
  const uint64_t seed_;
  const int maxSpp_;
  const std::optional<double> timeLimit_;
  int maxPasses_ = 1;
  Image* img_ = nullptr;
  int cx0_ = 0, cy0_ = 0, cx1_ = 0, cy1_ = 0;  // the crop
  static constexpr int kTile = 16;
  int tilesX_ = 0, tilesY_ = 0;
  std::unique_ptr<Progress> progressBar_;
  Progress* progressNow_ = nullptr;
  tbb::enumerable_thread_specific<ThreadState> states_;
  // A later pass that would end past the time budget is cut off at the
  // next tile and discarded (the image goes back to the passes before it),
  // so the budget holds to within a tile and the image still depends only
  // on the number of whole passes.
  std::atomic<bool> overBudget_{false};
  bool budgetWatch_ = false;  // true during the later passes of a budgeted render
  int passesDone_ = 0, passesCutOff_ = 0;
};

void CameraPass::run(Image& img) {
  img_ = &img;
  img.width = W;
  img.height = H;
  img.rgb.assign(size_t(W) * H * 3, 0.0f);
  img.alpha.assign(size_t(W) * H, 0.0f);
  if (opt_.passes) {
    for (int p = 0; p < kPassCount; ++p)
      img.layers.push_back({passName(p), 3, std::vector<float>(size_t(W) * H * 3, 0.0f)});
    img.layers.push_back({"depth", 1, std::vector<float>(size_t(W) * H, 0.0f)});
  }

  cx0_ = std::max(0, opt_.crop[0]), cy0_ = std::max(0, opt_.crop[1]);
  cx1_ = opt_.crop[2] < 0 ? W : std::min(W, opt_.crop[2]), cy1_ = opt_.crop[3] < 0 ? H : std::min(H, opt_.crop[3]);
  tilesX_ = (W + kTile - 1) / kTile, tilesY_ = (H + kTile - 1) / kTile;
  // Progressive passes (render.progressive, render.time_limit): pass p
  // renders samples [p spp, (p + 1) spp) of every pixel after
  // integrator.beginPass(p), and the image is the running mean of the
  // passes. With a time limit, passes continue while the time used so far
  // (load included) plus the last pass's duration fits the budget; the image
  // depends only on the number of passes completed.
  // Tiles rendered apart must assemble into one image, so each must do the
  // same work: a time budget would give each tile its own pass count.
  if (timeLimit_ && (opt_.crop[0] > 0 || opt_.crop[1] > 0 || opt_.crop[2] >= 0 || opt_.crop[3] >= 0))
    fail(
        "render.time_limit cannot be combined with a crop (tiles on a cluster): each tile would run its own number "
        "of passes; set render.progressive.passes instead");
  maxPasses_ = timeLimit_ && rd_.progressivePasses <= 1 ? INT_MAX : rd_.progressivePasses;
  progressBar_ = std::make_unique<Progress>(uint64_t(tilesX_) * tilesY_ * (rd_.adaptive ? 2 : 1), opt_.progress,
                                            progressLabel(0, timeLimit_ ? *timeLimit_ - elapsed() : 0));
  progressNow_ = progressBar_.get();
  if (!rd_.adaptive)
    renderPasses();
  else
    renderAdaptive();
  progressNow_->finish();
}

// Samples [s0, s0 + count) of pixel (x, y): one block of the pixel's sets.
// Samples of the adaptive margin around a crop are not counted (not output).
// Motion blur (format 1.1 camera.shutter): the time takes a 2D set of its
// own, past those of PathSamples.
void CameraPass::sample(int x, int y, int s0, int count, PixelSums& acc, ThreadState& ts, bool counted) {
  const double shutterOpen = scene_.desc.camera.shutterOpen, shutterClose = scene_.desc.camera.shutterClose;
  constexpr uint32_t kTimeSet = PathSamples::kSets;
  const uint64_t pixelHash = hashValues(seed_, uint64_t(y) * W + x, 0x70697865ULL);
  for (int s = s0; s < s0 + count; ++s) {
    RNG rng(hashValues(seed_, uint64_t(y) * W + x, uint64_t(s)));
    PixelSample ps{pixelHash, uint32_t(s), uint32_t(count), uint32_t(s0)};
    double jx, jy;
    ps.get2D(0, &jx, &jy);
    PathSamples samples(ps, rng);
    if (shutterOpen != shutterClose) {  // format 1.1: a time per sample, stratified over the pixel's samples
      double ut, unused;
      ps.get2D(kTimeSet, &ut, &unused);
      scene_.media.setTime(*ts.media, shutterOpen + (shutterClose - shutterOpen) * ut);
    } else if (shutterOpen != 0) {
      scene_.media.setTime(*ts.media, shutterOpen);
    }
    const RadianceSample r = integrator_.Li(cam_.generate(x + jx, y + jy), samples, rng, ts);
    if (!r.L.isFinite()) {
      ts.stats.add(kNanSamples);
      continue;
    }
    for (int c = 0; c < 3; ++c) acc.L[c] += r.L[c];
    const double l = r.L.luminance();
    acc.lum += l, acc.lum2 += l * l;
    acc.alpha += r.alpha;
    if (opt_.passes) {
      for (int p = 0; p < kPassCount; ++p) acc.pass[p] += r.pass[p];
      if (r.depth >= 0) {
        acc.depth += r.depth;
        ++acc.depthCount;
      }
    }
  }
  acc.n += count;
  if (counted) ts.stats.add(kSamples, uint64_t(count));
}

void CameraPass::store(int x, int y, const PixelSums& acc, ThreadState& ts) {
  Image& img = *img_;
  const double n = std::max(1, acc.n);
  ts.stats.max(kPixelSamplesMax, uint64_t(acc.n));
  float* px = img.pixel(x, y);
  for (int c = 0; c < 3; ++c) px[c] = float(acc.L[c] / n);
  const size_t pi = size_t(y) * W + x;
  img.alpha[pi] = float(acc.alpha / n);
  if (opt_.passes) {
    for (int p = 0; p < kPassCount; ++p)
      for (int c = 0; c < 3; ++c) img.layers[p].data[pi * 3 + c] = float(acc.pass[p][c] / n);
    // Mean over the samples that met something; 0 where none did.
    img.layers[kPassCount].data[pi] = acc.depthCount ? float(acc.depth / acc.depthCount) : 0.0f;
  }
}

// Calls f(x, y, ts) for every pixel of [x0, x1) x [y0, y1), tile by tile.
template <typename F>
void CameraPass::forPixels(int x0, int y0, int x1, int y1, const F& f) {
  arena_.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tilesX_ * tilesY_, 1), [&](const tbb::blocked_range<int>& range) {
      ThreadState& ts = states_.local();
      for (int tile = range.begin(); tile != range.end(); ++tile) {
        if (cancelled()) return;
        if (budgetWatch_ && (overBudget_.load(std::memory_order_relaxed) || elapsed() > *timeLimit_)) {
          overBudget_.store(true, std::memory_order_relaxed);
          return;
        }
        const int tx = (tile % tilesX_) * kTile, ty = (tile / tilesX_) * kTile;
        for (int y = std::max(ty, y0); y < std::min({H, ty + kTile, y1}); ++y)
          for (int x = std::max(tx, x0); x < std::min({W, tx + kTile, x1}); ++x) {
            if (cancelled()) return;
            f(x, y, ts);
          }
        if (opt_.onTile)
          opt_.onTile(*img_, std::max(tx, x0), std::max(ty, y0), std::min({W, tx + kTile, x1}),
                      std::min({H, ty + kTile, y1}));
        progressNow_->add(1);
      }
    });
  });
}

// One pass, or progressive passes (a pass count, or a time budget), or the
// rest of a resumed render's passes.
void CameraPass::renderPasses() {
  Image& img = *img_;
  // Later passes: the sums come back from the stored means (mean x n), as
  // the adaptive rounds do; the depth layer's counts are kept per pixel.
  std::vector<uint32_t> depthCounts;
  if (opt_.passes && maxPasses_ > 1) depthCounts.assign(size_t(W) * H, 0);
  if (opt_.resume) {
    if (opt_.passes) fail("resuming a render with passes (image layers) is not supported");
    if (opt_.resume->width != W || opt_.resume->height != H || opt_.resume->rgb.size() != img.rgb.size() ||
        opt_.resume->alpha.size() != img.alpha.size())
      fail("the image to resume is ", opt_.resume->width, "x", opt_.resume->height, ", the scene renders ", W, "x", H);
    if (opt_.resumePasses < 1) fail("the image to resume records ", opt_.resumePasses, " passes");
    img.rgb = opt_.resume->rgb;
    img.alpha = opt_.resume->alpha;
    passesDone_ = opt_.resumePasses;
  } else {
    forPixels(cx0_, cy0_, cx1_, cy1_, [&](int x, int y, ThreadState& ts) {
      PixelSums acc;
      sample(x, y, 0, spp_, acc, ts);
      store(x, y, acc, ts);
      if (!depthCounts.empty()) depthCounts[size_t(y) * W + x] = uint32_t(acc.depthCount);
    });
    passesDone_ = 1;
  }
  double lastPass = std::chrono::duration<double>(Clock::now() - t0_).count();
  auto lastCheckpoint = Clock::now();
  auto maybeCheckpoint = [&] {
    if (!opt_.checkpoint ||
        std::chrono::duration<double>(Clock::now() - lastCheckpoint).count() < opt_.checkpointSeconds)
      return;
    opt_.checkpoint(img, passesDone_, elapsed());
    lastCheckpoint = Clock::now();
  };
  if (!opt_.resume) maybeCheckpoint();
  // Sample indices (and the per-pixel counts) are 32-bit: a time budget
  // long enough to pass 2^31 samples per pixel stops there.
  while (passesDone_ < maxPasses_ && int64_t(passesDone_ + 1) * spp_ <= int64_t(INT_MAX) &&
         !(opt_.cancel && opt_.cancel->load())) {
    if (timeLimit_ && elapsed() + lastPass > *timeLimit_) break;
    const auto tp = Clock::now();
    const int p = passesDone_;
    progressNow_->finish();
    progressBar_ = std::make_unique<Progress>(uint64_t(tilesX_) * tilesY_, opt_.progress,
                                              progressLabel(p, timeLimit_ ? *timeLimit_ - elapsed() : 0));
    progressNow_ = progressBar_.get();
    arena_.execute([&] { integrator_.beginPass(p, threads_); });
    std::optional<Image> before;
    std::vector<uint32_t> depthBefore;
    if (timeLimit_) {
      before = img;
      depthBefore = depthCounts;
      budgetWatch_ = true;
    }
    forPixels(cx0_, cy0_, cx1_, cy1_, [&](int x, int y, ThreadState& ts) {
      PixelSums acc;
      const int n = p * spp_;
      const size_t pi = size_t(y) * W + x;
      acc.n = n;
      for (int c = 0; c < 3; ++c) acc.L[c] = double(img.pixel(x, y)[c]) * n;
      acc.alpha = double(img.alpha[pi]) * n;
      if (opt_.passes) {
        for (int q = 0; q < kPassCount; ++q)
          for (int c = 0; c < 3; ++c) acc.pass[q][c] = double(img.layers[q].data[pi * 3 + c]) * n;
        acc.depthCount = int(depthCounts[pi]);
        acc.depth = double(img.layers[kPassCount].data[pi]) * acc.depthCount;
      }
      sample(x, y, n, spp_, acc, ts);
      if (opt_.passes) depthCounts[pi] = uint32_t(acc.depthCount);
      store(x, y, acc, ts);
    });
    budgetWatch_ = false;
    if (opt_.cancel && opt_.cancel->load()) break;
    if (overBudget_.load()) {  // cut off by the budget: back to the whole passes
      img = std::move(*before);
      depthCounts = std::move(depthBefore);
      passesCutOff_ = 1;
      break;
    }
    ++passesDone_;
    lastPass = std::chrono::duration<double>(Clock::now() - tp).count();
    if (passesDone_ < maxPasses_) maybeCheckpoint();
  }
}

void CameraPass::renderAdaptive() {
  Image& img = *img_;
  // Round one over the crop and its margin: the crop's pixels are stored
  // as for a plain render, and every pixel keeps what the stopping rule
  // needs (24 bytes; the sums come back from the image, mean x n). Then
  // each pixel of the crop continues on its own.
  struct FirstRound {
    int n = 0, depthCount = 0;
    double lum = 0, lum2 = 0;
  };
  const int mx0 = std::max(0, cx0_ - 1), my0 = std::max(0, cy0_ - 1);
  const int mx1 = std::min(W, cx1_ + 1), my1 = std::min(H, cy1_ + 1);
  const int mw = std::max(0, mx1 - mx0);
  std::vector<FirstRound> first(size_t(mw) * std::max(0, my1 - my0));
  auto at = [&](int x, int y) -> FirstRound& { return first[size_t(y - my0) * mw + (x - mx0)]; };
  auto inCrop = [&](int x, int y) { return x >= cx0_ && x < cx1_ && y >= cy0_ && y < cy1_; };
  forPixels(mx0, my0, mx1, my1, [&](int x, int y, ThreadState& ts) {
    PixelSums acc;
    const bool inside = inCrop(x, y);
    sample(x, y, 0, spp_, acc, ts, inside);
    if (inside) store(x, y, acc, ts);
    at(x, y) = {acc.n, acc.depthCount, acc.lum, acc.lum2};
  });
  forPixels(cx0_, cy0_, cx1_, cy1_, [&](int x, int y, ThreadState& ts) {
    const FirstRound& f = at(x, y);
    bool more = needsMore(f.n, f.lum, f.lum2);
    for (int dy = -1; dy <= 1 && !more; ++dy)
      for (int dx = -1; dx <= 1 && !more; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if (nx < mx0 || nx >= mx1 || ny < my0 || ny >= my1) continue;
        const FirstRound& nb = at(nx, ny);
        more = needsMore(nb.n, nb.lum, nb.lum2);
      }
    if (!more || f.n >= maxSpp_) return;
    PixelSums acc;  // the first round's sums, from its stored means
    acc.n = f.n, acc.depthCount = f.depthCount, acc.lum = f.lum, acc.lum2 = f.lum2;
    const size_t pi = size_t(y) * W + x;
    for (int c = 0; c < 3; ++c) acc.L[c] = double(img.pixel(x, y)[c]) * f.n;
    acc.alpha = double(img.alpha[pi]) * f.n;
    if (opt_.passes) {
      for (int p = 0; p < kPassCount; ++p)
        for (int c = 0; c < 3; ++c) acc.pass[p][c] = double(img.layers[p].data[pi * 3 + c]) * f.n;
      acc.depth = double(img.layers[kPassCount].data[pi]) * f.depthCount;
    }
    while (more && acc.n < maxSpp_) {
      sample(x, y, acc.n, std::min(acc.n, maxSpp_ - acc.n), acc, ts);  // doubles the pixel's samples
      more = needsMore(acc.n, acc.lum, acc.lum2);
    }
    store(x, y, acc, ts);
  });
}

// The render's statistics (core/stats.h): every thread's counters, merged
// (integers: exact for any thread count), the render loop's values and the
// integrator's own.
void collectStatistics(const CameraPass& cp, const Scene& scene, const Integrator& integrator, int threads,
                       double preprocessSeconds, double renderSeconds, Statistics& st) {
  StatAccumulator total;
  uint64_t trackingSteps = 0, flights = 0;
  for (const ThreadState& ts : cp.states()) {
    total.merge(ts.stats);
    trackingSteps += ts.media->trackingSteps;
    flights += ts.media->flights;
  }
  const bool fixedPasses = !cp.timeLimit();
  st.addCounters(&total);
  st.setInteger("tracking_steps", "steps", trackingSteps, "tentative collisions evaluated by delta and ratio tracking");
  st.setInteger("flights", "flights", flights, "free-flight and transmittance queries");
  st.setInteger("passes", "passes", uint64_t(cp.passesDone()), "progressive passes completed", fixedPasses);
  st.setInteger("passes_discarded", "passes", uint64_t(cp.passesCutOff()),
                "a later pass cut off by render.time_limit (its work is not in the image)", fixedPasses);
  st.setInteger("threads", "threads", uint64_t(threads), "worker threads", false);
  st.setReal("load_seconds", "s", scene.loadSeconds, "time loading the scene (VDB files, majorants, Embree)", false);
  st.setReal("preprocess_seconds", "s", preprocessSeconds, "time of the integrator's preprocess (photon maps)", false);
  st.setReal("render_seconds", "s", renderSeconds, "time of the camera passes", false);
  st.setReal("wall_seconds", "s", cp.elapsed(), "load, preprocess and camera passes", false);
  st.setReal("samples_per_second", "samples/s", double(st.integer("samples")) / std::max(1e-9, renderSeconds),
             "samples over render_seconds", false);
  st.setInteger("peak_rss_bytes", "bytes", peakRssBytes(), "peak resident memory of the process", false);
  st.setInteger("media_memory_bytes", "bytes", scene.media.memoryBytes(), "memory of the media (grids and majorants)");
  integrator.statistics(st);
}

}  // namespace

RenderResult render(const Scene& scene, Integrator& integrator, const RenderOptions& opt) {
  RenderResult res;
  if (opt.threads > limits::kMaxThreads) fail("threads: at most ", limits::kMaxThreads, ", got ", opt.threads);
  const int threads = opt.threads > 0 ? opt.threads : int(tbb::info::default_concurrency());
  // Before any work: refuse a render whose memory would pass the limit.
  checkMemory(scene, integrator.effectiveSettings(), opt.passes);
  tbb::task_arena arena(threads);

  const auto t0 = Clock::now();
  arena.execute([&] { integrator.preprocess(threads, opt.progress); });
  const auto t1 = Clock::now();
  const double preprocessSeconds = std::chrono::duration<double>(t1 - t0).count();

  CameraPass cp(scene, integrator, opt, threads, arena, t0);
  cp.run(res.image);
  if (opt.cancel && opt.cancel->load()) throw Interrupted();
  const double renderSeconds = std::chrono::duration<double>(Clock::now() - t1).count();
  collectStatistics(cp, scene, integrator, threads, preprocessSeconds, renderSeconds, res.stats);

  const RenderDesc& rd = scene.desc.render;
  res.settings = integrator.effectiveSettings();
  if (cp.maxPasses() > 1) res.settings["progressive.passes"] = std::to_string(cp.passesDone());
  if (cp.timeLimit()) res.settings["time_limit"] = strCat(*cp.timeLimit());
  if (rd.adaptive) {
    res.settings["adaptive.max_spp"] = std::to_string(cp.maxSpp());
    res.settings["adaptive.threshold"] = strCat(rd.adaptiveThreshold);
  }
  return res;
}

}  // namespace murk
