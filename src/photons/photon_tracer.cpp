#include "photons/photon_tracer.h"

#include <algorithm>
#include <chrono>

#include <tbb/parallel_for.h>

#include "core/interrupt.h"
#include "core/rng.h"
#include "materials/bsdf.h"
#include "world/scene.h"

namespace murk {

const char* mapName(int kind) {
  static const char* names[kNumMaps] = {"direct", "indirect", "caustic", "volume", "volume_caustic", "volume_direct"};
  return names[kind];
}

namespace {

struct Stored {
  int map;
  Photon photon;  // flux not yet divided by n_i
};

Photon makePhoton(const Vec3& p, const RGB& flux, const Vec3& d, double sigma = 0) {
  Photon ph;
  ph.sigma = float(sigma);
  for (int i = 0; i < 3; ++i) {
    ph.p[i] = float(p[i]);
    ph.power[i] = float(flux[i]);
    ph.dir[i] = float(d[i]);
  }
  return ph;
}

Photon surfacePhoton(const SurfaceHit& hit, const RGB& flux, const Vec3& d) {
  Photon ph = makePhoton(hit.p, flux, d);
  ph.normal = encodeOctahedral(hit.ng);
  return ph;
}

// One pass of photon tracing. Emission is split into disjoint strata, each
// its own estimator with its own emission count: the media pass takes the
// emissions of the lights outside the media (Lights::Aimed; not the
// emissive media's volume light) whose first ray meets a medium's bounding
// sphere, the main pass everything else (it drops the media pass's
// emissions at once), and the caustic pass owns the caustic maps for all
// emissions (of every light whose photons can reach them, tracePhotons).
struct Pass {
  enum Kind { kMain, kMedia, kCaustic } kind = kMain;
  const std::vector<BoundingSphere>* targets = nullptr;  // media / caustic: where emission aims
  Lights::Aimed aimed = Lights::Aimed::kAllLights;       // and which lights aim
  const std::vector<BoundingSphere>* exclude = nullptr;  // main: the media pass's stratum
  std::array<bool, kNumMaps> store{};                    // maps this pass contributes to
  std::array<bool, kNumMaps> driver{};                   // the pass ends when these are full (or at the cap)
};

// The state of one photon path between the steps of tracePath.
struct PhotonPath {
  RGB flux;         // the photon's flux now
  RGB emittedFlux;  // and as it left the emitter
  SpectralMIS spectral;
  Ray ray;
  int hero = 0;
  int depth = 0;
  bool scatteredOnly = false;  // from a light whose emission is seen directly (Light::photonsScatteredOnly)
  // Whether a diffuse or volume event came before (the map routing), and
  // whether a specular bounce came before the first of them.
  bool diffuseOrVolume = false, specular = false;
};

// Emission: every light, the emissive media's volume light too, chosen by
// power (Lights::emitPhoton); the targeted passes aim their set of lights
// (Lights::emitTowards: the seed report's caustic photons, "shot to specular
// objects intentionally", directions or, for lights at infinity, positions
// drawn towards the bounding spheres of the specular shapes or of the
// media, the flux divided by that pdf, so the maps fill without waste).
// False: nothing is emitted (or the main pass drops the media pass's
// emission: one of a light outside the media whose ray meets a target).
bool emitPhotonRay(const Scene& scene, const Pass& pass, RNG& rng, MediaContext& mctx, PhotonRay* pr) {
  if (pass.targets) return scene.lights->emitTowards(*pass.targets, pass.aimed, rng, mctx, pr);
  const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform(), u4 = rng.uniform();
  if (!scene.lights->emitPhoton(u0, u1, u2, u3, u4, rng, mctx, pr)) return false;
  const Light& light = scene.lights->light(size_t(pr->light));
  if (pass.exclude && light.canAim() && !light.isVolume() && rayMeetsAny(*pass.exclude, pr->ray))
    return false;  // the media pass's emission
  return true;
}

// A real collision in a medium at ray.at(t): stores the volume photon in
// the map its history selects, then scatters by the phase function. False
// ends the path (max_depth; the caustic pass after its first event).
bool scatterPhotonInMedium(const Scene& scene, const PhotonTraceSettings& s, const Pass& pass, const FreeFlight& ff,
                           PhotonPath& path, RNG& rng, MediaContext& mctx, std::vector<Stored>& out) {
  if (++path.depth > s.maxDepth) return false;
  const Ray& ray = path.ray;
  const Vec3 p = ray.at(ff.t);
  // Volume photons carry flux / sigma_s at their own position: their
  // density then estimates fluence, and the camera pass multiplies by
  // sigma_s where it looks (Jensen & Christensen's 1/sigma_s factor,
  // applied per photon so kernels do not smear in-scattering into
  // thin regions of a heterogeneous medium).
  RGB sa, ss;
  scene.media.coefficients(p, mctx, &sa, &ss);
  RGB vflux;
  for (int c = 0; c < 3; ++c) vflux[c] = ss[c] > 0 ? path.flux[c] / ss[c] : 0.0;
  const bool wantVolume = pass.store[kVolume], wantVolCaustic = pass.store[kVolumeCaustic],
             wantVolDirect = pass.store[kVolumeDirect];
  if (pass.kind == Pass::kCaustic) {
    if (path.specular && wantVolCaustic) out.push_back({kVolumeCaustic, makePhoton(p, vflux, ray.d, ss.luminance())});
    return false;
  }
  if (!path.diffuseOrVolume && path.specular) {
    if (wantVolCaustic) out.push_back({kVolumeCaustic, makePhoton(p, vflux, ray.d, ss.luminance())});
  } else if (!path.diffuseOrVolume) {
    if ((s.volumeDirectInGlobal || path.scatteredOnly) && wantVolume)
      out.push_back({kVolume, makePhoton(p, vflux, ray.d, ss.luminance())});
    else if (wantVolDirect)
      out.push_back({kVolumeDirect, makePhoton(p, vflux, ray.d, ss.luminance())});
  } else if (wantVolume) {
    out.push_back({kVolume, makePhoton(p, vflux, ray.d, ss.luminance())});
  }
  const double a = rng.uniform(), b = rng.uniform();
  path.ray = Ray{p, ff.phase->sample(ray.d, a, b, nullptr)};
  path.diffuseOrVolume = true;
  return true;
}

// A surface hit: at a non-specular material the surface photon goes to the
// map its history selects and Russian roulette on the albedo keeps photon
// powers even; then the BSDF scatters (importance transport). False ends
// the path (max_depth, roulette, absorption; the caustic pass after its
// first non-specular hit).
bool scatterPhotonAtSurface(const Scene& scene, const PhotonTraceSettings& s, const Pass& pass, const SurfaceHit& hit,
                            PhotonPath& path, RNG& rng, std::vector<Stored>& out) {
  if (++path.depth > s.maxDepth) return false;
  const Material& m = scene.material(hit.material);
  const Vec3 wo = -path.ray.d;
  if (!m.isSpecular()) {
    int map = !path.diffuseOrVolume ? (path.specular ? kCaustic : kDirect) : kIndirect;
    // An emissive medium's light through specular chains (L S+ D) is seen
    // by the final-gather rays, which follow specular bounces and pick up
    // the emission they march through: at the camera's hit it must not come
    // from the caustic map too, so it goes to the direct map, which only
    // the gather rays' hits read.
    if (path.scatteredOnly && map == kCaustic) map = kDirect;
    if (pass.kind == Pass::kCaustic) {
      if (map == kCaustic && pass.store[kCaustic]) out.push_back({kCaustic, surfacePhoton(hit, path.flux, path.ray.d)});
      return false;
    }
    if (pass.store[map]) out.push_back({map, surfacePhoton(hit, path.flux, path.ray.d)});
    // Russian roulette on the albedo keeps photon powers even.
    const double pSurvive = std::min(1.0, m.albedo().maxComponent());
    if (rng.uniform() >= pSurvive) return false;
    BSDFSample bs;
    const double uc = rng.uniform(), a = rng.uniform(), b = rng.uniform();
    if (!m.sample(wo, hit.ns, hit.ng, uc, a, b, TransportMode::Importance, &bs)) return false;
    path.flux *= bs.weight / pSurvive;
    path.diffuseOrVolume = true;
    path.ray = Ray{offsetRayOrigin(hit.p, hit.ng, bs.wi), bs.wi};
  } else {
    BSDFSample bs;
    const double uc = rng.uniform(), a = rng.uniform(), b = rng.uniform();
    if (!m.sample(wo, hit.ns, hit.ng, uc, a, b, TransportMode::Importance, &bs)) return false;
    path.flux *= bs.weight;
    if (!path.diffuseOrVolume) path.specular = true;
    path.ray = Ray{offsetRayOrigin(hit.p, hit.ng, bs.wi), bs.wi};
    const double q = path.flux.maxComponent() / std::max(1e-300, path.emittedFlux.maxComponent());
    if (q < 0.1) {  // faint after many absorbing bounces: roulette
      if (rng.uniform() >= q * 10) return false;
      path.flux *= 1.0 / (q * 10);
    }
  }
  return !path.flux.isBlack();
}

// Traces emission e of pass `pass`; appends what it stores to `out`. The
// caustic pass keeps only the first non-specular event after at least one
// specular bounce.
void tracePath(const Scene& scene, const PhotonTraceSettings& s, const Pass& pass, int64_t e, MediaContext& mctx,
               std::vector<Stored>& out) {
  static constexpr uint64_t kTags[3] = {0x70686f746f6e73ULL, 0x6d65646961ULL, 0x636175737469637ULL};
  RNG rng(hashValues(s.seed, kTags[pass.kind], uint64_t(e)));
  // Format 1.1 motion blur: each photon path at its own time in the shutter
  // (or the part of it the settings give), so the maps hold the fluence
  // averaged over that time.
  const double open = scene.camera->shutterOpen(), close = scene.camera->shutterClose();
  if (open != close)
    scene.media.setTime(mctx, open + (close - open) * (s.shutterFrom + (s.shutterTo - s.shutterFrom) * rng.uniform()));
  else if (open != 0)
    scene.media.setTime(mctx, open);
  PhotonRay pr;
  PhotonPath path;
  if (!emitPhotonRay(scene, pass, rng, mctx, &pr)) return;
  path.scatteredOnly = scene.lights->light(size_t(pr.light)).photonsScatteredOnly();
  path.hero = int(rng.uniformInt(3));
  path.flux = path.emittedFlux = pr.flux;
  path.ray = pr.ray;
  // Light leaving an emissive medium is seen by the camera's marcher (and by
  // final-gather rays) directly, so its photons (Light::photonsScatteredOnly)
  // store only scattered light: their first volume event goes to the global
  // volume map (which the marcher reads as in-scattering; the explicit
  // direct estimate sees only the described lights; after specular bounces
  // the volume caustic map), and their first diffuse surface hit, after
  // specular bounces too, to the direct map where final gathering reads it
  // at gather hits, or, without final gathering (no direct map), to the
  // indirect map the camera hit reads.
  path.diffuseOrVolume = path.scatteredOnly && s.budget[kDirect] == 0;
  for (;;) {
    SurfaceHit hit;
    const bool hitSurface = scene.geometry->intersect(path.ray, kInfinity, &hit);
    if (!scene.media.empty()) {
      const FreeFlight ff =
          scene.media.sampleFreeFlight(path.ray, hitSurface ? hit.t : kInfinity, rng, mctx, path.hero);
      if (ff.event == FreeFlight::Event::Absorbed) return;
      if (!path.spectral.apply(ff.weight, &path.flux)) return;
      if (ff.event == FreeFlight::Event::Scattered) {
        if (!scatterPhotonInMedium(scene, s, pass, ff, path, rng, mctx, out)) return;
        continue;
      }
    }
    if (!hitSurface || hit.light >= 0) return;  // escaped, or absorbed by a light's black body
    if (!scatterPhotonAtSurface(scene, s, pass, hit, path, rng, out)) return;
  }
}

}  // namespace

namespace {

// Emits in fixed batches until every driver map of the pass is full (or the
// emission cap is reached); other maps the pass stores into take what
// arrives, up to their budget. Each map's photons divide by the emissions it
// saw (n_i), per pass. Within a batch paths run in parallel but are merged
// in emission order, so maps do not depend on thread count.
void runPass(const Scene& scene, const PhotonTraceSettings& s, const Pass& pass, PhotonTraceResult& res,
             int64_t* emittedTotal) {
  *emittedTotal = 0;
  int64_t maxBudget = 0;
  bool anyDriver = false;
  for (int k = 0; k < kNumMaps; ++k)
    if (pass.driver[k] && s.budget[k] > 0) maxBudget = std::max(maxBudget, s.budget[k]), anyDriver = true;
  if (!anyDriver) return;
  // A map that has not filled after ten emissions per stored photon gets
  // little light from this pass; more emissions would cost more than they add.
  const int64_t floorEmitted = std::max<int64_t>(1, int64_t(std::ceil(1e6 * s.share)));
  const int64_t maxEmitted =
      s.maxEmitted > 0 ? s.maxEmitted
                       : std::max<int64_t>(floorEmitted, maxBudget > INT64_MAX / 10 ? INT64_MAX : 10 * maxBudget);
  std::array<bool, kNumMaps> full{};
  std::array<int64_t, kNumMaps> emitted{};
  std::array<std::vector<Photon>, kNumMaps> photons;
  for (int k = 0; k < kNumMaps; ++k) full[k] = !pass.store[k] || s.budget[k] == 0;
  auto driversFull = [&] {
    for (int k = 0; k < kNumMaps; ++k)
      if (pass.driver[k] && !full[k]) return false;
    return true;
  };
  const int64_t batch = std::max<int64_t>(4096, std::min<int64_t>(1 << 18, maxBudget / 2));
  int64_t next = 0;
  while (next < maxEmitted && !driversFull() && !interruptRequested()) {
    const int64_t n = std::min(batch, maxEmitted - next);
    const int64_t chunk = 1024;
    const int64_t nChunks = (n + chunk - 1) / chunk;
    std::vector<std::vector<Stored>> perChunk(static_cast<size_t>(nChunks));
    std::vector<std::vector<int64_t>> ends(static_cast<size_t>(nChunks));  // end offset per emission
    tbb::parallel_for(int64_t(0), nChunks, [&](int64_t c) {
      auto mctx = scene.media.makeContext();
      auto& out = perChunk[size_t(c)];
      auto& en = ends[size_t(c)];
      const int64_t b = next + c * chunk, e = std::min(next + n, b + chunk);
      for (int64_t i = b; i < e && !interruptRequested(); ++i) {  // SIGINT: the render is abandoned
        tracePath(scene, s, pass, i, *mctx, out);
        en.push_back(int64_t(out.size()));
      }
    });
    for (int64_t c = 0; c < nChunks; ++c) {
      size_t begin = 0;
      for (size_t j = 0; j < ends[size_t(c)].size(); ++j) {
        const int64_t emission = next + c * chunk + int64_t(j);
        const size_t end = size_t(ends[size_t(c)][j]);
        for (size_t q = begin; q < end; ++q) {
          const Stored& st = perChunk[size_t(c)][q];
          if (full[st.map]) continue;
          photons[st.map].push_back(st.photon);
          if (int64_t(photons[st.map].size()) >= s.budget[st.map]) {
            full[st.map] = true;
            emitted[st.map] = emission + 1;
          }
        }
        begin = end;
      }
    }
    next += n;
  }
  for (int k = 0; k < kNumMaps; ++k) {
    if (!pass.store[k] || s.budget[k] == 0) continue;
    if (emitted[k] == 0) emitted[k] = next;  // never filled: all emissions count
    const float inv = float(1.0 / double(emitted[k]));
    for (Photon& p : photons[k])
      for (float& c : p.power) c *= inv;
    res.photons[k].insert(res.photons[k].end(), photons[k].begin(), photons[k].end());
    res.emitted[k] += emitted[k];
  }
  *emittedTotal = next;
}

// Bounding spheres of the scattering media, or none if one is unbounded
// (then every emission may reach it and there is nothing to aim at).
std::vector<BoundingSphere> mediaTargets(const Scene& scene) {
  std::vector<BoundingSphere> out;
  for (size_t i = 0; i < scene.media.size(); ++i) {
    if (!scene.mediumScatters(i)) continue;
    const BBox b = scene.media.medium(i).bounds();
    if (b.empty()) continue;
    const Vec3 ext = b.hi - b.lo;
    if (!std::isfinite(ext.x) || !std::isfinite(ext.y) || !std::isfinite(ext.z)) return {};
    out.push_back({(b.lo + b.hi) * 0.5, 0.5 * length(ext) * (1 + 1e-6) + 1e-9});
  }
  return out;
}

}  // namespace

PhotonTraceResult tracePhotons(const Scene& scene, const PhotonTraceSettings& s, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  PhotonTraceResult res;
  if (scene.lights->empty()) return res;
  // The media pass aims the lights outside the media; the caustic pass
  // every light whose photons its maps can take: an emissive medium's reach
  // only the volume caustic map, and only with final gathering (without it
  // they carry no specular history; their surface caustics go to the
  // direct map, scatterPhotonAtSurface).
  const Lights::Aimed causticSet = s.budget[kDirect] > 0 && s.budget[kVolumeCaustic] > 0
                                       ? Lights::Aimed::kAllLights
                                       : Lights::Aimed::kLightsOutsideMedia;
  const std::vector<BoundingSphere> specular = s.targetCaustics && scene.lights->canAim(causticSet)
                                                   ? scene.specularShapeBounds()
                                                   : std::vector<BoundingSphere>{};
  const bool volumeMaps = s.budget[kVolume] > 0 || s.budget[kVolumeDirect] > 0;
  const std::vector<BoundingSphere> media =
      s.targetMedia && volumeMaps && scene.lights->canAim(Lights::Aimed::kLightsOutsideMedia)
          ? mediaTargets(scene)
          : std::vector<BoundingSphere>{};
  const bool surfaceMaps = s.budget[kDirect] > 0 || s.budget[kIndirect] > 0;

  Pass main, mediaPass, caustic;
  for (int k = 0; k < kNumMaps; ++k) main.store[k] = main.driver[k] = s.budget[k] > 0;
  if (!specular.empty()) {  // the caustic pass owns the caustic maps
    caustic.kind = Pass::kCaustic;
    caustic.targets = &specular;
    caustic.aimed = causticSet;
    caustic.store[kCaustic] = caustic.driver[kCaustic] = s.budget[kCaustic] > 0;
    caustic.store[kVolumeCaustic] = caustic.driver[kVolumeCaustic] = s.budget[kVolumeCaustic] > 0;
    main.store[kCaustic] = main.driver[kCaustic] = main.store[kVolumeCaustic] = main.driver[kVolumeCaustic] = false;
  }
  if (!media.empty()) {
    // Emissions towards the media: driven by the volume maps, with whatever
    // the other maps receive on the way. The main pass keeps the rest,
    // driven by the surface maps (or, without any, by the volume maps: light
    // can still reach a medium by way of a surface).
    mediaPass.kind = Pass::kMedia;
    mediaPass.targets = &media;
    mediaPass.aimed = Lights::Aimed::kLightsOutsideMedia;
    mediaPass.store = main.store;
    mediaPass.driver.fill(false);
    mediaPass.driver[kVolume] = s.budget[kVolume] > 0;
    mediaPass.driver[kVolumeDirect] = s.budget[kVolumeDirect] > 0;
    main.exclude = &media;
    if (surfaceMaps) main.driver[kVolume] = main.driver[kVolumeDirect] = false;
  }
  runPass(scene, s, main, res, &res.mainEmitted);
  if (!media.empty()) runPass(scene, s, mediaPass, res, &res.mediaEmitted);
  if (!specular.empty()) runPass(scene, s, caustic, res, &res.causticEmitted);
  res.totalEmitted = res.mainEmitted + res.mediaEmitted + res.causticEmitted;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  (void)threads;
  return res;
}

}  // namespace murk
