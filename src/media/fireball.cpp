#include "media/fireball.h"

#include <cmath>
#include <cstdio>

#include <openvdb/openvdb.h>

#include "core/error.h"
#include "core/math.h"
#include "core/rng.h"
#include "media/noise.h"
#include "media/vdb_medium.h"

namespace murk {

namespace {

using noise::valueNoise;

double smoothstep01(double t) {
  t = clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

}  // namespace

uint64_t writeFireballVdb(const std::string& path, const FireballParams& p) {
  initVdb();
  auto density = openvdb::FloatGrid::create(0.0f), temperature = openvdb::FloatGrid::create(0.0f),
       flame = openvdb::FloatGrid::create(0.0f);
  auto vel = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
  auto da = density->getAccessor(), ta = temperature->getAccessor(), fa = flame->getAccessor();
  auto va = vel->getAccessor();
  const int n = p.resolution;
  const double half = 0.5 * (n - 1) * p.voxelSize;
  uint64_t active = 0;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double u = (x + 0.5) / n * 2 - 1, v = (y + 0.5) / n * 2 - 1, w = (z + 0.5) / n * 2 - 1;
        double fbm = 0, amp = 0.5, freq = 2.5, norm = 0;
        for (int o = 0; o < p.octaves; ++o) {
          // The noise is stretched upwards, as rising plumes are.
          fbm += amp * valueNoise(u * freq + 11.1 * o, v * freq * 0.7 - 3.0 * o, w * freq, p.seed + o);
          norm += amp;
          amp *= 0.5;
          freq *= 2.07;
        }
        fbm = fbm / norm - 0.5;  // ~[-0.5, 0.5]
        // A ball widening upwards: the core sits low, the smoke cap high.
        const double vy = v + 0.15;
        const double r = std::sqrt(u * u + w * w + sqr(vy * 0.85));
        const double core = smoothstep01((0.42 - r - 0.45 * fbm) / 0.22);
        const double heat = smoothstep01((0.62 - r - 0.5 * fbm) / 0.3);
        const double smoke = smoothstep01((0.82 - std::sqrt(u * u + w * w + sqr((v - 0.1) * 0.9)) - 0.6 * fbm) / 0.25);
        const double dens = smoke * (0.35 + 0.65 * (1 - core));
        if (dens <= 1e-4 && heat <= 1e-4) continue;
        const openvdb::Coord c(x, y, z);
        if (dens > 1e-4) {
          da.setValue(c, float(dens));
          ++active;
        }
        if (heat > 1e-4) ta.setValue(c, float(heat));
        if (core > 1e-4) fa.setValue(c, float(core));
        // Rising at up to 1.5 units/s where hot, expanding radially.
        const double rise = 0.4 + 1.1 * heat;
        va.setValue(c, openvdb::Vec3s(float(0.35 * u), float(rise), float(0.35 * w)));
      }
  auto xf = openvdb::math::Transform::createLinearTransform(p.voxelSize);
  xf->postTranslate(openvdb::Vec3d(-half, -half, -half));
  density->setName("density");
  temperature->setName("temperature");
  flame->setName("flame");
  vel->setName("vel");
  for (openvdb::GridBase* g :
       {static_cast<openvdb::GridBase*>(density.get()), static_cast<openvdb::GridBase*>(temperature.get()),
        static_cast<openvdb::GridBase*>(flame.get()), static_cast<openvdb::GridBase*>(vel.get())})
    g->setTransform(xf->copy());
  density->setGridClass(openvdb::GRID_FOG_VOLUME);
  temperature->setGridClass(openvdb::GRID_FOG_VOLUME);
  flame->setGridClass(openvdb::GRID_FOG_VOLUME);
  const std::string tmp = path + ".tmp";
  {
    openvdb::io::File f(tmp);
    f.write({density, temperature, flame, vel});
    f.close();
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail(path, ": cannot rename temporary file");
  return active;
}

}  // namespace murk
