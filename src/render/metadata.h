// The EXR header of a render: every setting that shaped the image, so the
// file explains itself. One definition for the CLI and the Python module.
#pragma once

#include <map>
#include <string>

#include "render/renderer.h"
#include "scene/scene_desc.h"

namespace murk {

std::string jsonEscape(const std::string& s);

// murk:version, murk:scene_file, murk:scene (effective JSON), murk:settings
// (effective settings as JSON), murk:seed, murk:spp, murk:integrator,
// murk:render_time, murk:threads, murk:time_limit and murk:stats:* (every
// statistic of res.stats, as Statistics::flat() gives them).
std::map<std::string, std::string> renderMetadata(const SceneDesc& desc, const RenderResult& res,
                                                  const std::string& sceneFile);

}  // namespace murk
