#include "integrators/photon.h"

#include "integrators/march_rule.h"
#include "integrators/march_step.h"
#include "integrators/shadow.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/enumerable_thread_specific.h>
#include <sstream>

#include "core/error.h"
#include "core/progress.h"
#include "materials/bsdf.h"
#include "photons/kernel.h"
#include "photons/progressive.h"
#include "world/scene.h"

namespace murk {

// Statistics of the camera pass (core/stats.h).
static const StatCounter kMarchSteps("march_steps", StatKind::Distribution, "steps",
                                     "ray-marcher steps per marched ray (camera and final-gather rays in media)");
static const StatCounter kMarchHalvings("march_halvings", StatKind::Sum, "steps",
                                        "steps the adaptive step control rejected and halved");
static const StatCounter kPhotonsPerLookup("photons_per_lookup", StatKind::Distribution, "photons",
                                           "photons found per photon-map lookup");
static const StatCounter kCacheLookups("cache_lookups", StatKind::Sum, "lookups",
                                       "estimates answered by the radiance, irradiance and view-direction caches");

PhotonSettings resolvePhotonSettings(const Scene& scene) {
  const RenderDesc& r = scene.settings();
  PhotonSettings s;
  const bool mediaScatter = scene.anyMediumScatters();
  const bool diffuse = scene.hasDiffuseSurfaces(), specular = scene.hasSpecularSurfaces();
  s.finalGatherRays = r.finalGatherRays;
  s.volumeDirectExplicit = r.volumeDirect == "explicit";
  s.cache = r.gatherCache;
  const bool fg = s.finalGatherRays > 0;
  // Defaults, then explicit budgets; a map the scene cannot use is never built.
  auto pick = [](const std::optional<int64_t>& v, int64_t def) { return v ? *v : def; };
  s.budget[kDirect] = diffuse && fg ? pick(r.photonsDirect, 100000) : 0;
  s.budget[kIndirect] = diffuse ? pick(r.photonsIndirect, 100000) : 0;
  s.budget[kCaustic] = diffuse && specular ? pick(r.photonsCaustic, 100000) : 0;
  s.budget[kVolume] = mediaScatter ? pick(r.photonsVolume, 200000) : 0;
  s.budget[kVolumeCaustic] = mediaScatter && specular ? pick(r.photonsVolumeCaustic, 100000) : 0;
  // Final-gather rays need single-scattered light too, which explicit mode
  // otherwise leaves to shadow rays: keep those photons in their own map.
  s.budget[kVolumeDirect] =
      mediaScatter && fg && s.volumeDirectExplicit ? std::max<int64_t>(1, s.budget[kVolume] / 2) : 0;
  s.k = r.gatherK;
  const double R = scene.lights->sceneRadius();
  const double h = scene.media.featureSize();
  s.maxRadius = r.gatherMaxRadius ? *r.gatherMaxRadius : std::max(0.03 * R, std::isfinite(h) ? 3 * h : 0.0);
  // No two points of the scene are farther apart than 2R: a larger radius
  // gathers the same photons, but 1e300 made every map one cell (knn spun).
  if (R > 0) s.maxRadius = std::min(s.maxRadius, 2 * R);
  s.resample = r.resample;
  s.adaptive = r.marchMode == "adaptive";
  s.radianceRule = r.marchRule == "radiance";
  // Steps start at 4 voxels and may shrink to half a voxel or grow to 32
  // (homogeneous media: the same with a "voxel" of 1/200 of the scene radius). Kernel-estimate noise at
  // k = 64 is ~1/sqrt(k) = 12%, so the step control needs a tolerance above
  // that or it halves on noise alone: 0.25 by default.
  const double base = std::isfinite(h) ? h : R / 200;
  s.step = r.marchStep ? *r.marchStep : 4 * base;
  s.minStep = r.marchMinStep ? *r.marchMinStep : std::min(s.step, 0.5 * base);
  s.maxStep = r.marchMaxStep ? *r.marchMaxStep : std::max(s.step, 32 * base);
  if (s.minStep > s.step) s.minStep = s.step;
  if (s.maxStep < s.step) s.maxStep = s.step;
  s.emissiveMaxStep = std::min(s.maxStep, std::max(s.step, 4 * base));
  s.tolerance = r.marchTolerance ? *r.marchTolerance : 0.25;
  s.shadowRays = r.marchShadowRays ? *r.marchShadowRays : 4;
  s.maxDepth = r.maxDepth;
  return s;
}

size_t resamplePhotons(std::vector<Photon>& photons, uint64_t seed) {
  if (photons.empty()) return 0;
  double mean = 0;
  for (const Photon& p : photons) mean += p.flux().luminance();
  mean /= double(photons.size());
  if (!(mean > 0)) return 0;
  std::vector<Photon> kept;
  kept.reserve(photons.size());
  for (size_t i = 0; i < photons.size(); ++i) {
    Photon p = photons[i];
    const double lum = p.flux().luminance();
    if (lum < mean) {
      const double q = std::max(0.0, lum) / mean;
      RNG rng(hashValues(seed, 0x7265736dULL, i));
      if (!(rng.uniform() < q)) continue;
      for (float& c : p.power) c = float(c / q);
    }
    kept.push_back(p);
  }
  const size_t removed = photons.size() - kept.size();
  photons.swap(kept);
  return removed;
}

PhotonIntegrator::PhotonIntegrator(const Scene& scene) : scene_(scene), s_(resolvePhotonSettings(scene)) {}

PhotonTraceSettings PhotonIntegrator::traceSettings(uint64_t seed) const {
  PhotonTraceSettings ts;
  ts.budget = s_.budget;
  ts.volumeDirectInGlobal = !s_.volumeDirectExplicit;
  ts.maxDepth = s_.maxDepth;
  ts.seed = seed;
  return ts;
}

void PhotonIntegrator::preprocess(int threads, bool progress) {
  const PhotonTraceSettings ts = traceSettings(scene_.settings().seed);
  PhotonTraceResult tr = tracePhotons(scene_, ts, threads);
  traceSeconds_ = tr.seconds;
  totalEmitted_ = tr.totalEmitted;
  passEmitted_ = {tr.mainEmitted, tr.mediaEmitted, tr.causticEmitted};
  emitted_ = tr.emitted;
  const auto t0 = std::chrono::steady_clock::now();
  std::array<PhotonMap, kNumMaps>& maps = strata_[0].maps;
  for (int k = 0; k < kNumMaps; ++k) {
    if (s_.resample) resampledAway_[k] = resamplePhotons(tr.photons[k], ts.seed + uint64_t(k));
    if (tr.photons[k].empty()) continue;
    // Cells near the k-NN radius keep queries cheap: start at the gather
    // radius, then rescale until a cell holds about k/2 photons (volume maps
    // fill cells as h^3, surface maps as h^2).
    const double dim = (k == kVolume || k == kVolumeCaustic || k == kVolumeDirect) ? 3.0 : 2.0;
    const double target = std::max(4.0, 0.5 * s_.k);
    double h = s_.maxRadius;
    std::vector<Photon> photons = std::move(tr.photons[k]);
    for (int iter = 0;; ++iter) {
      maps[k].build(photons, h);
      const double occupancy = double(maps[k].size()) / double(std::max<size_t>(1, maps[k].cellCount()));
      if (iter == 3 || (occupancy < 4 * target && occupancy > target / 8)) break;
      h = std::min(s_.maxRadius, h * std::pow(target / occupancy, 1.0 / dim));
      if (h == maps[k].cellSize()) break;
    }
    cellSize_[k] = maps[k].cellSize();
  }
  const auto t1 = std::chrono::steady_clock::now();
  buildSeconds_ = std::chrono::duration<double>(t1 - t0).count();
  // The volume maps vary on the kernel's scale: cache their estimate (the
  // volume caustic map in beam mode, without the support correction, as its
  // exact gathers).
  tbb::enumerable_thread_specific<std::unique_ptr<MediaContext>> contexts([&] { return scene_.media.makeContext(); });
  const VolumeRadianceCache::SupportFn support = [&](const Vec3& x, double r, double floor) {
    return kernelSupport(x, r, floor, *contexts.local());
  };
  // With volume_direct = "photons" the global map holds single scattering,
  // whose direction dependence (anisotropic phase functions) and shadow
  // edges two bands cannot carry: gather exactly then. The volume-direct map
  // only serves final-gather rays, which average it anyway.
  for (int k : {int(kVolume), int(kVolumeDirect), int(kVolumeCaustic)}) {
    if (!s_.cache || maps[k].empty() || (k == kVolume && !s_.volumeDirectExplicit)) continue;
    caches_[k].build(maps[k], s_.k, s_.maxRadius, VolumeRadianceCache::suggestSpacing(maps[k], s_.k, s_.maxRadius),
                     k == kVolumeCaustic ? VolumeRadianceCache::SupportFn() : support, k == kVolumeCaustic);
  }
  // The global surface maps are smooth too; the caustic map keeps exact
  // lookups.
  for (int k : {int(kIndirect), int(kDirect)})
    if (s_.cache && !maps[k].empty()) strata_[0].irradiance[k].build(maps[k], s_.k, s_.maxRadius);
  buildViewCaches(strata_[0]);
  cacheSeconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
}

// Pass `pass` >= 1 of a progressive render (photons/progressive.h): fresh
// photons from the pass's seed into maps of the first pass's cell sizes, no
// cached estimates (their bias would not shrink with the radius; the first
// pass's cache bias weighs 1/N in the mean), and the radius factors for
// r_i(x) = r_1(x) (r_i^d / r_1^d)^(1/d), where r_1(x) is the first pass's
// k-NN radius at x: interpolated on the first pass's volume cache lattice
// where it has one, else from a k-NN query in the first pass's maps, which
// stay as the pilot. Both are independent of this pass's photons, as the
// rule needs.
void PhotonIntegrator::beginPass(int pass, int threads) {
  if (pass <= 0) return;
  if (pass_ == 0) {
    for (int k = 0; k < kNumMaps; ++k) pilot_[k] = std::move(strata_[0].maps[k]);
    // The two-band volume caches stay, for their interpolated k-NN radius
    // only; the view and irradiance caches are rebuilt below at this pass's radius.
  }
  pass_ = pass;
  const double ratio = progressiveRadiusRatio(pass, scene_.settings().progressiveAlpha);
  radiusScale2D_ = std::sqrt(ratio);
  radiusScale3D_ = std::cbrt(ratio);
  // Emissive media: the marcher's step follows the volume kernel's radius (march).
  if (scene_.media.emissive()) emissiveScale_ = radiusScale3D_;
  // Motion blur: the pass's photons in time strata, each its own maps and
  // caches, 1/m of each budget (photons/progressive.h).
  const bool blur = scene_.media.moving() && scene_.camera->shutterOpen() != scene_.camera->shutterClose();
  const int m = blur ? progressiveTimeStrata(pass, scene_.settings().spp) : 1;
  strata_.clear();
  strata_.resize(size_t(m));
  for (int j = 0; j < m; ++j) {
    Stratum& st = strata_[size_t(j)];
    st.from = double(j) / m;
    st.to = j + 1 == m ? 1.0 : double(j + 1) / m;
    const uint64_t seed = progressivePassSeed(scene_.settings().seed, pass);
    PhotonTraceSettings ts =
        traceSettings(j > 0 ? hashValues(seed, 0x7374726174756dULL, uint64_t(j)) : seed);  // "stratum"
    for (int k = 0; k < kNumMaps; ++k) ts.budget[k] = s_.budget[k] > 0 ? (s_.budget[k] + m - 1) / m : 0;
    ts.shutterFrom = st.from;
    ts.shutterTo = st.to;
    ts.share = 1.0 / m;
    PhotonTraceResult tr = tracePhotons(scene_, ts, threads);
    traceSeconds_ += tr.seconds;
    totalEmitted_ += tr.totalEmitted;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < kNumMaps; ++k) {
      if (s_.resample) resampledAway_[k] += resamplePhotons(tr.photons[k], ts.seed + uint64_t(k));
      if (tr.photons[k].empty()) continue;
      st.maps[k].build(std::move(tr.photons[k]), cellSize_[k] > 0 ? cellSize_[k] : s_.maxRadius);
    }
    const auto t1 = std::chrono::steady_clock::now();
    buildSeconds_ += std::chrono::duration<double>(t1 - t0).count();
    buildViewCaches(st);
    for (int k : {int(kIndirect), int(kDirect)}) {
      if (s_.cache && !st.maps[k].empty())
        st.irradiance[k].build(
            st.maps[k], [this, k](const Vec3& x) { return passRadius(k, x); }, s_.maxRadius);
    }
    cacheSeconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  }
}

// Camera rays see the volume maps through view-direction caches, rebuilt
// every pass from its photons at its radius: the first pass with k-NN
// kernels at the spacing of the two-band cache (or suggestSpacing), later
// passes with r_i(q) at h_i = h_1 r_i / r_1 (photons/view_cache.h: the
// interpolated estimate's support shrinks with r_i, so its bias vanishes).
// The volume-direct map only serves final-gather rays: no view cache.
void PhotonIntegrator::buildViewCaches(Stratum& st) {
  st.views = {};
  if (!s_.cache) return;
  const std::array<PhotonMap, kNumMaps>& maps = st.maps;
  tbb::enumerable_thread_specific<std::unique_ptr<MediaContext>> contexts([&] { return scene_.media.makeContext(); });
  const ViewRadianceCache::SupportFn support = [&](const Vec3& x, double r, double floor) {
    return kernelSupport(x, r, floor, *contexts.local(), st.from, st.to);
  };
  ViewRadianceCache::Settings vs;
  vs.eye = scene_.camera->position();
  vs.k = s_.k;
  vs.maxRadius = s_.maxRadius;
  for (size_t i = 0; i < scene_.media.size(); ++i) vs.phases.push_back(&scene_.media.medium(i).phase());
  for (int k : {int(kVolume), int(kVolumeCaustic)}) {
    if (maps[k].empty()) continue;
    if (pass_ == 0)
      viewSpacing_[k] =
          !caches_[k].empty() ? caches_[k].spacing() : VolumeRadianceCache::suggestSpacing(maps[k], s_.k, s_.maxRadius);
    if (!(viewSpacing_[k] > 0)) continue;
    vs.spacing = viewSpacing_[k] * (pass_ > 0 ? radiusScale3D_ : 1.0);
    ViewRadianceCache::RadiusFn radius;
    if (pass_ > 0) radius = [this, k](const Vec3& x) { return passRadius(k, x); };
    st.views[k].build(maps[k], vs, radius, k == kVolumeCaustic ? ViewRadianceCache::SupportFn() : support);
  }
}

std::map<std::string, std::string> PhotonIntegrator::effectiveSettings() const {
  std::map<std::string, std::string> m;
  m["integrator"] = "photon";
  for (int k = 0; k < kNumMaps; ++k) m[std::string("photons.") + mapName(k)] = std::to_string(s_.budget[k]);
  m["gather.k"] = std::to_string(s_.k);
  m["gather.max_radius"] = strCat(s_.maxRadius);
  m["gather.cache"] = s_.cache ? "true" : "false";
  m["final_gather.rays"] = std::to_string(s_.finalGatherRays);
  m["resample"] = s_.resample ? "true" : "false";
  m["march.mode"] = s_.adaptive ? "adaptive" : "fixed";
  m["march.rule"] = s_.radianceRule ? "radiance" : "key";
  m["march.step"] = strCat(s_.step);
  m["march.min_step"] = strCat(s_.minStep);
  m["march.max_step"] = strCat(s_.maxStep);
  m["march.tolerance"] = strCat(s_.tolerance);
  m["march.shadow_rays"] = std::to_string(s_.shadowRays);
  m["volume_direct"] = s_.volumeDirectExplicit ? "explicit" : "photons";
  m["max_depth"] = std::to_string(s_.maxDepth);
  m["progressive.alpha"] = strCat(scene_.settings().progressiveAlpha);
  return m;
}

void PhotonIntegrator::statistics(Statistics& out) const {
  out.setInteger("photons.emitted", "photons", uint64_t(totalEmitted_), "photons emitted (all passes of tracing)");
  const char* passes[3] = {"main", "media", "caustic"};
  for (int i = 0; i < 3; ++i)
    if (passEmitted_[i] > 0)
      out.setInteger(std::string("photons.emitted.") + passes[i], "photons", uint64_t(passEmitted_[i]),
                     std::string("photons emitted by the ") + passes[i] + " tracing pass");
  // Motion blur: a pass's maps are split in time strata; the counts add up.
  size_t mem = 0;
  for (int k = 0; k < kNumMaps; ++k) {
    if (s_.budget[k] == 0) continue;
    const std::string n = mapName(k), p = "photons." + n + ".";
    size_t stored = 0, viewPoints = 0, irradiancePoints = 0;
    double viewSpacing = 0;
    for (const Stratum& st : strata_) {
      stored += st.maps[k].size();
      if (viewPoints == 0 && !st.views[k].empty()) viewSpacing = st.views[k].spacing();
      viewPoints += st.views[k].points();
      irradiancePoints += st.irradiance[k].points();
      mem += st.maps[k].memoryBytes() + st.views[k].memoryBytes() + st.irradiance[k].memoryBytes();
    }
    out.setInteger(p + "stored", "photons", stored, "photons stored in the " + n + " map");
    out.setInteger(p + "emitted", "photons", uint64_t(emitted_[k]), "photons emitted for the " + n + " map");
    out.setReal(p + "cell_size", "scene units", cellSize_[k], "cell size of the " + n + " map's index");
    if (s_.resample)
      out.setInteger(p + "resampled_away", "photons", resampledAway_[k],
                     "photons of the " + n + " map removed by resampling");
    if (!caches_[k].empty()) {
      out.setInteger(p + "cache_points", "points", caches_[k].points(),
                     "lattice points of the " + n + " map's radiance cache");
      out.setReal(p + "cache_spacing", "scene units", caches_[k].spacing(),
                  "lattice spacing of the " + n + " map's radiance cache");
      mem += caches_[k].memoryBytes();
    }
    if (viewPoints > 0) {
      out.setInteger(p + "view_cache_points", "points", viewPoints,
                     "lattice points of the " + n + " map's view-direction cache");
      out.setReal(p + "view_cache_spacing", "scene units", viewSpacing,
                  "lattice spacing of the " + n + " map's view-direction cache");
    }
    if (irradiancePoints > 0)
      out.setInteger(p + "cache_points", "points", irradiancePoints, "points of the " + n + " map's irradiance cache");
  }
  if (strata_.size() > 1)
    out.setInteger("photons.time_strata", "strata", strata_.size(),
                   "time strata of the shutter in the last photon pass (motion blur)");
  out.setInteger("photons.memory_bytes", "bytes", mem, "memory of the photon maps and caches");
  out.setReal("photons.trace_seconds", "s", traceSeconds_, "time tracing photons", false);
  out.setReal("photons.build_seconds", "s", buildSeconds_, "time building the photon maps", false);
  if (s_.cache) out.setReal("photons.cache_seconds", "s", cacheSeconds_, "time building the caches", false);
}

// Photons exist only where the medium scatters, so near its edge part of
// the gather ball can hold none whatever the light there: dividing by the
// whole ball darkens the edge (the visible layer of a cloud). The estimate
// divides by the support's measure in the ball and weighs photons by the
// boundary fit (photons/kernel_support.h), measured at the fixed points of
// KernelSupport::unitBallPoints: a point's weight is 0 where the medium does
// not scatter and min(1, sigma_s / floor) below the weight caps' floor.
// The boundary fit is off: in the furnace (a box of medium under a uniform
// sky, 4000 photons a pass, kernels large against the box) it failed
// Progressive.FurnaceConverges: isotropic exact-gather error 0.298 / 0.190 /
// 0.129 at 1 / 4 / 16 passes (x0.434, the rate allows 0.425; without the
// fit 0.311 / 0.190 / 0.122, x0.39), and with the caches HG 0.9's mean at 16
// passes was 1.047 (1.012 without): the 128-point moment quadrature leaves
// a fixed-pattern error at every boundary that does not fall at the
// variance rate. On the soft-edged bias_check scenes it moved nothing
// (docs/status.md, issue 11, session 9). The support's weight follows the
// caps either way (photons/kernel_support.h).
constexpr bool kBoundaryFit = false;

KernelSupport PhotonIntegrator::kernelSupport(const Vec3& x, double r, double floor, MediaContext& ctx, double from,
                                              double to) const {
  constexpr int kN = KernelSupport::kPoints;
  // Motion blur: the maps hold photons from their stratum [from, to) of the
  // shutter, so the support is the ball's space-time fraction inside the
  // medium, point j of a set of N seen at the stratified time
  // from + (to - from) (13 j mod N + 1/2) / N (13 coprime to N: the points
  // run outwards, their times do not; the lookups' own time is put back after).
  const double open = scene_.camera->shutterOpen(), close = scene_.camera->shutterClose();
  const bool blur = open != close;
  const double time = ctx.time;
  const KernelSupport sup = KernelSupport::at(x, r, kBoundaryFit, [&](int i, const Vec3& y) {
    if (blur) {  // the first look's points, then the fit's, each set stratified over the stratum
      const int n = i < kN ? kN : KernelSupport::kFitPoints, j = i < kN ? i : i - kN;
      scene_.media.setTime(ctx, open + (close - open) * (from + (to - from) * ((13 * j % n + 0.5) / n)));
    }
    RGB sa, ss;
    scene_.media.coefficients(y, ctx, &sa, &ss);
    const double s = ss.maxComponent() > 0 ? ss.luminance() : 0.0;
    return KernelSupport::weight(s, floor);
  });
  if (blur) scene_.media.setTime(ctx, time);
  return sup;
}

// When the k-th photon sets the radius it sits on the kernel's boundary, and
// k / (volume) overestimates the density by k / (k - 1): scale it out.
double PhotonIntegrator::kernelScale(size_t found) const {
  return PhotonKernel::boundaryFactor(found, s_.k, pass_ > 0);  // later progressive passes: a fixed radius
}

double PhotonIntegrator::passRadius(int kind, const Vec3& x) const {
  const bool volume = kind == kVolume || kind == kVolumeCaustic || kind == kVolumeDirect;
  double r = s_.maxRadius, r1 = 0;
  if (volume && caches_[kind].evalRadius(x, &r1)) {
    r = r1;  // r_1(x) interpolated on the first pass's lattice (where it is smooth enough)
  } else if (!pilot_[kind].empty()) {
    thread_local Neighbors nb;
    pilot_[kind].knn(x, s_.k, s_.maxRadius, &nb);
    if (int(nb.size()) >= s_.k) r = std::sqrt(double(nb.dist2.back()));
  }
  return r * (volume ? radiusScale3D_ : radiusScale2D_);
}

const PhotonIntegrator::Stratum& PhotonIntegrator::stratumAt(const MediaContext& ctx) const {
  if (strata_.size() == 1) return strata_[0];
  const double open = scene_.camera->shutterOpen(), close = scene_.camera->shutterClose();
  const double u = (ctx.time - open) / (close - open);
  const int m = int(strata_.size());
  return strata_[size_t(std::clamp(int(std::floor(u * m)), 0, m - 1))];
}

const Neighbors* PhotonIntegrator::gather(int kind, const PhotonMap& map, const Vec3& x, ThreadState& ts,
                                          double* r2) const {
  if (map.empty()) return nullptr;
  thread_local Neighbors nb;
  if (pass_ > 0) {  // progressive pass: r_i(x) = r_1(x) x the pass's factor
    const double r = passRadius(kind, x);
    map.radius(x, r, &nb);
    ts.stats.sample(kPhotonsPerLookup, nb.size());
    *r2 = r * r;
    return nb.size() > 0 && *r2 > 0 ? &nb : nullptr;
  }
  map.knn(x, s_.k, s_.maxRadius, &nb);
  ts.stats.sample(kPhotonsPerLookup, nb.size());
  if (nb.size() == 0) return nullptr;
  // With fewer than k photons inside max_radius the kernel is the whole ball.
  *r2 = PhotonKernel::knnRadius2(nb.size(), s_.k, double(nb.dist2.back()), s_.maxRadius);
  return *r2 > 0 ? &nb : nullptr;
}

RGB PhotonIntegrator::volumeEstimate(int kind, const Vec3& x, const Vec3& d, const PhaseFunction& ph, const RGB& sigmaS,
                                     ThreadState& ts) const {
  const Stratum& st = stratumAt(*ts.media);
  RGB cached;
  if (!st.views[kind].empty() && st.views[kind].eval(x, -d, ph, &cached)) {  // camera rays, every pass
    ts.stats.add(kCacheLookups);
    return sigmaS * cached;
  }
  if (pass_ == 0 && !caches_[kind].empty() && caches_[kind].eval(x, -d, ph, &cached)) {
    ts.stats.add(kCacheLookups);
    return sigmaS * cached;
  }
  const PhotonMap& map = st.maps[kind];
  double r2 = 0;
  const Neighbors* found = gather(kind, map, x, ts, &r2);
  if (!found) return RGB(0.0);
  const Neighbors& nb = *found;
  thread_local std::vector<float> scratch, caps;
  double floor = 0;
  volumeWeightCaps(map, nb, scratch, &caps, &floor);
  const KernelSupport sup =
      kind == kVolumeCaustic ? KernelSupport() : kernelSupport(x, std::sqrt(r2), floor, *ts.media, st.from, st.to);
  RGB sum(0.0);
  for (size_t i = 0; i < nb.size(); ++i) {
    const Photon& p = map[nb.index[i]];
    sum += p.flux() * (caps[i] * sup.factor(p.position() - x) * ph.eval(dot(p.direction(), -d)));
  }
  for (int c = 0; c < 3; ++c) sum[c] = std::max(0.0, sum[c]);  // the boundary fit's negative factors, by noise
  return sigmaS * sum * PhotonKernel::ball(kernelScale(nb.size()), r2, sup.measure);
}

RGB PhotonIntegrator::surfaceEstimate(int kind, const Vec3& x, const Vec3& ng, const Vec3& wo, const RGB& albedo,
                                      ThreadState& ts) const {
  const Stratum& st = stratumAt(*ts.media);
  const SurfaceIrradianceCache& irradiance = st.irradiance[kind];
  const double side = dot(wo, ng);
  RGB E;
  if (!irradiance.empty()) {
    if (irradiance.eval(x, side < 0 ? -ng : ng, &E)) {
      ts.stats.add(kCacheLookups);
      return albedo * E * kInvPi;
    }
    // The exact gather without the cache's points (photons/irradiance_cache.cpp, gatherRest).
    size_t found = 0;
    E = irradiance.gatherRest(x, ng, side, pass_ > 0 ? passRadius(kind, x) : 0.0, &found);
    ts.stats.sample(kPhotonsPerLookup, found);
    return albedo * E * kInvPi;
  }
  const PhotonMap& map = st.maps[kind];
  double r2 = 0;
  const Neighbors* found = gather(kind, map, x, ts, &r2);
  if (!found) return RGB(0.0);
  const Neighbors& nb = *found;
  RGB sum(0.0);
  for (size_t i = 0; i < nb.size(); ++i) {
    const Photon& p = map[nb.index[i]];
    if (dot(p.direction(), ng) * side < 0) sum += p.flux();  // arrived on the viewer's side
  }
  return albedo * sum * PhotonKernel::disc(kernelScale(nb.size()) * kInvPi, r2);
}

static void draw2D(RNG& rng, PathSamples* samples, double* u1, double* u2) {
  if (samples) {
    samples->get2D(u1, u2);
  } else {
    *u1 = rng.uniform();
    *u2 = rng.uniform();
  }
}

// Direct light: with few lights, one sample of each (no selection noise);
// otherwise one light chosen by power. A constant environment is sampled by
// the cosine lobe at surfaces and by the phase function in media, which
// leaves only visibility to chance.
template <class F>
RGB overLights(const Lights& lights, RNG& rng, const F& one) {
  constexpr size_t kSampleAllLights = 8;
  if (lights.describedLights() <= kSampleAllLights) {  // not the emissive media's volume light
    RGB sum(0.0);
    for (size_t li = 0; li < lights.describedLights(); ++li)
      if (lights.selectionProbability(int(li)) > 0) sum += one(int(li), 1.0);
    return sum;
  }
  const int li = lights.select(rng.uniform());
  const double sel = lights.selectionProbability(li);
  return sel > 0 ? one(li, 1.0 / sel) : RGB(0.0);
}

RGB PhotonIntegrator::directSurface(const Vec3& p, const Vec3& wo, const Vec3& ns, const Vec3& ng, const Material& m,
                                    RNG& rng, ThreadState& ts, PathSamples* samples) const {
  const Lights& lights = *scene_.lights;
  auto one = [&](int li, double scale) -> RGB {
    double u1, u2;
    draw2D(rng, samples, &u1, &u2);
    LightSample ls;
    if (li == lights.environmentIndex()) {
      BSDFSample bs;
      if (!m.sample(wo, ns, ng, 0.5, u1, u2, TransportMode::Radiance, &bs)) return RGB(0.0);
      ls.wi = bs.wi;
      ls.Li = lights.environmentRadiance();
      ls.light = li;
      const RGB Tr = shadowTransmittance(scene_, offsetRayOrigin(p, ng, ls.wi), p, ls, rng, ts);
      return bs.weight * ls.Li * Tr * scale;
    }
    if (!lights.sampleLight(li, p, u1, u2, &ls)) return RGB(0.0);
    const RGB f = m.eval(wo, ls.wi, ns, ng);
    if (f.isBlack()) return RGB(0.0);
    const RGB Tr = shadowTransmittance(scene_, offsetRayOrigin(p, ng, ls.wi), p, ls, rng, ts);
    return f * ls.Li * Tr * (scale / ls.pdf);
  };
  return overLights(lights, rng, one);
}

RGB PhotonIntegrator::directMedium(const Vec3& p, const Vec3& d, const PhaseFunction& ph, const RGB& sigmaS, RNG& rng,
                                   ThreadState& ts, PathSamples* samples) const {
  const Lights& lights = *scene_.lights;
  auto one = [&](int li, double scale) -> RGB {
    double u1, u2;
    draw2D(rng, samples, &u1, &u2);
    LightSample ls;
    if (li == lights.environmentIndex()) {
      // p(cos t) with cos t = dot(wi, d): sampling it as the scattered
      // direction gives wi with weight 1.
      ls.wi = ph.sample(d, u1, u2, nullptr);
      ls.Li = lights.environmentRadiance();
      ls.light = li;
      return sigmaS * ls.Li * shadowTransmittance(scene_, p, p, ls, rng, ts) * scale;
    }
    if (!lights.sampleLight(li, p, u1, u2, &ls)) return RGB(0.0);
    const double f = ph.eval(dot(ls.wi, d));
    if (f <= 0) return RGB(0.0);
    return sigmaS * ls.Li * shadowTransmittance(scene_, p, p, ls, rng, ts) * (f * scale / ls.pdf);
  };
  return overLights(lights, rng, one);
}

// The "radiance" step rule's increment: the step's in-scattering with the
// shadow rays' part replaced by the lights' unoccluded proxy (smooth), as
// S (1 - e^{-sigma_t h}) / sigma_t.
static RGB marchRuleStep(const RGB& S, const RGB& sigmaS, double proxy, const RGB& sigmaT, double hs,
                         bool explicitDirect) {
  const RGB src = explicitDirect ? S + sigmaS * (kInv4Pi * proxy) : S;
  RGB w;
  for (int c = 0; c < 3; ++c) {
    const double tau = sigmaT[c] * hs;
    w[c] = tau > 1e-8 ? (1 - std::exp(-tau)) / sigmaT[c] : hs;
  }
  return src * w;
}

// Largest optical depth (channel mean) of one adaptive step of a medium
// without emission, above the minimum step (march below).
constexpr double kMaxStepDepth = 0.5;

RGB PhotonIntegrator::march(const Ray& r, double tMax, bool explicitDirect, bool gatherRay, RNG& rng, ThreadState& ts,
                            RGB* Tout, MarchParts* parts, PathSamples* samples) const {
  const MediaSystem& media = scene_.media;
  RGB T(1.0), L(0.0), Lind(0.0), Lcau(0.0);
  *Tout = T;
  if (media.empty()) return L;
  uint64_t steps = 0;
  MajorantIterator it(media, r, tMax, *ts.media);
  MajorantSegment seg;
  thread_local std::vector<DirectStep> directSteps;
  directSteps.clear();
  const bool emissive = media.emissive();
  // Emissive media: steps stay at most the default step. The step closed
  // forms telescope to eps / sigma_t (1 - exp(-sigma_t tau_hat)) along a
  // ray, with tau_hat the grid's unbiased but random optical depth, whose
  // convexity costs ~ -sigma_t^2 Var(tau_hat) / 2: with steps grown to 32
  // voxels an emitting slab of optical depth 1 read 2.3% low.
  // And they are not adaptive: the step control halves on the values it
  // sees, which makes the midpoint rule biased for the line integral of eps
  // (1.65% low through the layers of tests/test_emission_march.cpp), while
  // one fixed grid of random phase is unbiased for it, whatever eps. The
  // step shrinks with the progressive passes as the kernel radius does
  // (emissiveScale_), so its second-order bias vanishes with them.
  const double hE = s_.emissiveMaxStep * emissiveScale_;
  const double h0 = emissive    ? (gatherRay ? hE : std::min(s_.step * emissiveScale_, hE))
                    : gatherRay ? s_.maxStep
                                : s_.step;
  bool first = true;
  double h = h0;
  MarchStepRule rule(s_.tolerance, s_.minStep, s_.maxStep);
  RGB Lrule(0.0);  // "radiance" rule: the accumulated radiance, shadow rays by their proxy
  // Emissive media: one step grid of random phase along the whole ray,
  // carried over the majorant pieces and the gaps between them; tGrid is
  // the end of its open step, hGrid that step's length. (Restarting the
  // grid at every piece's t0, as for media without emission, made the
  // midpoint rule deterministic on every piece after the first: 11% high
  // through a thin slab at a long step, 9% on final-gather rays.)
  // sigma_a, sigma_s at ray parameters the steps share (a step's end is the
  // next one's start; a halved step's end was the midpoint before).
  struct Sigma {
    double t = kInfinity;
    RGB sa, ss;
  } sigmaCache[4];
  int sigmaNext = 0;
  auto sigmaAt = [&](double tq, RGB* sa, RGB* ss) {
    for (const Sigma& c : sigmaCache)
      if (c.t == tq) {
        *sa = c.sa, *ss = c.ss;
        return;
      }
    media.coefficients(r.at(tq), *ts.media, sa, ss);
    sigmaCache[sigmaNext] = {tq, *sa, *ss};
    sigmaNext = (sigmaNext + 1) % 4;
  };
  double tGrid = 0, hGrid = h;
  while (it.next(&seg)) {
    double t = seg.t0;
    double firstStep = 0, firstSpan = 0;  // emissive media: the piece [t0, tGrid] of the open step
    if (emissive) {
      if (first) {
        tGrid = seg.t0 + rng.uniform() * h;
        hGrid = h;
        first = false;
      } else if (tGrid < seg.t0) {  // whole steps over the gap
        tGrid += std::ceil((seg.t0 - tGrid) / hGrid) * hGrid;
      }
      firstStep = std::max(0.0, tGrid - seg.t0);
      firstSpan = hGrid;
    }
    // Media without emission start their steps at the piece's start: each
    // step's point is drawn inside it (expPoint below), which needs no
    // jittered grid. The jittered start this replaced (t0 + u h) left
    // [t0, t0 + u h] out of the integral, where a ray enters a dense medium
    // the brightest part: single scattering in a homogeneous cube of
    // sigma_t 100 read 0.0086 against the closed form 0.118.
    while (t < seg.t1) {
      // h is the nominal step; the segment end may truncate this one step
      // without shrinking the next.
      double hs = std::min(h, seg.t1 - t);
      // hw: the length the point stands for (hs but for the grid's cut steps); tm: where the point is.
      double hw = -1, tm = -1;
      if (firstStep > 0) {
        // The piece [t0, tGrid] of the open step [tGrid - span, tGrid]: the
        // step's midpoint stands for the whole span when it lies on this
        // piece; otherwise an earlier piece (or a gap) had it, or a later
        // one will. So the midpoint rule with the grid's random phase stays
        // unbiased for the line integral of eps (the piece's own midpoint
        // weighted points up to twice: an emitting slab read 0.7% high).
        const double m = tGrid - 0.5 * firstSpan;
        hs = std::min(firstStep, seg.t1 - t);
        firstStep = 0;
        if (!(m >= t && m < seg.t1)) {
          t += hs;
          continue;
        }
        hw = firstSpan;
        tm = m;
      } else if (emissive && t + h > seg.t1) {
        // The step [t, t + h] runs past the piece's end: counted here if its
        // midpoint is on the piece, else by the next piece (or a gap).
        tGrid = t + h;
        hGrid = h;
        if (t + 0.5 * h >= seg.t1) {
          t = seg.t1;
          continue;
        }
        hw = h;
        tm = t + 0.5 * h;
      }
      if (hw < 0 && !(hs > 1e-12 * (1 + std::abs(t)))) break;
      MarchPoint mp;
      bool halved = false;
      // Media without emission: the step's point is drawn from its
      // transmittance (integrators/march_step.h; one u per step, kept when
      // the step halves).
      const bool expPoint = !emissive && hw < 0;
      const double uPoint = expPoint ? rng.uniform() : 0.5;
      MarchStep step;
      RGB pointWeight(0.0);
      double tPoint = 0, midKey = 0;
      for (;;) {
        tPoint = tm >= 0 ? tm : t + 0.5 * hs;
        if (expPoint) {
          RGB sa, ss;
          step.h = hs;
          sigmaAt(t, &sa, &ss);
          step.s0 = sa + ss;
          sigmaAt(t + 0.5 * hs, &sa, &ss);
          step.sm = sa + ss;
          // The step control's key at the midpoint, from the medium and the
          // lights' proxy: not from the drawn point's photon estimate, or
          // accepting a step would depend on the value drawn (halving on a
          // bright draw read the lit layer of a dense ball 13% dark).
          midKey =
              step.sm.average() +
              (explicitDirect ? ss.luminance() * kInv4Pi * scene_.lights->unoccludedProxy(r.at(t + 0.5 * hs)) : 0.0);
          sigmaAt(t + hs, &sa, &ss);
          step.s1 = sa + ss;
          // A step holding more than kMaxStepDepth of optical depth whose
          // three looks at sigma_t differ (by more than the tolerance)
          // halves first, down to the minimum step: its sigma_t model
          // (linear on each half) misses a face or ramp inside it, and the
          // point drawn from the model stands at the wrong depth (where the
          // looks agree the model is exact for a homogeneous stretch). The
          // key rule never judges a ray's first step: single scattering of
          // a slab of voxels one mean free path thick read +22% at the
          // default 4-voxel steps (tests/test_march_step.cpp).
          const double a0 = step.s0.average(), am = step.sm.average(), a1 = step.s1.average();
          const double lo = std::min({a0, am, a1}), hi = std::max({a0, am, a1});
          if (s_.adaptive && (a0 + 2 * am + a1) * hs * 0.25 > kMaxStepDepth && hi - lo > s_.tolerance * hi &&
              hs > s_.minStep * 1.0000001) {
            ts.stats.add(kMarchHalvings);
            hs = rule.halve(hs);
            halved = true;
            continue;
          }
          // The key needs no gather: a rejected step halves before any
          // photon lookup, and the accepted one gathers once.
          if (!s_.radianceRule && s_.adaptive && !rule.accept(midKey, hs)) {
            ts.stats.add(kMarchHalvings);
            hs = rule.halve(hs);
            halved = true;
            continue;
          }
          tPoint = t + step.sample(uPoint, &pointWeight);
        }
        mp = marchPoint(r, tPoint, explicitDirect, gatherRay, emissive, ts);
        if (expPoint) mp.key = midKey;
        if (s_.radianceRule)
          mp.key = (Lrule + T * marchRuleStep(mp.S, mp.sigmaS, mp.proxy, mp.sigmaA + mp.sigmaS, hs, explicitDirect))
                       .luminance();
        // A jittered piece's point is fixed (tm, weight hw): never halved.
        if (!s_.adaptive || emissive || hw > 0 || rule.accept(mp.key, hs)) break;
        // Halve until the change from the previous point is within tolerance.
        ts.stats.add(kMarchHalvings);
        hs = rule.halve(hs);
        halved = true;
      }
      const Vec3& x = mp.x;
      const RGB &sigmaA = mp.sigmaA, &sigmaS = mp.sigmaS, &Sc = mp.Sc, &eps = mp.eps;
      RGB S = mp.S;
      const PhaseFunction* ph = mp.ph;
      const double key = mp.key, proxy = mp.proxy;
      if (s_.adaptive && !emissive) h = rule.next(key, hs, halved, h);
      if (s_.radianceRule) Lrule += T * marchRuleStep(S, sigmaS, proxy, sigmaA + sigmaS, hs, explicitDirect);
      // Exact integral of a constant source over the step: S (1 - e^{-sigma_t h}) / sigma_t;
      // with the point drawn from the step's transmittance (expPoint),
      // e^{-tau_c(s)} / p(s) and the modelled e^{-tau_c(h)}.
      const RGB sigmaT = sigmaA + sigmaS;
      const double hi = hw > 0 ? hw : hs;  // the length integrated over
      RGB stepT, w;
      for (int c = 0; c < 3; ++c) {
        const double tau = sigmaT[c] * hi;
        stepT[c] = std::exp(-tau);
        w[c] = tau > 1e-8 ? (1 - stepT[c]) / sigmaT[c] : hi;
      }
      if (expPoint) {
        stepT = step.transmittance();
        w = pointWeight;
      }
      RGB Sd(0.0);
      if (explicitDirect && sigmaS.maxComponent() > 0) {
        if (s_.shadowRays == 0)
          Sd = directMedium(x, r.d, *ph, sigmaS, rng, ts);
        else
          directSteps.push_back({x, ph, sigmaS, T * w, proxy, 0.0});  // placed after the march
      }
      // The maps' part (S before Sd) is summed apart: view-cache lookups may
      // be slightly negative (photons/view_cache.h), and only the ray's
      // total of them is clamped, below.
      Lind += T * (S - Sc) * w;
      Lcau += T * Sc * w;
      L += T * Sd * w;
      if (emissive) {
        // Emission over the step, as for the source: eps (1 - e^{-sigma_t h}) / sigma_t.
        L += T * eps * w;
        if (parts) parts->emission += T * eps * w;
      }
      if (parts) {
        parts->direct += T * Sd * w;
        parts->depthSum += (t + 0.5 * hs) * (T - T * stepT).average();
      }
      T *= stepT;
      t += hs;
      if (emissive && hw < 0) tGrid = t, hGrid = hs;  // a whole step closes the grid's step at t
      ++steps;
      if (T.maxComponent() < 1e-4) {  // opaque: Russian roulette on the rest
        if (rng.uniform() < 0.5) {
          T = RGB(0.0);
          break;
        }
        T *= 2.0;
      }
    }
    if (T.isBlack()) break;
  }
  if (!directSteps.empty()) {
    placeShadowRays(directSteps, r, rng, ts, samples, &L, parts);
    directSteps.clear();
  }
  // A ray's photon-map radiance is a sum of many lookups: it is negative only
  // where the maps' noise rules (a few photons), and then counts as none.
  for (RGB* part : {&Lind, &Lcau}) *part = RGB(std::max(0.0, part->r), std::max(0.0, part->g), std::max(0.0, part->b));
  L += Lind + Lcau;
  if (parts) parts->indirect += Lind, parts->caustic += Lcau;
  ts.stats.sample(kMarchSteps, steps);
  *Tout = T;
  return L;
}

PhotonIntegrator::MarchPoint PhotonIntegrator::marchPoint(const Ray& r, double tPoint, bool explicitDirect,
                                                          bool gatherRay, bool emissive, ThreadState& ts) const {
  const MediaSystem& media = scene_.media;
  MarchPoint p;
  p.x = r.at(tPoint);
  const Vec3& x = p.x;
  media.coefficients(x, *ts.media, &p.sigmaA, &p.sigmaS);
  p.ph = &media.phaseAt(x, *ts.media);
  // Photon-based in-scattering at x: what the step control looks at, as it
  // is smooth (shadow-ray estimates are noisy and would force tiny steps).
  if (p.sigmaS.maxComponent() > 0) {
    p.Sc = volumeEstimate(kVolumeCaustic, x, r.d, *p.ph, p.sigmaS, ts);
    p.S = volumeEstimate(kVolume, x, r.d, *p.ph, p.sigmaS, ts) + p.Sc;
    if (gatherRay) p.S += volumeEstimate(kVolumeDirect, x, r.d, *p.ph, p.sigmaS, ts);  // empty unless explicit + FG
  }
  p.key = p.S.luminance() + (p.sigmaA + p.sigmaS).average();
  if (emissive) {  // format 1.1: the step control sees the emission too
    p.eps = media.emission(x, *ts.media);
    p.key += p.eps.luminance();
  }
  if (explicitDirect) {
    p.proxy = scene_.lights->unoccludedProxy(x);
    p.key += p.sigmaS.luminance() * kInv4Pi * p.proxy;
  }
  return p;
}

// Single scattering from shadow_rays shadow rays per ray, at steps drawn
// (stratified) from a defensive mixture: half in proportion to T w sigma_s,
// half to that times the lights' visibility-free proxy (which sees 1/r^2
// near lights but can be 0 where light still arrives). An unbiased
// estimate of the one-per-step sum; adds to *L (and parts->direct).
void PhotonIntegrator::placeShadowRays(std::vector<DirectStep>& steps, const Ray& r, RNG& rng, ThreadState& ts,
                                       PathSamples* samples, RGB* L, MarchParts* parts) const {
  double t1 = 0, t2 = 0;
  for (DirectStep& ds : steps) {
    ds.imp = (ds.Tw * ds.sigmaS).luminance();
    t1 += ds.imp;
    t2 += ds.imp * ds.proxy;
  }
  const int M = s_.shadowRays;
  auto pdf = [&](const DirectStep& ds) {
    return t2 > 0 ? 0.5 * ds.imp / t1 + 0.5 * ds.imp * ds.proxy / t2 : ds.imp / t1;
  };
  size_t i = 0;
  double cum = t1 > 0 ? pdf(steps[0]) : 0;
  const double u0 = rng.uniform();
  for (int j = 0; j < M && t1 > 0; ++j) {
    const double u = (j + u0) / M;
    while (cum <= u && i + 1 < steps.size()) cum += pdf(steps[++i]);
    const DirectStep& ds = steps[i];
    const double p = pdf(ds);
    if (!(p > 0)) continue;
    const RGB Ld = ds.Tw * directMedium(ds.x, r.d, *ds.ph, ds.sigmaS, rng, ts, samples) / (M * p);
    *L += Ld;
    if (parts) parts->direct += Ld;
  }
}

RGB PhotonIntegrator::finalGather(const Vec3& p, const Vec3& ns, const Vec3& ng, const Vec3& wo, const Material& m,
                                  RNG& rng, ThreadState& ts) const {
  RGB sum(0.0);
  const int n = s_.finalGatherRays;
  for (int i = 0; i < n; ++i) {
    BSDFSample bs;
    const double uc = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    if (!m.sample(wo, ns, ng, uc, u1, u2, TransportMode::Radiance, &bs)) continue;
    RGB beta = bs.weight;  // albedo (cosine sampling)
    Ray ray{offsetRayOrigin(p, ng, bs.wi), bs.wi};
    for (int bounce = 0; bounce < 4; ++bounce) {
      SurfaceHit hit;
      ts.stats.add(kStatRays);
      const bool hitSurface = scene_.geometry->intersect(ray, kInfinity, &hit);
      RGB T;
      sum += beta * march(ray, hitSurface ? hit.t : kInfinity, false, true, rng, ts, &T);
      beta *= T;
      // Lights and the sky seen by gather rays are direct light, done explicitly.
      if (!hitSurface || hit.light >= 0 || beta.isBlack()) break;
      const Material& m2 = scene_.material(hit.material);
      if (!m2.isSpecular()) {
        const Vec3 wo2 = -ray.d;
        RGB Ls = surfaceEstimate(kIndirect, hit.p, hit.ng, wo2, m2.albedo(), ts) +
                 surfaceEstimate(kCaustic, hit.p, hit.ng, wo2, m2.albedo(), ts);
        Ls += s_.budget[kDirect] > 0 ? surfaceEstimate(kDirect, hit.p, hit.ng, wo2, m2.albedo(), ts)
                                     : directSurface(hit.p, wo2, hit.ns, hit.ng, m2, rng, ts);
        sum += beta * Ls;
        break;
      }
      BSDFSample b2;
      const double a = rng.uniform(), b = rng.uniform(), c = rng.uniform();
      if (!m2.sample(-ray.d, hit.ns, hit.ng, a, b, c, TransportMode::Radiance, &b2)) break;
      beta *= b2.weight;
      ray = Ray{offsetRayOrigin(hit.p, hit.ng, b2.wi), b2.wi};
    }
  }
  return n > 0 ? sum / double(n) : sum;
}

RadianceSample PhotonIntegrator::Li(const Ray& cameraRay, PathSamples& samples, RNG& rng, ThreadState& ts) const {
  const Lights& lights = *scene_.lights;
  RadianceSample out;
  RGB beta(1.0);
  Ray ray = cameraRay;
  ts.stats.add(kStatCameraPaths);
  // The camera path only follows specular surfaces, so every contribution
  // is at its first non-specular event: the passes follow the estimates.
  for (int depth = 0;; ++depth) {
    SurfaceHit hit;
    ts.stats.add(kStatRays);
    const bool hitSurface = scene_.geometry->intersect(ray, kInfinity, &hit);
    RGB T;
    MarchParts mp;
    march(ray, hitSurface ? hit.t : kInfinity, s_.volumeDirectExplicit, false, rng, ts, &T, &mp, &samples);
    out.add(kPassVolumeDirect, beta * mp.direct);
    out.add(kPassVolumeIndirect, beta * mp.indirect);
    out.add(kPassCaustics, beta * mp.caustic);
    out.add(kPassEmission, beta * mp.emission);
    if (depth == 0) {
      out.alpha = hitSurface ? 1.0 : 1.0 - T.average();
      const double interact = 1 - T.average();
      if (hitSurface)
        out.depth = mp.depthSum + T.average() * hit.t;
      else if (interact > 1e-6)
        out.depth = mp.depthSum / interact;
    }
    beta *= T;
    if (beta.isBlack()) break;
    if (!hitSurface) {
      if (lights.hasEnvironment()) out.add(kPassEmission, beta * lights.environmentRadiance());
      break;
    }
    if (hit.light >= 0) {
      out.add(kPassEmission, beta * lights.quadEmission(hit.light, ray.d));
      break;
    }
    if (depth >= s_.maxDepth) break;
    const Material& m = scene_.material(hit.material);
    const Vec3 wo = -ray.d;
    if (!m.isSpecular()) {
      out.add(kPassSurfaceDirect, beta * directSurface(hit.p, wo, hit.ns, hit.ng, m, rng, ts, &samples));
      out.add(kPassCaustics, beta * surfaceEstimate(kCaustic, hit.p, hit.ng, wo, m.albedo(), ts));
      out.add(kPassSurfaceIndirect,
              beta * (s_.finalGatherRays > 0 ? finalGather(hit.p, hit.ns, hit.ng, wo, m, rng, ts)
                                             : surfaceEstimate(kIndirect, hit.p, hit.ng, wo, m.albedo(), ts)));
      break;
    }
    // Specular surfaces are followed (one Fresnel-chosen branch per sample).
    BSDFSample bs;
    const double uc = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    if (!m.sample(wo, hit.ns, hit.ng, uc, u1, u2, TransportMode::Radiance, &bs)) break;
    beta *= bs.weight;
    ray = Ray{offsetRayOrigin(hit.p, hit.ng, bs.wi), bs.wi};
  }
  return out;
}

}  // namespace murk
