#include "world/scene.h"

#include <chrono>

#include "core/error.h"
#include "media/homogeneous.h"
#include "media/vdb_medium.h"
#include "world/medium_light.h"
#include "world/validate_scene.h"

namespace murk {

bool Scene::anyMediumScatters() const {
  for (bool s : mediumScatters_)
    if (s) return true;
  return false;
}

std::unique_ptr<Scene> buildScene(const SceneDesc& desc) {
  const auto t0 = std::chrono::steady_clock::now();
  auto scene = std::make_unique<Scene>();
  scene->desc = desc;
  for (const MaterialDesc& m : desc.materials) scene->materials_.push_back(makeMaterial(m));
  scene->defaultMaterial_ = makeMaterial(MaterialDesc{});  // diffuse, albedo 0.5
  for (const MediumDesc& m : desc.media) {
    if (m.type == MediumDesc::Type::Vdb) {
      scene->media.add(loadVdbMedium(m, desc.sourceName,
                                     std::max(std::abs(desc.camera.shutterOpen), std::abs(desc.camera.shutterClose)),
                                     desc.render.emissionSampler == "escape"));
    } else {
      BBox box;
      if (m.bounded) {
        box.lo = m.min;
        box.hi = m.max;
      } else {
        box.lo = Vec3(-kInfinity);
        box.hi = Vec3(kInfinity);
      }
      scene->media.add(std::make_unique<HomogeneousMedium>(m.sigmaA, m.sigmaS, makePhase(m.phase), box));
    }
  }
  for (const MediumDesc& m : desc.media)
    scene->mediumScatters_.push_back(m.sigmaS.maxComponent() > 0 && m.densityScale > 0);
  scene->geometry = std::make_unique<Geometry>(desc);
  for (size_t i = 0; i < desc.shapes.size(); ++i) {
    if (scene->material(desc.shapes[i].material).isSpecular()) {
      scene->hasSpecular_ = true;
      scene->specularBounds_.push_back(scene->geometry->shapeBounds(i));
    } else {
      scene->hasDiffuse_ = true;
    }
  }
  scene->camera = std::make_unique<Camera>(desc.camera);
  BBox b = scene->geometry->bounds();
  for (size_t i = 0; i < scene->media.size(); ++i) {
    const BBox mb = scene->media.medium(i).bounds();
    if (!mb.empty() && isFinite(mb.lo) && isFinite(mb.hi)) b.expand(mb);
  }
  b.expand(desc.camera.position);
  for (const LightDesc& l : desc.lights) {
    if (l.type == LightDesc::Type::Point) b.expand(l.position);
    if (l.type == LightDesc::Type::Quad) {
      b.expand(l.corner);
      b.expand(l.corner + l.u + l.v);
    }
  }
  scene->bounds = b;
  scene->lights = std::make_unique<Lights>(desc.lights, b);
  if (auto ml = makeMediumLight(scene->media)) scene->lights->addVolumeLight(std::move(ml));
  validateRenderable(*scene);
  scene->loadSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return scene;
}

}  // namespace murk
