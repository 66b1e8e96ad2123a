// Range checks of a parsed scene against core/limits.h (see the .cpp).
#pragma once

#include "scene/scene_desc.h"

namespace murk {

// Throws murk::Error "<file>: <json.path>: expected ..., got ..." for the
// first value past a limit in core/limits.h.
void validateSceneLimits(const SceneDesc& scene);

}  // namespace murk
