// Densities of aimed photon emission (light.h), moved from photon_tracer.cpp.
#include "core/sampling.h"
#include "lights/light.h"

namespace murk {

double coneMixturePdf(const std::vector<BoundingSphere>& targets, const Vec3& x, const Vec3& w) {
  double pdf = 0;
  for (const BoundingSphere& t : targets) {
    const Vec3 c = t.center - x;
    const double d2 = length2(c);
    if (d2 <= t.radius * t.radius) {
      pdf += kInv4Pi;
      continue;
    }
    const double cosMax = std::sqrt(1 - t.radius * t.radius / d2);
    if (dot(w, c) >= cosMax * std::sqrt(d2)) pdf += 1.0 / (2 * kPi * (1 - cosMax));
  }
  return pdf / double(targets.size());
}

Vec3 sampleCone(const std::vector<BoundingSphere>& targets, const Vec3& x, RNG& rng) {
  const BoundingSphere& t = targets[rng.uniformInt(uint32_t(targets.size()))];
  const Vec3 c = t.center - x;
  const double d2 = length2(c);
  const double u1 = rng.uniform(), u2 = rng.uniform();
  if (d2 <= t.radius * t.radius) return sampleUniformSphere(u1, u2);
  const double cosMax = std::sqrt(1 - t.radius * t.radius / d2);
  return directionAround(c / std::sqrt(d2), 1 - u1 * (1 - cosMax), u2);
}

double diskMixturePdf(const std::vector<BoundingSphere>& targets, const Vec3& o, const Vec3& d) {
  double pdf = 0;
  for (const BoundingSphere& t : targets) {
    const Vec3 c = t.center - o;
    const Vec3 perp = c - d * dot(c, d);
    if (length2(perp) <= t.radius * t.radius) pdf += 1.0 / (kPi * t.radius * t.radius);
  }
  return pdf / double(targets.size());
}

bool rayMeetsAny(const std::vector<BoundingSphere>& targets, const Ray& r) {
  for (const BoundingSphere& t : targets) {
    const Vec3 c = t.center - r.o;
    const double r2 = t.radius * t.radius, along = dot(c, r.d);
    if (length2(c) <= r2) return true;
    if (along > 0 && length2(c) - along * along <= r2) return true;
  }
  return false;
}

Ray rayFromSceneDisk(const Vec3& d, const BoundingSphere& scene, double u1, double u2) {
  const Frame f(d);
  const double r = scene.radius * std::sqrt(u1), phi = 2 * kPi * u2;
  const Vec3 o = scene.center - d * (scene.radius * 1.001) + f.s * (r * std::cos(phi)) + f.t * (r * std::sin(phi));
  return Ray{o, d};
}

Ray aimedRayAlong(const Vec3& d, const std::vector<BoundingSphere>& targets, const BoundingSphere& scene, RNG& rng) {
  const BoundingSphere& t = targets[rng.uniformInt(uint32_t(targets.size()))];
  const Frame f(d);
  const double r = t.radius * std::sqrt(rng.uniform()), phi = 2 * kPi * rng.uniform();
  const double back = scene.radius * 2.002 + length(t.center - scene.center);
  const Vec3 o = t.center - d * back + f.s * (r * std::cos(phi)) + f.t * (r * std::sin(phi));
  return Ray{o, d};
}

}  // namespace murk
