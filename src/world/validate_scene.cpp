#include "world/validate_scene.h"

#include <cmath>

#include "core/error.h"
#include "core/limits.h"

namespace murk {

void validateRenderable(const Scene& scene) {
  const SceneDesc& d = scene.desc;
  const std::string& src = d.sourceName;
  const double R = scene.lights ? scene.lights->sceneRadius() : 0.5 * length(scene.bounds.diagonal());

  // Emitted power (as the photon tracer distributes it) must stay far from
  // float overflow; radiance itself was bounded by the parser.
  for (const LightDesc& l : d.lights) {
    double power = 0;
    const char* key = "radiance";
    switch (l.type) {
      case LightDesc::Type::Point:
        power = 4 * kPi * l.intensity.maxComponent();
        key = "intensity";
        break;
      case LightDesc::Type::Quad: power = kPi * length(cross(l.u, l.v)) * l.radiance.maxComponent(); break;
      case LightDesc::Type::Directional:
        power = kPi * R * R * l.irradiance.maxComponent();
        key = "irradiance";
        break;
      case LightDesc::Type::Environment: power = kPi * kPi * R * R * l.radiance.maxComponent(); break;
    }
    if (!(power <= limits::kMaxPower))
      fail(src, ": ", l.jsonPath, ".", key, ": the light's emitted power over the scene (radius ", R, ") is ", power,
           ", more than ", limits::kMaxPower, " (photon powers and pixels would overflow)");
  }

  // Free-flight sampling takes about (optical depth) steps through a medium.
  double mediaDiag = 0;
  for (size_t i = 0; i < scene.media.size() && i < d.media.size(); ++i) {
    const MediumDesc& m = d.media[i];
    BBox b = scene.media.medium(i).bounds();
    if (!isFinite(b.lo) || !isFinite(b.hi)) b = scene.bounds;  // all of space: what rays cross
    const double diag = b.empty() ? 0 : length(b.diagonal());
    if (std::isfinite(diag)) mediaDiag = std::max(mediaDiag, diag);
    if (m.type != MediumDesc::Type::Homogeneous) continue;  // VDB media check in loadVdbMedium
    const double sigmaT = (m.sigmaA + m.sigmaS).maxComponent();
    if (!(sigmaT * diag <= limits::kMaxOpticalDepth))
      fail(src, ": ", m.jsonPath, ".sigma_s: the optical depth across the medium (sigma_t ", sigmaT, " x extent ", diag,
           ") is ", sigmaT * diag, ", more than ", limits::kMaxOpticalDepth,
           " (free-flight sampling would not finish)");
  }

  // Ray-march steps across the largest medium.
  if (mediaDiag > 0) {
    const RenderDesc& r = d.render;
    const std::pair<const char*, const std::optional<double>*> steps[] = {{"render.march.step", &r.marchStep},
                                                                          {"render.march.min_step", &r.marchMinStep}};
    for (const auto& [key, h] : steps)
      if (*h && !(mediaDiag / **h <= limits::kMaxMarchSteps))
        fail(src, ": ", key, ": a step of ", **h, " takes ", mediaDiag / **h, " steps across the media (extent ",
             mediaDiag, "), more than ", limits::kMaxMarchSteps,
             "; use a step >= ", mediaDiag / limits::kMaxMarchSteps);
  }
}

}  // namespace murk
