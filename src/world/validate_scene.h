// Checks of a built scene that need its extent: light powers, optical depth
// of homogeneous media, ray-march step counts (core/limits.h).
#pragma once

#include "world/scene.h"

namespace murk {

// Throws murk::Error "<file>: <json.path>: ..." naming the setting.
void validateRenderable(const Scene& scene);

}  // namespace murk
