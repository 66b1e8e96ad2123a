// The renderable scene: the runtime objects built from a validated
// description (Embree surfaces, VDB media, lights, materials, camera) and
// the facts about them that integrators and the photon tracer ask for.
// Layers below render/ read these, never `desc` (tools/check_layers.py
// checks it); `desc` stays for render/ and the front ends (metadata,
// memory estimate, resolution).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "geometry/geometry.h"
#include "lights/lights.h"
#include "materials/bsdf.h"
#include "media/media.h"
#include "scene/scene_desc.h"
#include "world/camera.h"

namespace murk {

struct Scene {
  SceneDesc desc;
  std::unique_ptr<Geometry> geometry;
  MediaSystem media;
  std::unique_ptr<Lights> lights;
  std::unique_ptr<Camera> camera;
  BBox bounds;  // finite bounds of surfaces, media and camera
  double loadSeconds = 0;

  // Material of a surface hit (SurfaceHit::material; -1: diffuse, albedo 0.5).
  const Material& material(int index) const { return index >= 0 ? *materials_[size_t(index)] : *defaultMaterial_; }
  bool hasSpecularSurfaces() const { return hasSpecular_; }
  bool hasDiffuseSurfaces() const { return hasDiffuse_; }
  // Bounding spheres of the shapes with specular materials (caustic targets).
  const std::vector<BoundingSphere>& specularShapeBounds() const { return specularBounds_; }
  // Whether medium i (MediaSystem order) scatters at all (sigma_s > 0 somewhere).
  bool mediumScatters(size_t i) const { return mediumScatters_[i]; }
  bool anyMediumScatters() const;

  // Render settings the integrators read.
  const RenderDesc& settings() const { return desc.render; }
  int maxDepth() const { return desc.render.maxDepth; }
  uint64_t seed() const { return desc.render.seed; }
  // The scene file, for error messages.
  const std::string& sourceName() const { return desc.sourceName; }

 private:
  friend std::unique_ptr<Scene> buildScene(const SceneDesc& desc);
  std::vector<std::unique_ptr<Material>> materials_;
  std::unique_ptr<Material> defaultMaterial_;
  std::vector<BoundingSphere> specularBounds_;
  std::vector<bool> mediumScatters_;
  bool hasSpecular_ = false, hasDiffuse_ = false;
};

// Opens every file the description names; errors name file and JSON path.
std::unique_ptr<Scene> buildScene(const SceneDesc& desc);

}  // namespace murk
