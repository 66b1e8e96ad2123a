// One light: everything a light type does, in one class per type
// (point_light.cpp, quad_light.cpp, directional_light.cpp,
// environment_light.cpp). An emissive medium or a new light type is one more
// implementation of this interface.
//
// Directions: wi points from the receiving point towards the light; photon
// rays travel away from it. Solid-angle pdfs are per steradian; for delta
// lights (point, directional) the "pdf" of a sample is 1 and pdfLi is 0.
#pragma once

#include <memory>
#include <vector>

#include "core/math.h"
#include "core/rng.h"
#include "scene/scene_desc.h"

namespace murk {

struct MediaContext;

struct LightSample {
  Vec3 wi;  // unit direction from the shading point to the light
  double dist = kInfinity;
  RGB Li;          // incident radiance (or irradiance for delta lights)
  double pdf = 0;  // solid-angle pdf (times the selection probability
                   // where a selection made it); for delta lights 1 (or the selection)
  bool isDelta = false;
  int light = -1;
};

// A photon leaving a light: flux is the light's power divided by its
// selection probability (divide by the number emitted to get per-photon flux).
struct PhotonRay {
  Ray ray;
  RGB flux;
  int light = -1;
};

// Where light is gathered: a point and, at a surface, its normal (zero in a
// medium, where light from every direction counts).
struct LightSampleContext {
  Vec3 p;
  Vec3 n;
};

// pbrt-v4's LightBounds: emission from inside the sphere (centre, radius)
// into directions within theta_o + theta_e of the cone axis w, with
// irradiance at distance d at most about phi / d^2 (light_sampler.cpp).
struct LightBounds {
  Vec3 centre;
  double radius = 0;
  double phi = 0;
  Vec3 w{0, 0, 1};
  double cosThetaO = -1;  // normals within theta_o of w (-1: any direction)
  double cosThetaE = 0;   // emission within theta_e of a normal (0: a hemisphere)
  bool twoSided = false;

  double importance(const LightSampleContext& ctx) const;
};

class Light {
 public:
  virtual ~Light() = default;

  virtual bool isDelta() const = 0;
  // At infinity (environment, directional): not hit by rays; emission
  // and power are taken over the scene's bounding sphere.
  virtual bool isInfinite() const = 0;

  // Samples a direction towards the light as seen from p (u1, u2 in [0, 1));
  // s->pdf is the solid-angle pdf (1 for delta lights). False when the
  // sample carries nothing (the back of a quad).
  virtual bool sampleLi(const Vec3& p, double u1, double u2, LightSample* s) const = 0;
  // The solid-angle pdf that sampleLi from p gives the direction wi that
  // reaches the light at q (q is unused by lights at infinity); 0 for delta
  // lights.
  virtual double pdfLi(const Vec3& p, const Vec3& wi, const Vec3& q) const = 0;
  // Radiance along a ray travelling d that reaches the light (hits a quad,
  // or escapes to the environment); 0 for delta lights.
  virtual RGB Le(const Vec3& d) const = 0;

  // Emitted power per channel (W); lights at infinity over the disk of the
  // scene's bounding sphere; a volume light its emissive-voxel sampler's
  // bound (the same in every channel).
  virtual RGB power(const BoundingSphere& scene) const = 0;
  // A photon (u1..u4 in [0, 1)) with flux power / sel in expectation (point:
  // uniform directions; quad: uniform area, cosine directions; at infinity:
  // a disk covering the scene's bounding sphere, just outside it; a volume
  // light: a point x of the emissive-voxel sampler with flux
  // 4 pi eps(x) / (pdf(x) sel), uniform directions). Lights that need more
  // random numbers than u1..u4 (a volume light: three more) draw them from
  // rng, after u1..u4; the others leave rng alone. ctx: the media's
  // per-thread lookups (a volume light reads eps(x) through it).
  virtual bool emit(double u1, double u2, double u3, double u4, RNG& rng, MediaContext& ctx,
                    const BoundingSphere& scene, double sel, PhotonRay* out) const = 0;
  // Whether emitTowards is defined for this light (every light type here:
  // a volume light aims from the point its sampler draws). Callers must not
  // call emitTowards when this is false.
  virtual bool canAim() const { return true; }
  // Aimed emission: directions (or, at infinity, positions) drawn towards
  // one of the target spheres chosen uniformly; flux divides by sel times
  // that pdf. The support is exactly the rays that meet a target. Only for
  // lights with canAim(). ctx: the media's per-thread lookups (a volume
  // light reads eps(x) through it).
  virtual bool emitTowards(const std::vector<BoundingSphere>& targets, const BoundingSphere& scene, double sel,
                           RNG& rng, MediaContext& ctx, PhotonRay* out) const = 0;
  // Whether the integrators already see this light's emission along every
  // ray they march or gather (an emissive medium: the camera's marcher and
  // final-gather rays pick up eps directly), so that its photons must carry
  // scattered light only (the photon tracer routes their first event as
  // indirect light).
  virtual bool photonsScatteredOnly() const { return false; }

  // Importance for next-event selection at ctx (LightSampler): > 0 wherever
  // the light can light ctx.
  virtual double importance(const LightSampleContext& ctx) const = 0;
  // A smooth, deterministic stand-in for the light arriving at x, ignoring
  // visibility (the photon marcher's step control).
  virtual double unoccludedProxy(const Vec3& x) const = 0;

  // A light spread through a volume (an emissive medium,
  // world/medium_light.h) is seen along whole lines: a sample picks only a
  // direction wi from p, with the solid-angle pdf P_N(p, wi) of the
  // directions its points give (media/emission_line_pdf.h), and the
  // radiance it brings is the emission along that line up to the first
  // surface, transmittance included (MediaSystem::emissionAlong), which
  // the caller estimates. Both need the media's per-thread lookups. The
  // point-sampling functions above do nothing for such a light (sampleLi
  // false, pdfLi and Le 0); it emits photons like any other light (emit).
  virtual bool isVolume() const { return false; }
  // s->pdf = P_N(p, wi) (no selection); s->Li = 1, s->dist infinite. False
  // when no direction could be drawn.
  virtual bool sampleLine(const Vec3& p, double u1, double u2, RNG& rng, MediaContext& ctx, LightSample* s) const {
    return false;
  }
  virtual double pdfLine(const Vec3& p, const Vec3& wi, MediaContext& ctx) const { return 0; }
};

std::unique_ptr<Light> makePointLight(const LightDesc& d);
std::unique_ptr<Light> makeQuadLight(const LightDesc& d);
std::unique_ptr<Light> makeDirectionalLight(const LightDesc& d);
std::unique_ptr<Light> makeEnvironmentLight(const LightDesc& d);
std::unique_ptr<Light> makeLight(const LightDesc& d);

// Aimed emission's densities (aim.cpp): the mixture "pick a target
// uniformly, then a direction in the cone it subtends from x" (solid angle),
// and "pick a target uniformly, then a point on the disk it projects to
// along d" (area, in the plane perpendicular to d).
double coneMixturePdf(const std::vector<BoundingSphere>& targets, const Vec3& x, const Vec3& w);
Vec3 sampleCone(const std::vector<BoundingSphere>& targets, const Vec3& x, RNG& rng);
double diskMixturePdf(const std::vector<BoundingSphere>& targets, const Vec3& o, const Vec3& d);
// Whether the ray (from its origin on) meets any of the spheres: exactly the
// support of the aimed densities above.
bool rayMeetsAny(const std::vector<BoundingSphere>& targets, const Ray& r);
// Lights at infinity: a ray along d from a point uniform on the disk of the
// scene's bounding sphere, just outside it (u1, u2 in [0, 1)).
Ray rayFromSceneDisk(const Vec3& d, const BoundingSphere& scene, double u1, double u2);
// Aimed: from a point uniform on the disk one of the targets (chosen
// uniformly) projects to along d, started behind the whole scene.
Ray aimedRayAlong(const Vec3& d, const std::vector<BoundingSphere>& targets, const BoundingSphere& scene, RNG& rng);

}  // namespace murk
