#include "integrators/path.h"

#include "integrators/shadow.h"

#include <cstdio>

#include "core/error.h"
#include "core/sampling.h"
#include "materials/bsdf.h"
#include "media/emission_line_pdf.h"
#include "world/scene.h"

namespace murk {

static const StatCounter kScatterEvents("scatter_events", StatKind::Sum, "events",
                                        "real collisions in media (path tracer)");

PathIntegrator::PathIntegrator(const Scene& scene)
    : scene_(scene),
      maxDepth_(scene.maxDepth()),
      volumeLight_(scene.lights->volumeLightIndex()),
      emissionDistanceMis_(scene.settings().emissionDistance == "mis" && scene.anyMediumScatters()),
      guide_(volumeLight_ >= 0 ? scene.settings().emissionGuiding : 0.0),
      rouletteWeight_(scene.settings().rouletteWeight.value_or(volumeLight_ >= 0 ? kEmissiveRouletteWeight : 1.0)),
      lightSampler_(*scene.lights),
      visibility_(scene) {}

std::map<std::string, std::string> PathIntegrator::effectiveSettings() const {
  std::map<std::string, std::string> m{{"integrator", "path"}, {"max_depth", std::to_string(maxDepth_)}};
  if (scene_.media.emissive()) {
    m["emission_distance"] = scene_.settings().emissionDistance;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", guide_);
    m["emission_guiding"] = buf;
    std::snprintf(buf, sizeof buf, "%g", rouletteWeight_);
    m["roulette_weight"] = buf;
    m["emission_sampler"] = scene_.settings().emissionSampler;
  }
  return m;
}

template <typename F>
RGB PathIntegrator::lineEmission(const Vec3& origin, const F& fPdf, double selWeight, double selPdf, double alpha,
                                 double u1, double u2, RNG& rng, ThreadState& ts) const {
  LightSample ls;
  if (!scene_.lights->light(size_t(volumeLight_)).sampleLine(origin, u1, u2, rng, *ts.media, &ls)) return RGB(0.0);
  double dirPdf = 0;
  const RGB f = fPdf(ls.wi, &dirPdf);
  if (f.isBlack()) return RGB(0.0);
  // The direction's pdf is the light's marginal over the line, P_N; the
  // estimate is the emission along the whole line up to the first surface.
  const double pN = ls.pdf;
  if (alpha > 0) dirPdf = (1 - alpha) * dirPdf + alpha * pN;  // the continuation's mixture pdf
  const Ray ray{origin, ls.wi};
  ts.stats.add(kStatRays);
  SurfaceHit hit;
  const double tMax = scene_.geometry->intersect(ray, kInfinity, &hit) ? hit.t : kInfinity;
  const RGB L = scene_.media.emissionAlong(ray, tMax, rng, *ts.media);
  if (L.isBlack()) return RGB(0.0);
  return f * L * (emissionNeeWeight(selWeight * pN, dirPdf) / (selPdf * pN));
}

double PathIntegrator::volumeLightPmf(const LightSampleContext& ctx, const double* phi) const {
  return volumeLight_ >= 0 ? lightSampler_.pmf(ctx, volumeLight_, phi) : 0.0;
}

bool PathIntegrator::sampleEmissionDirection(const Vec3& o, Vec3* wi, double* pN, RNG& rng, ThreadState& ts) const {
  LightSample ls;
  const double u1 = rng.uniform(), u2 = rng.uniform();
  if (!scene_.lights->light(size_t(volumeLight_)).sampleLine(o, u1, u2, rng, *ts.media, &ls)) return false;
  *wi = ls.wi;
  *pN = ls.pdf;
  return true;
}

RGB PathIntegrator::equiangularEmission(const Ray& r, const EmissionDistance& ed, double alpha, RNG& rng,
                                        ThreadState& ts) const {
  const MediaSystem& media = scene_.media;
  const double t = ed.sample(rng.uniform());
  const double pdf = ed.pdf(t);
  if (!(pdf > 0)) return RGB(0.0);
  const Vec3 p = r.at(t);
  RGB sigmaA, sigmaS;
  media.coefficients(p, *ts.media, &sigmaA, &sigmaS);
  if (sigmaS.isBlack()) return RGB(0.0);
  const double w = ed.weightEquiangular(t);
  if (!(w > 0)) return RGB(0.0);
  const PhaseFunction& ph = media.phaseAt(p, *ts.media);
  // The volume light sampled directly (no selection), weighted as NEE at a
  // free-flight vertex at p weighs it: against the continuation's pick-up
  // by the volume light's selection probability at p times P_N.
  double phiBuf[LightVisibility::kMaxLights];
  const double sel = volumeLightPmf({p, Vec3(0, 0, 0)}, visibility_.factors(p, phiBuf));
  if (!(sel > 0)) return RGB(0.0);
  const double u1 = rng.uniform(), u2 = rng.uniform();
  const RGB G = lineEmission(
      p,
      [&](const Vec3& wi, double* phPdf) {
        *phPdf = ph.eval(dot(r.d, wi));
        return RGB(*phPdf);
      },
      sel, 1.0, alpha, u1, u2, rng, ts);
  if (G.isBlack()) return RGB(0.0);
  const RGB T = media.transmittance(r, t, rng, *ts.media);
  return T * sigmaS * G * (w / pdf);
}

RGB PathIntegrator::directMedium(const Vec3& p, const Vec3& d, const PhaseFunction& ph, const double* phi, double wFF,
                                 double alpha, PathSamples& samples, RNG& rng, ThreadState& ts) const {
  const double uSel = rng.uniform();
  double u1, u2;
  samples.get2D(&u1, &u2);
  const LightSampleContext ctx{p, Vec3(0, 0, 0)};
  double sel = 0;
  const int li = lightSampler_.select(ctx, uSel, &sel, phi);
  if (li < 0 || sel <= 0) return RGB(0.0);
  if (li == volumeLight_) {
    // Format 1.1: the emissive media, along the sampled line; wFF is the
    // free flight's weight against the equiangular technique here.
    return wFF * lineEmission(
                     p,
                     [&](const Vec3& wi, double* pdf) {
                       *pdf = ph.eval(dot(d, wi));
                       return RGB(*pdf);
                     },
                     sel, sel, alpha, u1, u2, rng, ts);
  }
  LightSample ls;
  if (!scene_.lights->sampleLight(li, p, u1, u2, &ls)) return RGB(0.0);
  ls.pdf *= sel;
  const double f = ph.eval(dot(ls.wi, d));  // cos t between light's travel directions
  if (f <= 0 || ls.Li.isBlack()) return RGB(0.0);
  const RGB Tr = shadowTransmittance(scene_, p, p, ls, rng, ts);
  if (Tr.isBlack()) return RGB(0.0);
  const double w = ls.isDelta ? 1.0 : powerHeuristic(ls.pdf, f);
  return ls.Li * Tr * (f * w / ls.pdf);
}

RGB PathIntegrator::directSurface(const Vec3& p, const Vec3& wo, const Vec3& ns, const Vec3& ng, int material,
                                  const double* phi, double alpha, PathSamples& samples, RNG& rng,
                                  ThreadState& ts) const {
  const double uSel = rng.uniform();
  double u1, u2;
  samples.get2D(&u1, &u2);
  const LightSampleContext ctx{p, ns};
  double sel = 0;
  const int li = lightSampler_.select(ctx, uSel, &sel, phi);
  if (li < 0 || sel <= 0) return RGB(0.0);
  const Material& m = scene_.material(material);
  if (li == volumeLight_) {
    // Format 1.1: the emissive media, along the sampled line from the side
    // the diffuse material reflects to (wo's).
    return lineEmission(
        offsetRayOrigin(p, ng, wo),
        [&](const Vec3& wi, double* pdf) {
          *pdf = m.pdf(wo, wi, ns, ng);
          return m.eval(wo, wi, ns, ng);
        },
        sel, sel, alpha, u1, u2, rng, ts);
  }
  LightSample ls;
  if (!scene_.lights->sampleLight(li, p, u1, u2, &ls)) return RGB(0.0);
  ls.pdf *= sel;
  const RGB f = m.eval(wo, ls.wi, ns, ng);
  if (f.isBlack() || ls.Li.isBlack()) return RGB(0.0);
  const RGB Tr = shadowTransmittance(scene_, offsetRayOrigin(p, ng, ls.wi), p, ls, rng, ts);
  if (Tr.isBlack()) return RGB(0.0);
  const double w = ls.isDelta ? 1.0 : powerHeuristic(ls.pdf, m.pdf(wo, ls.wi, ns, ng));
  return f * ls.Li * Tr * (w / ls.pdf);
}

// Survival probability follows the throughput, so it never cuts paths of
// weight 1 (albedo-1 media stay exact; no 0.95 cap as in Mitsuba). The
// throughput is taken without the 1/eta^2 radiance scale of refractions
// (etaScale, as pbrt-v4 and Mitsuba do): inside glass beta drops to 0.44
// and is restored on the way out, and rouletting on that alone turned
// paths through a glass sphere into fireflies. Roulette starts at depth 5,
// as Mitsuba 3's rr_depth: starting at 3 (pbrt-v4 starts at 2) cost the
// indirectly lit, dark regions most (per-sample variance in the darkest
// tenth of cornell-smoke 1.30x Mitsuba's, 0.92x from depth 5, for 1.22x the
// time per sample; docs/performance.md).
//
// Survivors are raised to the throughput w (render.roulette_weight; paths
// above it are not rouletted): survival probability m / w, weight w / m, so
// the expectation is unchanged for any w in (0, 1]. w = 1 is the classic
// rule. With emissive media it is kEmissiveRouletteWeight: a path whose
// throughput had decayed to m < 1 came back at weight 1 and picked up the
// fire's emission (radiance ~1 where the smoke around it is ~0.03), which
// made 41 of the fireball's 56 outliers in 256 x 1 spp (all at depth >= 5,
// all with max(beta) exactly 1; docs/performance.md "Fire-lit smoke").
constexpr int kRouletteDepth = 5;
static bool russianRoulette(int depth, RGB& beta, double etaScale, double w, RNG& rng) {
  if (beta.isBlack()) return false;
  if (depth < kRouletteDepth) return true;
  const double m = beta.maxComponent() * etaScale;
  if (m >= w) return true;
  if (rng.uniform() >= m / w) return false;
  beta *= w / m;
  return true;
}

// The state of one camera path between the steps of Li.
struct PathIntegrator::PathState {
  RadianceSample out;
  RGB beta{1.0};
  double etaScale = 1;  // product of eta^2 over refractions
  // Pass routing: count non-specular events; which kind came first; whether
  // specular bounces followed the first one (then light is a caustic there).
  int nonSpecular = 0;
  bool firstInVolume = false, specularSinceFirst = false;
  SpectralMIS spectral;
  int hero = 0;
  int depth = 0;
  bool specularBounce = true;  // emitters seen directly or via delta BSDFs take full weight
  double prevPdf = 0;
  // The continuation's pdf that MIS against NEE towards emission compares:
  // prevPdf, or with guiding the mixture's (the lights' MIS keeps prevPdf,
  // the unmixed pdf: any weights that sum to 1 per direction are unbiased).
  double prevPdfEm = 0;
  LightSampleContext prev;  // the last scattering vertex, as next-event estimation saw it there
  // Light-selection factors at prev (LightVisibility), computed once for its
  // NEE and reused by the MIS pmf when the next ray hits a light.
  double phiBuf[LightVisibility::kMaxLights];
  const double* prevPhi = nullptr;
  Ray ray;

  int passOf(bool nee) const {
    if (nonSpecular == 0) return kPassEmission;
    if (nonSpecular == 1 && !nee && specularSinceFirst) return kPassCaustics;
    if (nonSpecular == 1) return firstInVolume ? kPassVolumeDirect : kPassSurfaceDirect;
    return firstInVolume ? kPassVolumeIndirect : kPassSurfaceIndirect;
  }
};

RadianceSample PathIntegrator::Li(const Ray& cameraRay, PathSamples& samples, RNG& rng, ThreadState& ts) const {
  const MediaSystem& media = scene_.media;
  PathState st;
  st.hero = int(rng.uniformInt(3));
  st.ray = cameraRay;
  ts.stats.add(kStatCameraPaths);

  for (bool primary = true;; primary = false) {
    SurfaceHit hit;
    ts.stats.add(kStatRays);
    const bool hitSurface = scene_.geometry->intersect(st.ray, kInfinity, &hit);
    const double tMax = hitSurface ? hit.t : kInfinity;
    if (primary) {
      st.out.alpha = hitSurface ? 1.0 : 1.0 - media.transmittance(st.ray, kInfinity, rng, *ts.media).average();
      if (hitSurface) st.out.depth = hit.t;
    }
    if (!media.empty()) {
      const FlightOutcome f = trackMedium(st, tMax, primary, samples, rng, ts);
      if (f == FlightOutcome::End) break;
      if (f == FlightOutcome::Scattered) continue;  // st.ray is the continuation
    }
    if (!hitSurface || hit.light >= 0) {  // quad lights are opaque and reflect nothing
      emitterHit(st, hitSurface, hit);
      break;
    }
    if (!surfaceInteraction(st, hit, samples, rng, ts)) break;
    if (!russianRoulette(st.depth, st.beta, st.etaScale, rouletteWeight_, rng)) break;
  }
  return st.out;
}

PathIntegrator::FlightOutcome PathIntegrator::trackMedium(PathState& st, double tMax, bool primary,
                                                          PathSamples& samples, RNG& rng, ThreadState& ts) const {
  const MediaSystem& media = scene_.media;
  const bool emissiveNee = volumeLight_ >= 0;  // format 1.1: emissive media as a light
  const Ray& ray = st.ray;
  // Format 1.1: emission seen from the camera (or through specular
  // bounces, where no NEE competes) as ratio tracking's expected value
  // along the whole line; the pick-up along the flight then stays off.
  const bool lineEmission = media.emissive() && st.specularBounce;
  if (lineEmission) st.out.add(st.passOf(false), st.beta * media.emissionAlong(ray, tMax, rng, *ts.media));
  // Format 1.1: in-scattered emission by a second distance technique
  // towards the emission, MIS against the free flight's vertex below
  // (integrators/emission_distance.h); only where that vertex could
  // still take NEE (depth < max_depth).
  EmissionDistance ed;
  const bool edActive =
      emissiveNee && emissionDistanceMis_ && st.depth < maxDepth_ && ed.begin(media, ray, tMax, rng, *ts.media);
  if (edActive) {
    const int pass =
        st.nonSpecular == 0 ? kPassVolumeDirect : (st.firstInVolume ? kPassVolumeIndirect : kPassSurfaceIndirect);
    st.out.add(pass, st.beta * equiangularEmission(ray, ed, guideAt(st.depth + 1), rng, ts));
  }
  // The pick-up's MIS against NEE towards the volume light at the previous
  // vertex: NEE's density there is P_N times the light's selection
  // probability, and the power heuristic on (sel P_N, p) equals the one on
  // (P_N, p / sel) that sampleFreeFlight evaluates.
  double misDirPdf = 0;
  if (emissiveNee && !st.specularBounce) {
    const double sel = volumeLightPmf(st.prev, st.prevPhi);
    misDirPdf = sel > 0 ? st.prevPdfEm / sel : 0.0;
  }
  const FreeFlight ff = media.sampleFreeFlight(ray, tMax, rng, *ts.media, st.hero,
                                               media.emissive() && !lineEmission ? &st.spectral.rMedium : nullptr,
                                               misDirPdf, /*albedoWeighted=*/true);
  // Format 1.1: volume emission picked up along the flight.
  if (!ff.Le.isBlack()) st.out.add(st.passOf(false), st.beta * ff.Le);
  if (primary && ff.event != FreeFlight::Event::Escaped) st.out.depth = ff.t;
  if (ff.event == FreeFlight::Event::Absorbed) return FlightOutcome::End;
  if (!st.spectral.apply(ff.weight, &st.beta)) return FlightOutcome::End;
  if (ff.event != FreeFlight::Event::Scattered) return FlightOutcome::Surface;
  const double wFF = edActive ? ed.weightFreeFlight(ff.t) : 1.0;
  return scatterInMedium(st, ff, wFF, samples, rng, ts) ? FlightOutcome::Scattered : FlightOutcome::End;
}

bool PathIntegrator::scatterInMedium(PathState& st, const FreeFlight& ff, double wFF, PathSamples& samples, RNG& rng,
                                     ThreadState& ts) const {
  st.beta *= ff.albedo;  // albedo weighting: absorption in the throughput, roulette below ends faint paths
  if (st.beta.isBlack()) return false;
  ts.stats.add(kScatterEvents);
  if (++st.depth > maxDepth_) return false;
  if (++st.nonSpecular == 1) st.firstInVolume = true;
  const Vec3 d = st.ray.d;
  const Vec3 p = st.ray.at(ff.t);
  const PhaseFunction& ph = *ff.phase;
  // Next-event estimation: one light (the emissive media among them) by
  // its importance at p.
  st.prevPhi = visibility_.factors(p, st.phiBuf);
  st.out.add(st.passOf(true), st.beta * directMedium(p, d, ph, st.prevPhi, wFF, guideAt(st.depth), samples, rng, ts));
  return samplePhaseContinuation(st, p, ph, samples, rng, ts);
}

bool PathIntegrator::samplePhaseContinuation(PathState& st, const Vec3& p, const PhaseFunction& ph,
                                             PathSamples& samples, RNG& rng, ThreadState& ts) const {
  const Vec3 d = st.ray.d;
  double pdf = 0;
  double u1, u2;
  samples.get2D(&u1, &u2);
  Vec3 wi = ph.sample(d, u1, u2, &pdf);
  // Exact sampling: phase / pdf == 1, beta unchanged.
  double pdfEm = pdf;
  if (const double alpha = guideAt(st.depth); alpha > 0) {
    // Format 1.1: a one-sample mixture with directions towards the
    // emission; f / p = phase / ((1 - alpha) phase + alpha P_N).
    double pN = -1;
    if (rng.uniform() < alpha && !sampleEmissionDirection(p, &wi, &pN, rng, ts)) return false;
    if (pN < 0) pN = scene_.lights->light(size_t(volumeLight_)).pdfLine(p, wi, *ts.media);
    pdf = ph.eval(dot(d, wi));
    pdfEm = (1 - alpha) * pdf + alpha * pN;
    if (!(pdf > 0) || !(pdfEm > 0)) return false;
    st.beta *= pdf / pdfEm;
  }
  st.specularBounce = false;
  st.prevPdf = pdf;
  st.prevPdfEm = pdfEm;
  st.prev = {p, Vec3(0, 0, 0)};
  st.ray = Ray{p, wi};
  return russianRoulette(st.depth, st.beta, st.etaScale, rouletteWeight_, rng);
}

void PathIntegrator::emitterHit(PathState& st, bool hitSurface, const SurfaceHit& hit) const {
  const Lights& lights = *scene_.lights;
  if (!hitSurface) {
    if (lights.hasEnvironment()) {
      const double w =
          st.specularBounce
              ? 1.0
              : powerHeuristic(st.prevPdf,
                               lightSampler_.pmf(st.prev, lights.environmentIndex(), st.prevPhi) * uniformSpherePdf());
      st.out.add(st.passOf(false), st.beta * lights.environmentRadiance() * w);
    }
    return;
  }
  const RGB Le = lights.quadEmission(hit.light, st.ray.d);
  if (Le.isBlack()) return;
  const double lightPdf = st.specularBounce ? 0.0
                                            : lightSampler_.pmf(st.prev, hit.light, st.prevPhi) *
                                                  lights.quadSolidAnglePdf(hit.light, st.prev.p, hit.p);
  const double w = st.specularBounce ? 1.0 : powerHeuristic(st.prevPdf, lightPdf);
  st.out.add(st.passOf(false), st.beta * Le * w);
}

bool PathIntegrator::surfaceInteraction(PathState& st, const SurfaceHit& hit, PathSamples& samples, RNG& rng,
                                        ThreadState& ts) const {
  if (++st.depth > maxDepth_) return false;
  const Material& m = scene_.material(hit.material);
  const Vec3 wo = -st.ray.d;
  if (!m.isSpecular()) {
    // Next-event estimation: one light (the emissive media among them) by
    // its importance at the hit.
    if (++st.nonSpecular == 1) st.firstInVolume = false;
    st.prevPhi = visibility_.factors(hit.p, st.phiBuf);
    st.out.add(st.passOf(true), st.beta * directSurface(hit.p, wo, hit.ns, hit.ng, hit.material, st.prevPhi,
                                                        guideAt(st.depth), samples, rng, ts));
  } else if (st.nonSpecular > 0) {
    st.specularSinceFirst = true;
  }
  return sampleSurfaceContinuation(st, hit, m, samples, rng, ts);
}

bool PathIntegrator::sampleSurfaceContinuation(PathState& st, const SurfaceHit& hit, const Material& m,
                                               PathSamples& samples, RNG& rng, ThreadState& ts) const {
  const Vec3 wo = -st.ray.d;
  BSDFSample bs;
  const double uc = rng.uniform();
  double u1, u2;
  samples.get2D(&u1, &u2);
  const double alpha = m.isSpecular() ? 0.0 : guideAt(st.depth);
  if (alpha > 0) {
    // Format 1.1: a one-sample mixture of BSDF sampling and directions
    // towards the emission (from the origin NEE uses; a diffuse
    // material reflects only to wo's side, where the ray starts there too).
    const Vec3 o = offsetRayOrigin(hit.p, hit.ng, wo);
    double pN = -1;
    if (rng.uniform() < alpha) {
      if (!sampleEmissionDirection(o, &bs.wi, &pN, rng, ts)) return false;
    } else if (!m.sample(wo, hit.ns, hit.ng, uc, u1, u2, TransportMode::Radiance, &bs)) {
      return false;
    }
    if (pN < 0) pN = scene_.lights->light(size_t(volumeLight_)).pdfLine(o, bs.wi, *ts.media);
    const RGB f = m.eval(wo, bs.wi, hit.ns, hit.ng);
    bs.pdf = m.pdf(wo, bs.wi, hit.ns, hit.ng);
    const double pdfMix = (1 - alpha) * bs.pdf + alpha * pN;
    if (f.isBlack() || !(bs.pdf > 0) || !(pdfMix > 0)) return false;
    bs.weight = f * (1.0 / pdfMix);
    bs.specular = false;
    bs.etaSq = 1;
    st.prevPdfEm = pdfMix;
  } else if (!m.sample(wo, hit.ns, hit.ng, uc, u1, u2, TransportMode::Radiance, &bs)) {
    return false;
  }
  st.beta *= bs.weight;
  st.etaScale *= bs.etaSq;
  st.specularBounce = bs.specular;
  st.prevPdf = bs.pdf;
  if (!(alpha > 0)) st.prevPdfEm = bs.pdf;
  st.prev = {hit.p, hit.ns};
  st.ray = Ray{offsetRayOrigin(hit.p, hit.ng, bs.wi), bs.wi};
  return true;
}

}  // namespace murk
