// Unbiased volumetric path tracing: the reference every other method is
// measured against. Delta/spectral tracking for free flights, ratio tracking
// for shadow rays, next-event estimation with MIS (power heuristic) for quad
// and environment lights, the light chosen for the shading point
// (LightSampler), Russian roulette on the throughput.
#pragma once

#include "integrators/emission_distance.h"
#include "integrators/integrator.h"
#include "integrators/light_visibility.h"
#include "lights/light_sampler.h"
#include "lights/lights.h"

namespace murk {

class Material;
struct SurfaceHit;

class PathIntegrator final : public Integrator {
 public:
  explicit PathIntegrator(const Scene& scene);
  std::string name() const override { return "path"; }
  RadianceSample Li(const Ray& cameraRay, PathSamples& samples, RNG& rng, ThreadState& ts) const override;
  std::map<std::string, std::string> effectiveSettings() const override;

 private:
  // Format 1.1: the volume light (the emissive media, world/medium_light.h)
  // from `origin` (p, possibly offset off a surface): a direction from its
  // sampleLine (u1, u2 and the path's RNG), the emission along the whole
  // line up to the first surface; fPdf(wi, &pdf) gives the phase value or
  // BSDF * cos and its sampling pdf. The estimate divides by selPdf P_N
  // (selPdf: the light's selection probability when NEE selected it, 1 when
  // sampled directly) and takes the power heuristic of selWeight P_N
  // against the continuation's pdf, the free-flight pick-up's other
  // technique (media/emission_line_pdf.h). alpha: the vertex's guiding
  // probability (guideAt), which mixes the continuation's pdf.
  template <typename F>
  RGB lineEmission(const Vec3& origin, const F& fPdf, double selWeight, double selPdf, double alpha, double u1,
                   double u2, RNG& rng, ThreadState& ts) const;
  // The volume light's selection probability at ctx (0 without one).
  double volumeLightPmf(const LightSampleContext& ctx, const double* phi) const;
  // Format 1.1: the equiangular estimator of the in-scattered emission on
  // one ray segment (integrators/emission_distance.h): t from ed, the
  // volume light sampled at r(t) times T(0, t) by ratio tracking, sigma_s(t)
  // and the MIS weight, over p_eq(t). Multiply by the throughput at r.o.
  RGB equiangularEmission(const Ray& r, const EmissionDistance& ed, double alpha, RNG& rng, ThreadState& ts) const;
  // Next-event estimation: one light chosen by LightSampler (with phi, the
  // selection factors at p, LightVisibility::factors; nullptr: none); the
  // volume light by lineEmission (weighted by wFF in a medium, the free
  // flight's weight against the equiangular technique). alpha: guideAt.
  RGB directMedium(const Vec3& p, const Vec3& d, const PhaseFunction& ph, const double* phi, double wFF, double alpha,
                   PathSamples& samples, RNG& rng, ThreadState& ts) const;
  RGB directSurface(const Vec3& p, const Vec3& wo, const Vec3& ns, const Vec3& ng, int material, const double* phi,
                    double alpha, PathSamples& samples, RNG& rng, ThreadState& ts) const;

  // The steps of Li (path.cpp), in the order of one iteration of its loop
  // (after pbrt-v4's VolPathIntegrator::Li): the state of the path between
  // them is a PathState.
  struct PathState;
  enum class FlightOutcome { Surface, Scattered, End };
  // Medium: the emission estimates made before the free flight (line
  // emission seen through specular vertices; the equiangular distance
  // technique), the free flight by delta tracking with the emission picked
  // up along it, and at a real collision scatterInMedium.
  FlightOutcome trackMedium(PathState& st, double tMax, bool primary, PathSamples& samples, RNG& rng,
                            ThreadState& ts) const;
  // Medium scattering at a real collision at ray.at(t): next-event
  // estimation towards the lights and the emission, the phase function's
  // continuation (with guiding), Russian roulette. wFF: the free flight's
  // MIS weight against the equiangular technique at t. False ends the path.
  bool scatterInMedium(PathState& st, const FreeFlight& ff, double wFF, PathSamples& samples, RNG& rng,
                       ThreadState& ts) const;
  // The continuation from a medium vertex p: a direction from the phase
  // function, or with guiding (format 1.1) from the one-sample mixture with
  // directions towards the emission; updates the throughput, the pdfs MIS
  // compares at the next hit, the ray; Russian roulette. False ends the path.
  bool samplePhaseContinuation(PathState& st, const Vec3& p, const PhaseFunction& ph, PathSamples& samples, RNG& rng,
                               ThreadState& ts) const;
  // Emission pick-up at the end of a ray: the environment (escaped) or a
  // quad light (hit), MIS-weighted against next-event estimation at the
  // previous vertex.
  void emitterHit(PathState& st, bool hitSurface, const SurfaceHit& hit) const;
  // Surface interaction at a non-emitting hit: next-event estimation at
  // non-specular materials, the BSDF's continuation (with guiding). False
  // ends the path (max_depth, or no continuation).
  bool surfaceInteraction(PathState& st, const SurfaceHit& hit, PathSamples& samples, RNG& rng, ThreadState& ts) const;

  // The continuation from a surface hit: the BSDF's direction, or with
  // guiding at a non-specular material the one-sample mixture with
  // directions towards the emission. False ends the path.
  bool sampleSurfaceContinuation(PathState& st, const SurfaceHit& hit, const Material& m, PathSamples& samples,
                                 RNG& rng, ThreadState& ts) const;

  const Scene& scene_;
  int maxDepth_;
  int volumeLight_;           // the emissive media's light index (Lights::volumeLightIndex; -1: none)
  bool emissionDistanceMis_;  // render.emission_distance == "mis" and some medium scatters
  // render.emission_guiding with emissive media (else 0): the probability
  // alpha of continuing towards the emission; every directional pdf that
  // MIS compares with NEE towards emission is then the mixture's
  // (1 - alpha) p_dir + alpha P_N.
  double guide_;
  // Guiding only at the first kGuideDepth vertices of a path: the mixture's
  // throughput factors f / p_mix (up to 1 / (1 - alpha) where P_N = 0) make
  // the throughput of long paths a multiplicative random walk (in a white
  // furnace the image mean sank 20% below its expectation at 16k samples),
  // while the fire's fireflies come from the first bounces (docs/performance.md).
  static constexpr int kGuideDepth = 2;
  double guideAt(int depth) const { return depth <= kGuideDepth ? guide_ : 0.0; }
  // The guided branch: a direction from o by the volume light's
  // sampleLine, with its pdf P_N (false if none could be drawn).
  bool sampleEmissionDirection(const Vec3& o, Vec3* wi, double* pN, RNG& rng, ThreadState& ts) const;
  // The throughput Russian roulette raises survivors to (render.roulette_weight;
  // path.cpp): 1, or with emissive media kEmissiveRouletteWeight.
  double rouletteWeight_;
  static constexpr double kEmissiveRouletteWeight = 0.1;
  LightSampler lightSampler_;
  LightVisibility visibility_;  // occlusion-aware selection factors (inactive: phi = 1)
};

}  // namespace murk
