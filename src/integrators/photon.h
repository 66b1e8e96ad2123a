// Volumetric photon mapping (Jensen & Christensen 1998) with lrt's surface
// maps, as the seed report describes it: photon tracing into six maps (direct,
// indirect and caustic on surfaces; volume, volume caustic and volume direct), then
// a camera pass with an adaptive ray marcher (Blasi, Le Saec & Schlick 1993
// style step control) that gathers volume photons, explicit direct light,
// caustics from the caustic map, and indirect light from the global maps or
// by final gathering. Optional lrt-style resampling of the maps.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "integrators/integrator.h"
#include "lights/lights.h"
#include "materials/bsdf.h"
#include "photons/irradiance_cache.h"
#include "photons/photon_map.h"
#include "photons/photon_tracer.h"
#include "photons/radiance_cache.h"
#include "photons/view_cache.h"

namespace murk {

struct PhotonSettings {
  std::array<int64_t, kNumMaps> budget{};
  int k = 64;
  double maxRadius = 0;
  int finalGatherRays = 0;
  bool resample = false;
  bool adaptive = true;
  bool radianceRule = false;  // render.march.rule = "radiance" (integrators/march_rule.h)
  double step = 0, minStep = 0, maxStep = 0, tolerance = 0.05;
  // Emissive media: no step longer than this (the default step, 4 voxels),
  // on camera and gather rays alike, and a fixed (not adaptive) step grid
  // there, shrinking with the progressive passes (photon.cpp, march).
  double emissiveMaxStep = 0;
  int shadowRays = 0;  // explicit single scattering: shadow rays per camera ray, 0 = one per step
  bool volumeDirectExplicit = true;
  bool cache = true;  // radiance caches: volume (global volume maps) and surface irradiance (global surface maps)
  int maxDepth = 64;
};

// Effective settings from the scene: explicit keys where given, otherwise
// derived from what the scene contains (no map the scene cannot use).
PhotonSettings resolvePhotonSettings(const Scene& scene);

// lrt's resamplePhotons: photons dimmer than the map's mean luminance survive
// with probability lum / mean and are brightened by its inverse, so expected
// power is kept; returns the number removed.
size_t resamplePhotons(std::vector<Photon>& photons, uint64_t seed);

class PhotonIntegrator final : public Integrator {
 public:
  explicit PhotonIntegrator(const Scene& scene);
  std::string name() const override { return "photon"; }
  void preprocess(int threads, bool progress) override;
  void beginPass(int pass, int threads) override;
  RadianceSample Li(const Ray& cameraRay, PathSamples& samples, RNG& rng, ThreadState& ts) const override;
  std::map<std::string, std::string> effectiveSettings() const override;
  void statistics(Statistics& out) const override;

  const PhotonSettings& settings() const { return s_; }
  const PhotonMap& map(int kind) const { return strata_[0].maps[kind]; }  // the pass's first time stratum

  // In-scattered radiance gathered along r over (0, tMax) by the ray
  // marcher, already attenuated; *T receives the transmittance to tMax.
  // explicitDirect: single scattering by shadow rays at each step; gatherRay:
  // a final-gather ray (coarser steps, photons only, including the
  // single-scattering photons kept for it).
  struct MarchParts {
    RGB direct, indirect, caustic;  // shadow rays, volume (+direct) map, volume caustic map
    RGB emission;                   // format 1.1: eps(x) integrated along the ray (with transmittance)
    double depthSum = 0;            // sum of t * (T before - T after): for the depth pass
  };
  // samples: the camera path's stratified sets, for the shadow rays.
  RGB march(const Ray& r, double tMax, bool explicitDirect, bool gatherRay, RNG& rng, ThreadState& ts, RGB* T,
            MarchParts* parts = nullptr, PathSamples* samples = nullptr) const;
  // Volume radiance estimate of the in-scattered radiance
  // sigma_s(x) * integral(p L_i) at x towards -d: sigma_s(x) sum_p p(cos)
  // (dPhi_p / sigma_s(x_p)) / (4/3 pi r^3) (Jensen & Christensen 1998, eq. 10;
  // photons store dPhi_p / sigma_s(x_p)).
  RGB volumeEstimate(int kind, const Vec3& x, const Vec3& d, const PhaseFunction& ph, const RGB& sigmaS,
                     ThreadState& ts) const;
  // Surface radiance estimate: f_r sum_p dPhi_p / (pi r^2) (Jensen 1996).
  RGB surfaceEstimate(int kind, const Vec3& p, const Vec3& ng, const Vec3& wo, const RGB& albedo,
                      ThreadState& ts) const;

 private:
  // One light sample per light; from `samples` where given (camera paths).
  RGB directSurface(const Vec3& p, const Vec3& wo, const Vec3& ns, const Vec3& ng, const Material& m, RNG& rng,
                    ThreadState& ts, PathSamples* samples = nullptr) const;
  RGB directMedium(const Vec3& p, const Vec3& d, const PhaseFunction& ph, const RGB& sigmaS, RNG& rng, ThreadState& ts,
                   PathSamples* samples = nullptr) const;
  // k nearest photons of `map` (of kind `kind`: the lookup's stratum's) around
  // x and the kernel radius^2; null when none. The buffer is thread-local,
  // valid until the next call.
  const Neighbors* gather(int kind, const PhotonMap& map, const Vec3& x, ThreadState& ts, double* r2) const;
  // The photon tracer's settings from this integrator's (budgets, depth, volume_direct) and a seed.
  PhotonTraceSettings traceSettings(uint64_t seed) const;
  double kernelScale(size_t found) const;
  // Progressive passes after the first: r_i(x) = r_1(x) x the pass's factor.
  double passRadius(int kind, const Vec3& x) const;
  // A pass's maps and the caches built on them for one time stratum of the
  // shutter, [from, to) as fractions of it (photons/progressive.h,
  // progressiveTimeStrata; one stratum, the whole shutter, without motion).
  struct Stratum {
    std::array<PhotonMap, kNumMaps> maps;
    std::array<SurfaceIrradianceCache, kNumMaps> irradiance;  // indirect and direct maps
    std::array<ViewRadianceCache, kNumMaps> views;            // camera rays: volume and volume caustic maps
    double from = 0, to = 1;
  };
  // The stratum a lookup at the context's time reads.
  const Stratum& stratumAt(const MediaContext& ctx) const;
  // The view-direction caches of the volume maps (photons/view_cache.h) for
  // this pass's maps at this pass's radius.
  void buildViewCaches(Stratum& st);
  // The volume kernel's support in the ball (x, r) (photons/kernel_support.h)
  // for the weight caps' floor, over the stratum's part of the shutter.
  KernelSupport kernelSupport(const Vec3& x, double r, double floor, MediaContext& ctx, double from = 0,
                              double to = 1) const;
  RGB finalGather(const Vec3& p, const Vec3& ns, const Vec3& ng, const Vec3& wo, const Material& m, RNG& rng,
                  ThreadState& ts) const;
  // The ray marcher's pieces (march): the medium, the photon source and the
  // step control's key at a step's point; the placed shadow rays
  // (render.march.shadow_rays) over the steps kept during the march.
  struct MarchPoint {
    Vec3 x;
    RGB sigmaA, sigmaS;
    RGB S, Sc;         // photon in-scattering; Sc its volume-caustic part (0 where sigma_s = 0)
    RGB eps{0.0};      // format 1.1: emission (emissive media only)
    double key = 0;    // the step control's key
    double proxy = 0;  // the lights' unoccluded proxy (explicit direct light only)
    const PhaseFunction* ph = nullptr;
  };
  MarchPoint marchPoint(const Ray& r, double tPoint, bool explicitDirect, bool gatherRay, bool emissive,
                        ThreadState& ts) const;
  struct DirectStep {
    Vec3 x;
    const PhaseFunction* ph;
    RGB sigmaS, Tw;
    double proxy, imp;
  };
  void placeShadowRays(std::vector<DirectStep>& steps, const Ray& r, RNG& rng, ThreadState& ts, PathSamples* samples,
                       RGB* L, MarchParts* parts) const;

  const Scene& scene_;
  PhotonSettings s_;
  std::vector<Stratum> strata_ = std::vector<Stratum>(1);
  std::array<int64_t, kNumMaps> emitted_{};
  std::array<size_t, kNumMaps> resampledAway_{};
  std::array<double, kNumMaps> cellSize_{};
  std::array<VolumeRadianceCache, kNumMaps> caches_;  // the first pass's two-band caches
  std::array<double, kNumMaps> viewSpacing_{};        // the first pass's view-cache spacing h_1
  int64_t totalEmitted_ = 0;
  std::array<int64_t, 3> passEmitted_{};  // main, media, caustic pass
  double traceSeconds_ = 0, buildSeconds_ = 0, cacheSeconds_ = 0;
  // Progressive passes (photons/progressive.h): pass index, the first pass's
  // maps (their k-NN radius at x is r_1(x)) and this pass's radius factors.
  int pass_ = 0;
  std::array<PhotonMap, kNumMaps> pilot_;
  double radiusScale2D_ = 1, radiusScale3D_ = 1;
  // Emissive media: the marcher's steps of this pass over the first pass's
  // (radiusScale3D_: h_i / r_i constant, as the view cache's spacing).
  double emissiveScale_ = 1;
};

}  // namespace murk
