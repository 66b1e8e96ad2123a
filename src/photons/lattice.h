// The cell of a cache lattice (spacing h, points at integer multiples of h)
// that holds a point, for trilinear lookups in the volume caches.
#pragma once

#include <cmath>

#include "core/math.h"

namespace murk {

struct LatticeCell {
  int i0[3];    // the cell's lower corner, in lattice indices
  double f[3];  // the point's position inside the cell, [0, 1) per axis
  // False when x lies beyond the lattice's index range (|x / h| >= 2^30).
  bool locate(const Vec3& x, double h) {
    const double u[3] = {x.x / h, x.y / h, x.z / h};
    for (int a = 0; a < 3; ++a) {
      const double fl = std::floor(u[a]);
      if (!(std::abs(fl) < double(1 << 30))) return false;
      i0[a] = int(fl);
      f[a] = u[a] - fl;
    }
    return true;
  }
};

}  // namespace murk
