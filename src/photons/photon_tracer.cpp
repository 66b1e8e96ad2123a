#include "photons/photon_tracer.h"

#include <algorithm>
#include <chrono>

#include <tbb/parallel_for.h>

#include "core/rng.h"
#include "materials/bsdf.h"
#include "render/scene.h"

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

Photon makePhoton(const Vec3& p, const RGB& flux, const Vec3& d) {
  Photon ph;
  for (int i = 0; i < 3; ++i) {
    ph.p[i] = float(p[i]);
    ph.power[i] = float(flux[i]);
    ph.dir[i] = float(d[i]);
  }
  return ph;
}

// Traces emission e; appends what it stores to `out`.
void tracePath(const Scene& scene, const PhotonTraceSettings& s, int64_t e, MediaContext& mctx,
               std::vector<Stored>& out) {
  RNG rng(hashValues(s.seed, 0x70686f746f6e73ULL, uint64_t(e)));
  PhotonRay pr;
  const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform(), u4 = rng.uniform();
  if (!scene.lights->emitPhoton(u0, u1, u2, u3, u4, &pr)) return;
  const int hero = int(rng.uniformInt(3));
  RGB flux = pr.flux;
  SpectralMIS spectral;
  Ray ray = pr.ray;
  bool diffuseOrVolume = false, specular = false;
  int depth = 0;
  const bool wantVolume = s.budget[kVolume] > 0, wantVolCaustic = s.budget[kVolumeCaustic] > 0,
             wantVolDirect = s.budget[kVolumeDirect] > 0;
  for (;;) {
    SurfaceHit hit;
    const bool hitSurface = scene.geometry->intersect(ray, kInfinity, &hit);
    if (!scene.media.empty()) {
      const FreeFlight ff = scene.media.sampleFreeFlight(ray, hitSurface ? hit.t : kInfinity, rng, mctx, hero);
      if (ff.event == FreeFlight::Event::Absorbed) return;
      if (!spectral.apply(ff.weight, &flux)) return;
      if (ff.event == FreeFlight::Event::Scattered) {
        if (++depth > s.maxDepth) return;
        const Vec3 p = ray.at(ff.t);
        if (!diffuseOrVolume && specular) {
          if (wantVolCaustic) out.push_back({kVolumeCaustic, makePhoton(p, flux, ray.d)});
        } else if (!diffuseOrVolume) {
          if (s.volumeDirectInGlobal && wantVolume) out.push_back({kVolume, makePhoton(p, flux, ray.d)});
          else if (wantVolDirect) out.push_back({kVolumeDirect, makePhoton(p, flux, ray.d)});
        } else if (wantVolume) {
          out.push_back({kVolume, makePhoton(p, flux, ray.d)});
        }
        const double a = rng.uniform(), b = rng.uniform();
        ray = Ray{p, ff.phase->sample(ray.d, a, b, nullptr)};
        diffuseOrVolume = true;
        continue;
      }
    }
    if (!hitSurface || hit.light >= 0) return;  // escaped, or absorbed by a light's black body
    if (++depth > s.maxDepth) return;
    const MaterialDesc& m = scene.material(hit.material);
    const Vec3 wo = -ray.d;
    if (m.type == MaterialDesc::Type::Diffuse) {
      const int map = !diffuseOrVolume ? (specular ? kCaustic : kDirect) : kIndirect;
      if (s.budget[map] > 0) out.push_back({map, makePhoton(hit.p, flux, ray.d)});
      // Russian roulette on the albedo keeps photon powers even.
      const double pSurvive = std::min(1.0, m.albedo.maxComponent());
      if (rng.uniform() >= pSurvive) return;
      BSDFSample bs;
      const double uc = rng.uniform(), a = rng.uniform(), b = rng.uniform();
      if (!sampleBSDF(m, wo, hit.ns, hit.ng, uc, a, b, TransportMode::Importance, &bs)) return;
      flux *= bs.weight / pSurvive;
      diffuseOrVolume = true;
      ray = Ray{offsetRayOrigin(hit.p, hit.ng, bs.wi), bs.wi};
    } else {
      BSDFSample bs;
      const double uc = rng.uniform(), a = rng.uniform(), b = rng.uniform();
      if (!sampleBSDF(m, wo, hit.ns, hit.ng, uc, a, b, TransportMode::Importance, &bs)) return;
      flux *= bs.weight;
      if (!diffuseOrVolume) specular = true;
      ray = Ray{offsetRayOrigin(hit.p, hit.ng, bs.wi), bs.wi};
      const double q = flux.maxComponent() / std::max(1e-300, pr.flux.maxComponent());
      if (q < 0.1) {  // faint after many absorbing bounces: roulette
        if (rng.uniform() >= q * 10) return;
        flux *= 1.0 / (q * 10);
      }
    }
    if (flux.isBlack()) return;
  }
}

}  // namespace

PhotonTraceResult tracePhotons(const Scene& scene, const PhotonTraceSettings& s, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  PhotonTraceResult res;
  int64_t maxBudget = 0;
  for (int k = 0; k < kNumMaps; ++k) maxBudget = std::max(maxBudget, s.budget[k]);
  if (maxBudget == 0 || scene.lights->empty()) return res;
  const int64_t maxEmitted = s.maxEmitted > 0 ? s.maxEmitted : std::max<int64_t>(1000000, 50 * maxBudget);
  std::array<bool, kNumMaps> full{};
  for (int k = 0; k < kNumMaps; ++k) full[k] = s.budget[k] == 0;

  // Emit in fixed batches; within a batch, paths run in parallel but results
  // are merged in emission order, so maps do not depend on thread count.
  const int64_t batch = std::max<int64_t>(4096, std::min<int64_t>(1 << 18, maxBudget / 2));
  RGB flux(0.0);
  int64_t next = 0;
  while (next < maxEmitted && !std::all_of(full.begin(), full.end(), [](bool f) { return f; })) {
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
      for (int64_t i = b; i < e; ++i) {
        tracePath(scene, s, i, *mctx, out);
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
          res.photons[st.map].push_back(st.photon);
          if (int64_t(res.photons[st.map].size()) >= s.budget[st.map]) {
            full[st.map] = true;
            res.emitted[st.map] = emission + 1;
          }
        }
        begin = end;
      }
    }
    next += n;
  }
  res.totalEmitted = next;
  for (int k = 0; k < kNumMaps; ++k) {
    if (s.budget[k] == 0) continue;
    if (res.emitted[k] == 0) res.emitted[k] = next;  // never filled: all emissions count
    const float inv = float(1.0 / double(res.emitted[k]));
    for (Photon& p : res.photons[k])
      for (float& c : p.power) c *= inv;
  }
  res.emittedPower = scene.lights->totalPower();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace murk
