#include "integrators/integrator.h"

#include "core/error.h"
#include "integrators/path.h"
#include "integrators/photon.h"
#include "render/scene.h"

namespace murk {

std::unique_ptr<Integrator> makeIntegrator(const Scene& scene) {
  const std::string& name = scene.desc.render.integrator;
  if (name == "path") return std::make_unique<PathIntegrator>(scene);
  if (name == "photon") return std::make_unique<PhotonIntegrator>(scene);
  fail(scene.desc.sourceName, ": render.integrator: unknown integrator \"", name, "\"");
}

}  // namespace murk
