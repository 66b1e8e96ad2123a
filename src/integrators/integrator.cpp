#include "integrators/integrator.h"

#include "core/error.h"
#include "integrators/path.h"
#include "integrators/photon.h"
#include "world/scene.h"

namespace murk {

const StatCounter kStatRays("rays", StatKind::Sum, "rays", "surface intersection and occlusion queries");
const StatCounter kStatCameraPaths("camera_paths", StatKind::Sum, "paths", "camera rays started by the integrator");

const char* passName(int pass) {
  static const char* names[kPassCount] = {"emission",       "volume_direct",    "volume_indirect",
                                          "surface_direct", "surface_indirect", "caustics"};
  return names[pass];
}

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene) {
  const std::string& name = scene.settings().integrator;
  if (name == "path") return std::make_unique<PathIntegrator>(scene);
  if (name == "photon") return std::make_unique<PhotonIntegrator>(scene);
  fail(scene.sourceName(), ": render.integrator: unknown integrator \"", name, "\"");
}

}  // namespace murk
