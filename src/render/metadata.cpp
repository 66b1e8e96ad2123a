#include "render/metadata.h"

#include <algorithm>
#include <sstream>

#include "core/error.h"

namespace murk {

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (c == '\n')
      o += "\\n";
    else
      o += c;
  }
  return o;
}

std::map<std::string, std::string> renderMetadata(const SceneDesc& desc, const RenderResult& res,
                                                  const std::string& sceneFile) {
  std::ostringstream settings;
  settings << "{\"integrator\":\"" << desc.render.integrator << "\",\"spp\":" << desc.render.spp
           << ",\"max_depth\":" << desc.render.maxDepth << ",\"seed\":" << desc.render.seed << ",\"resolution\":["
           << desc.camera.width << "," << desc.camera.height << "]";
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
  };
  // The statistics, exactly as Statistics::flat() writes them (the CLI
  // summary, --stats-json and Python's RenderResult.stats use the same text).
  const Statistics& st = res.stats;
  if (const Stat* s = st.find("render_seconds")) meta["murk:render_time"] = statText(s->d);
  if (const Stat* s = st.find("threads")) meta["murk:threads"] = statText(s->u);
  for (const Statistics::Entry& e : st.flat()) meta["murk:stats:" + e.key] = e.text;
  if (const auto it = res.settings.find("time_limit"); it != res.settings.end()) meta["murk:time_limit"] = it->second;
  return meta;
}

}  // namespace murk
