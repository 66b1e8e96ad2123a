#include "integrators/shadow.h"

#include "world/scene.h"

namespace murk {

RGB shadowTransmittance(const Scene& scene, const Vec3& origin, const Vec3& p, const LightSample& ls, RNG& rng,
                        ThreadState& ts) {
  Ray r{origin, ls.wi};
  double tMax = kInfinity;
  if (!std::isinf(ls.dist)) {
    const Vec3 d = p + ls.wi * ls.dist - origin;
    const double len = length(d);
    r.d = d / len;
    tMax = len * (1 - 1e-5);
  }
  ts.stats.add(kStatRays);
  if (scene.geometry->occluded(r, tMax)) return RGB(0.0);
  return scene.media.transmittance(r, tMax, rng, *ts.media);
}

}  // namespace murk
