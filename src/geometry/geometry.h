// Surfaces: every shape and quad light in one Embree scene. Embree stays in
// the .cpp (pimpl), so including this header is cheap.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/math.h"
#include "scene/scene_desc.h"

namespace murk {

struct SurfaceHit {
  double t = kInfinity;
  Vec3 p;
  Vec3 ng;            // unit geometric normal on the "outside" side
  Vec3 ns;            // unit shading normal (== ng unless smooth mesh)
  int material = -1;  // index into SceneDesc::materials, -1 = default diffuse
  int light = -1;     // index into SceneDesc::lights for quad lights
};

class Geometry {
 public:
  // All shapes, plus every quad light as an opaque, emitting surface.
  explicit Geometry(const SceneDesc& scene);
  ~Geometry();
  Geometry(const Geometry&) = delete;
  Geometry& operator=(const Geometry&) = delete;

  bool empty() const;
  // Closest hit with t in (0, tMax).
  bool intersect(const Ray& r, double tMax, SurfaceHit* hit) const;
  // Any hit with t in (0, tMax).
  bool occluded(const Ray& r, double tMax) const;
  BBox bounds() const;
  size_t triangleCount() const;
  // World-space bounding sphere of shape i (SceneDesc::shapes order).
  const BoundingSphere& shapeBounds(size_t shape) const;
  // Rays refused by intersect/occluded (non-finite or beyond Embree's range)
  // since the process started; 0 unless an integrator made a NaN ray.
  static uint64_t untraceableRays();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Moves a point off a surface along the side of `n` that `w` leaves by, so a
// spawned ray does not hit the surface it starts on.
inline Vec3 offsetRayOrigin(const Vec3& p, const Vec3& n, const Vec3& w) {
  const double scale = 3e-5 * (1.0 + std::max(std::abs(p.x), std::max(std::abs(p.y), std::abs(p.z))));
  return p + n * (dot(n, w) > 0 ? scale : -scale);
}

}  // namespace murk
