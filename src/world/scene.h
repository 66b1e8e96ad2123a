// The renderable scene: validated description plus the acceleration
// structures built from it (Embree surfaces, VDB media, lights).
#pragma once

#include <memory>

#include "geometry/geometry.h"
#include "lights/lights.h"
#include "media/media.h"
#include "world/camera.h"
#include "scene/scene_desc.h"

namespace murk {

struct Scene {
  SceneDesc desc;
  std::unique_ptr<Geometry> geometry;
  MediaSystem media;
  std::unique_ptr<Lights> lights;
  std::unique_ptr<Camera> camera;
  BBox bounds;        // finite bounds of surfaces, media and camera
  double loadSeconds = 0;

  const MaterialDesc& material(int index) const {
    static const MaterialDesc kDefault{};  // diffuse, albedo 0.5
    return index >= 0 ? desc.materials[index] : kDefault;
  }
  bool hasSpecularSurfaces() const;
};

// Opens every file the description names; errors name file and JSON path.
std::unique_ptr<Scene> buildScene(const SceneDesc& desc);

}  // namespace murk
