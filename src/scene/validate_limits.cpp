// Range checks on a parsed scene against core/limits.h: every coordinate,
// size, radiance and count that would otherwise reach Embree, the camera,
// the majorants or an allocation as a value that cannot be rendered (an
// overflowing product, a NaN ray, a loop of 2^31 samples) is refused here,
// naming the file and JSON path. Runs after the parser's own type checks.
#include "scene/validate_limits.h"

#include <cmath>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/limits.h"

namespace murk {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

struct Checker {
  const SceneDesc& s;

  [[noreturn]] void bad(const std::string& path, const std::string& what) const {
    fail(s.sourceName, ": ", path, ": ", what);
  }

  void coordinate(const std::string& path, double v, double limit = limits::kMaxCoordinate,
                  const char* noun = "coordinates") const {
    if (!(std::abs(v) <= limit))
      bad(path, "expected " + std::string(noun) + " of magnitude <= " + num(limit) + ", got " + num(v));
  }
  void point(const std::string& path, const Vec3& p, const char* noun = "coordinates") const {
    for (int a = 0; a < 3; ++a) coordinate(path + "[" + std::to_string(a) + "]", p[a], limits::kMaxCoordinate, noun);
  }
  void radiance(const std::string& path, const RGB& c) const {
    for (int i = 0; i < 3; ++i)
      if (!(c[i] <= limits::kMaxRadiance))
        bad(path, "expected components <= " + num(limits::kMaxRadiance) +
                      " (larger values overflow the float image), got " + num(c[i]));
  }
  void sigma(const std::string& path, const RGB& c, double scale) const {
    for (int i = 0; i < 3; ++i)
      if (!(c[i] * scale <= limits::kMaxSigma))
        bad(path, "expected components <= " + num(limits::kMaxSigma) + " per unit length" +
                      (scale != 1 ? " after density_scale " + num(scale) : std::string()) + ", got " +
                      num(c[i] * scale));
  }
  void count(const std::string& path, int64_t v, int64_t limit, const char* why) const {
    if (v > limit) bad(path, "expected at most " + std::to_string(limit) + " (" + why + "), got " + std::to_string(v));
  }
  void transform(const std::string& path, const Affine& t) const {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j)
        if (!(std::abs(t.m[i][j]) <= limits::kMaxCoordinate))
          bad(path, "expected transform entries of magnitude <= " + num(limits::kMaxCoordinate) + ", got " +
                        num(t.m[i][j]) + " (row " + std::to_string(i) + ", column " + std::to_string(j) + ")");
  }
};

}  // namespace

void validateSceneLimits(const SceneDesc& s) {
  const Checker c{s};
  const CameraDesc& cam = s.camera;
  c.point("camera.position", cam.position);
  c.point("camera.look_at", cam.lookAt);
  c.point("camera.up", cam.up);
  c.count("camera.resolution[0]", cam.width, limits::kMaxResolution, "the largest image side");
  c.count("camera.resolution[1]", cam.height, limits::kMaxResolution, "the largest image side");
  c.count("camera.resolution", int64_t(cam.width) * cam.height, limits::kMaxPixels, "pixels in an image");

  // Format 1.1: a shutter of more than kMaxShutterSeconds only makes motion
  // blur's majorant dilation (displacement = |V| x scale x time) unbounded.
  c.coordinate("camera.shutter[0]", cam.shutterOpen, limits::kMaxShutterSeconds, "times (seconds)");
  c.coordinate("camera.shutter[1]", cam.shutterClose, limits::kMaxShutterSeconds, "times (seconds)");

  c.count("lights", int64_t(s.lights.size()), limits::kMaxLights, "lights in a scene");
  for (const LightDesc& l : s.lights) {
    const std::string& p = l.jsonPath;
    switch (l.type) {
      case LightDesc::Type::Point:
        c.point(p + ".position", l.position);
        c.radiance(p + ".intensity", l.intensity);
        break;
      case LightDesc::Type::Quad: {
        c.point(p + ".corner", l.corner);
        c.point(p + ".u", l.u, "edge components");
        c.point(p + ".v", l.v, "edge components");
        c.radiance(p + ".radiance", l.radiance);
        const double power = l.radiance.maxComponent() * length(cross(l.u, l.v)) * kPi;
        if (!(power <= limits::kMaxPower))
          c.bad(p + ".radiance", "expected an emitted power (radiance x area x pi) <= " + num(limits::kMaxPower) +
                                     ", got " + num(power));
        break;
      }
      case LightDesc::Type::Directional: c.radiance(p + ".irradiance", l.irradiance); break;
      case LightDesc::Type::Environment: c.radiance(p + ".radiance", l.radiance); break;
    }
  }

  c.count("materials", int64_t(s.materials.size()), limits::kMaxMaterials, "materials in a scene");
  c.count("shapes", int64_t(s.shapes.size()), limits::kMaxShapes, "shapes in a scene");
  for (const ShapeDesc& sh : s.shapes) {
    const std::string& p = sh.jsonPath;
    switch (sh.type) {
      case ShapeDesc::Type::Sphere:
        c.point(p + ".center", sh.center);
        c.coordinate(p + ".radius", sh.radius, limits::kMaxCoordinate, "a radius");
        break;
      case ShapeDesc::Type::Quad:
        c.point(p + ".corner", sh.corner);
        c.point(p + ".u", sh.u, "edge components");
        c.point(p + ".v", sh.v, "edge components");
        break;
      case ShapeDesc::Type::Box:
        c.point(p + ".min", sh.min);
        c.point(p + ".max", sh.max);
        break;
      case ShapeDesc::Type::Mesh: c.transform(p + ".transform", sh.transform); break;
    }
  }

  for (const MediumDesc& m : s.media) {
    const std::string& p = m.jsonPath;
    if (m.type == MediumDesc::Type::Vdb) {
      if (!(m.densityScale <= limits::kMaxSigma))
        c.bad(p + ".density_scale", "expected a number <= " + num(limits::kMaxSigma) + ", got " + num(m.densityScale));
      c.transform(p + ".transform", m.transform);
      if (m.emission.enabled) {
        c.coordinate(p + ".emission.scale", m.emission.scale, limits::kMaxRadiance, "an emission scale");
        c.radiance(p + ".emission.color", m.emission.color);
        if (m.emission.blackbody) {
          c.coordinate(p + ".emission.blackbody.scale", m.emission.temperatureScale, limits::kMaxTemperature,
                       "a temperature scale");
          c.coordinate(p + ".emission.blackbody.offset", m.emission.temperatureOffset, limits::kMaxTemperature,
                       "a temperature offset (kelvin)");
        }
      }
      if (m.velocity.enabled)
        c.coordinate(p + ".velocity.scale", m.velocity.scale, limits::kMaxCoordinate, "a velocity scale");
    } else if (m.bounded) {
      c.point(p + ".min", m.min);
      c.point(p + ".max", m.max);
    }
    const double scale = m.type == MediumDesc::Type::Vdb ? m.densityScale : 1.0;
    c.sigma(p + ".sigma_a", m.sigmaA, scale);
    c.sigma(p + ".sigma_s", m.sigmaS, scale);
  }

  const RenderDesc& r = s.render;
  c.count("render.spp", r.spp, limits::kMaxSpp, "samples per pixel");
  if (r.adaptiveMaxSpp) c.count("render.adaptive.max_spp", *r.adaptiveMaxSpp, limits::kMaxSpp, "samples per pixel");
  c.count("render.max_depth", r.maxDepth, limits::kMaxDepth, "scattering events per path");
  c.count("render.gather.k", r.gatherK, limits::kMaxGatherK, "photons per estimate");
  c.count("render.final_gather.rays", r.finalGatherRays, limits::kMaxFinalGatherRays, "rays per final gather");
  if (r.marchShadowRays)
    c.count("render.march.shadow_rays", *r.marchShadowRays, limits::kMaxShadowRays, "shadow rays per march step");
  const std::pair<const char*, const std::optional<int64_t>*> maps[] = {{"direct", &r.photonsDirect},
                                                                        {"indirect", &r.photonsIndirect},
                                                                        {"caustic", &r.photonsCaustic},
                                                                        {"volume", &r.photonsVolume},
                                                                        {"volume_caustic", &r.photonsVolumeCaustic}};
  for (const auto& [key, n] : maps)
    if (*n) c.count(std::string("render.photons.") + key, **n, limits::kMaxPhotons, "photons per map");
}

}  // namespace murk
