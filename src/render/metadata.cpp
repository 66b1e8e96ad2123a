#include "render/metadata.h"

#include <algorithm>
#include <sstream>

#include "core/error.h"

namespace murk {

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') { o += '\\'; o += c; }
    else if (c == '\n') o += "\\n";
    else o += c;
  }
  return o;
}

std::map<std::string, std::string> renderMetadata(const SceneDesc& desc, const RenderResult& res,
                                                  const std::string& sceneFile) {
  std::ostringstream settings;
  settings << "{\"integrator\":\"" << desc.render.integrator << "\",\"spp\":" << desc.render.spp
           << ",\"max_depth\":" << desc.render.maxDepth << ",\"seed\":" << desc.render.seed
           << ",\"resolution\":[" << desc.camera.width << "," << desc.camera.height << "]";
  for (const auto& [k, v] : res.settings) settings << ",\"" << jsonEscape(k) << "\":\"" << jsonEscape(v) << "\"";
  settings << "}";
  std::map<std::string, std::string> meta = {
      {"murk:version", MURK_VERSION},
      {"murk:scene_file", sceneFile},
      {"murk:scene", desc.effectiveJson},
      {"murk:settings", settings.str()},
      {"murk:seed", std::to_string(desc.render.seed)},
      {"murk:spp", std::to_string(desc.render.spp)},
      {"murk:integrator", desc.render.integrator},
      {"murk:render_time", strCat(res.stats.renderSeconds)},
      {"murk:threads", std::to_string(res.stats.threads)},
  };
  for (const auto& [k, v] : res.integratorStats) meta["murk:stats:" + k] = v;
  const RenderStats& s = res.stats;
  meta["murk:stats:march_rays"] = std::to_string(s.marchRays);
  meta["murk:stats:march_steps_mean"] = strCat(double(s.marchSteps) / std::max<uint64_t>(1, s.marchRays));
  meta["murk:stats:march_steps_max"] = std::to_string(s.marchMaxSteps);
  meta["murk:stats:photon_lookups"] = std::to_string(s.lookups);
  meta["murk:stats:cache_lookups"] = std::to_string(s.cacheLookups);
  meta["murk:stats:photons_per_lookup"] = strCat(double(s.lookupPhotons) / std::max<uint64_t>(1, s.lookups));
  meta["murk:stats:samples"] = std::to_string(s.samples);
  meta["murk:stats:passes"] = std::to_string(s.passes);
  meta["murk:stats:passes_discarded"] = std::to_string(s.passesDiscarded);
  meta["murk:stats:wall_seconds"] = strCat(s.wallSeconds);
  if (s.timeLimit > 0) meta["murk:time_limit"] = strCat(s.timeLimit);
  meta["murk:stats:pixel_samples_max"] = std::to_string(s.maxPixelSamples);
  meta["murk:stats:samples_per_second"] = strCat(double(s.samples) / std::max(1e-9, s.renderSeconds));
  return meta;
}

}  // namespace murk
