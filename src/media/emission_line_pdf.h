// The directional pdf of next-event estimation towards emissive media, for
// the MIS weights between that NEE and the free-flight pick-up of emission
// in the path tracer.
//
// The emissive-voxel sampler draws a point x with a volume pdf p_V(x)
// (constant on each emitting voxel's dual cell [i - 1/2, i + 1/2]^3). The
// free-flight pick-up samples only a direction (phase function or BSDF, pdf
// p_dir(w)) and collects emission all along its ray: its samples are lines
// (Simon et al. 2017, "Line integration for rendering heterogeneous
// emissive volumes"). Weighting the two per point, with p_dir sigma_maj as
// the pick-up's density against p_V(x) s^2, counted every tentative
// collision of one line as an independent sample: with the emissive
// majorant floor of 24 collisions per unit length in the fireball, lines
// through the fire kept weights of 0.7-1 and brought the whole fire's
// radiance into the few paths whose direction hit it (docs/status.md,
// issue 13: 59% of the image variance, every outlier sample). So NEE is a
// line technique too: x only picks the direction w, with the solid-angle pdf
//   P_N(p, w) = integral over s in (0, inf) of p_V(p + s w) s^2 ds
// (exact for the dual-cell density: the walk below), and the estimate is
// the emission along the whole line (MediaSystem::emissionAlong). Both
// techniques then estimate the same line integral for a direction, and the
// power heuristic (Veach 1997, eq. 9.13) on p_dir(w) and P_N(p, w) weighs
// them; the weights sum to 1 for every direction, P_N = 0 gives the pick-up
// weight 1 (directions NEE cannot produce), so the estimate stays unbiased.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/math.h"

namespace murk {

// Power heuristic weight of NEE towards emission against the line pick-up:
// P_N^2 / (P_N^2 + p_dir^2); the pick-up takes 1 minus it.
inline double emissionNeeWeight(double pN, double pDir) {
  if (!(pN > 0)) return 0;
  if (!(pDir > 0)) return 1;
  const double a = pN * pN, b = pDir * pDir;
  return a / (a + b);
}

// Integral over s >= 0 of v(i(s)) s^2 ds along the index-space ray
// q(s) = q0 + s dq (s is the world distance: dq is the world unit direction
// in index space), where v is constant on each dual cell [i - 1/2, i + 1/2]^3
// of integer voxels i in the box [lo, hi] (inclusive) and 0 outside it.
// value(i0, i1, i2) gives v; an Amanatides & Woo walk over the cells.
template <typename Value>
double dualCellLineIntegralS2(const Vec3& q0, const Vec3& dq, const int lo[3], const int hi[3], const Value& value) {
  // u = q + 1/2: dual cell i is the unit cell [i, i + 1) of u.
  const Vec3 u0 = q0 + Vec3(0.5, 0.5, 0.5);
  double s0 = 0, s1 = kInfinity;
  for (int a = 0; a < 3; ++a) {
    const double b0 = lo[a], b1 = hi[a] + 1.0;
    if (dq[a] == 0) {
      if (!(u0[a] >= b0 && u0[a] < b1)) return 0;
      continue;
    }
    double ta = (b0 - u0[a]) / dq[a], tb = (b1 - u0[a]) / dq[a];
    if (ta > tb) std::swap(ta, tb);
    s0 = std::max(s0, ta);
    s1 = std::min(s1, tb);
  }
  if (!(s0 < s1)) return 0;
  int cell[3], step[3];
  double tNext[3], tDelta[3];
  const Vec3 ue = u0 + dq * s0;
  for (int a = 0; a < 3; ++a) {
    cell[a] = std::max(lo[a], std::min(hi[a], int(std::floor(ue[a]))));
    if (dq[a] > 0) {
      step[a] = 1;
      tNext[a] = (cell[a] + 1 - u0[a]) / dq[a];
      tDelta[a] = 1 / dq[a];
    } else if (dq[a] < 0) {
      step[a] = -1;
      tNext[a] = (cell[a] - u0[a]) / dq[a];
      tDelta[a] = -1 / dq[a];
    } else {
      step[a] = 0;
      tNext[a] = kInfinity;
      tDelta[a] = kInfinity;
    }
  }
  double sum = 0, s = s0;
  while (s < s1) {
    const int axis = tNext[0] < tNext[1] ? (tNext[0] < tNext[2] ? 0 : 2) : (tNext[1] < tNext[2] ? 1 : 2);
    const double sEnd = std::min(std::max(tNext[axis], s), s1);
    const double v = value(cell[0], cell[1], cell[2]);
    if (v != 0) sum += v * (sEnd * sEnd * sEnd - s * s * s) / 3;
    s = sEnd;
    cell[axis] += step[axis];
    tNext[axis] += tDelta[axis];
    if (cell[axis] < lo[axis] || cell[axis] > hi[axis]) break;
  }
  return sum;
}

}  // namespace murk
