#include "render/reference.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>

#include "core/error.h"
#include "core/rng.h"
#include "image/image.h"
#include "image/metrics.h"
#include "integrators/integrator.h"
#include "render/metadata.h"
#include "render/renderer.h"
#include "scene/scene_desc.h"
#include "world/scene.h"

namespace murk {

ReferenceResult renderReference(const std::string& scenePath, const std::vector<std::string>& overridesIn,
                                const ReferenceOptions& opt) {
  if (opt.spp < 2) throw Error("reference: spp must be >= 2 (two independent halves), got " + std::to_string(opt.spp));
  std::vector<std::string> overrides = overridesIn;
  overrides.push_back("render.integrator=path");
  overrides.push_back("render.spp=" + std::to_string(opt.spp / 2));
  SceneDesc desc = loadSceneFile(scenePath, overrides);
  desc.render.timeLimit.reset();  // a reference is a fixed number of samples
  desc.render.progressivePasses = 1;
  std::string cacheDir = opt.cacheDir;
  if (cacheDir.empty()) {
    const char* home = std::getenv("HOME");
    cacheDir = std::string(home ? home : ".") + "/.cache/murk/references";
  }
  std::error_code ec;
  std::filesystem::create_directories(cacheDir, ec);
  if (ec) throw Error(cacheDir + ": cannot create the reference cache folder: " + ec.message());
  // The key covers everything that shapes the image (the effective scene
  // JSON holds every setting) plus the renderer's version.
  const uint64_t key = hashValues(std::hash<std::string>{}(desc.effectiveJson), std::hash<std::string>{}(MURK_VERSION),
                                  uint64_t(opt.spp));
  char name[64];
  std::snprintf(name, sizeof name, "ref-%016llx.exr", (unsigned long long)key);
  ReferenceResult out;
  out.cached = (std::filesystem::path(cacheDir) / name).string();
  out.spp = opt.spp;
  std::map<std::string, std::string> meta;
  Image ref;
  out.hit = std::filesystem::exists(out.cached);
  if (out.hit) {
    std::map<std::string, std::string> all;
    ref = readImage(out.cached, &all);
    // Only murk's own keys go back out: OpenEXR's standard attributes come back as strings and would be
    // refused (with a warning) as the wrong type on writing.
    for (auto& [k, v] : all)
      if (k.rfind("murk:", 0) == 0) meta.emplace(k, v);
    // Entries written before the per-pixel noise layer are rendered again.
    out.hit = meta.count("murk:reference_noise_rmse") > 0 && referenceNoiseLayer(ref);
  }
  if (!out.hit) {
    Image half[2];
    RenderResult last;
    for (int h = 0; h < 2; ++h) {
      SceneDesc d = desc;
      d.render.seed = desc.render.seed * 2 + uint64_t(h) + 1;  // independent halves
      const auto scene = buildScene(d);
      auto integrator = makeIntegrator(*scene);
      RenderOptions ro;
      ro.threads = opt.threads;
      ro.progress = opt.progress;
      last = render(*scene, *integrator, ro);
      half[h] = last.image;
    }
    ref = half[0];
    for (size_t l = 0; l < ref.layers.size() && l < half[1].layers.size(); ++l)
      for (size_t i = 0; i < ref.layers[l].data.size() && i < half[1].layers[l].data.size(); ++i)
        ref.layers[l].data[i] = 0.5f * (ref.layers[l].data[i] + half[1].layers[l].data[i]);
    // Per pixel, (A - B) / 2 of the halves: its square is an unbiased
    // estimate of the variance of the average, which `murk compare` subtracts
    // (image/metrics.h).
    ImageLayer noise{"noise", 3, std::vector<float>(ref.rgb.size())};
    double se = 0;
    for (size_t i = 0; i < ref.rgb.size(); ++i) {
      const double d = 0.5 * (double(half[0].rgb[i]) - half[1].rgb[i]);
      se += d * d;
      noise.data[i] = float(d);
      ref.rgb[i] = 0.5f * (half[0].rgb[i] + half[1].rgb[i]);
    }
    ref.layers.push_back(std::move(noise));
    for (size_t i = 0; i < ref.alpha.size(); ++i) ref.alpha[i] = 0.5f * (half[0].alpha[i] + half[1].alpha[i]);
    meta = renderMetadata(desc, last, scenePath);
    meta["murk:spp"] = std::to_string(opt.spp);
    meta["murk:reference_noise_rmse"] = strCat(std::sqrt(se / double(std::max<size_t>(1, ref.rgb.size()))));
    writeImage(out.cached, ref, meta);
  }
  out.path = out.cached;
  if (!opt.output.empty()) {
    writeImage(opt.output, ref, meta);
    out.path = opt.output;
  }
  out.noiseRmseText = meta["murk:reference_noise_rmse"];
  out.noiseRmse = std::strtod(out.noiseRmseText.c_str(), nullptr);
  return out;
}

}  // namespace murk
