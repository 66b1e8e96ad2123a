// Shadow rays shared by the integrators.
#pragma once

#include "integrators/integrator.h"
#include "lights/lights.h"

namespace murk {

// Transmittance from `origin` (p, possibly offset off a surface) to the light
// point sampled from p, or 0 when a surface blocks it. Aims at the sampled
// point and stops just short of it, since quad lights are geometry too.
RGB shadowTransmittance(const Scene& scene, const Vec3& origin, const Vec3& p, const LightSample& ls, RNG& rng,
                        ThreadState& ts);

}  // namespace murk
