// Format 1.1: emission along lines, for next-event estimation towards
// emissive media in the path tracer (media/emission_line_pdf.h).
#include "media/media.h"

namespace murk {

double MediaSystem::emissionLinePdf(const Vec3& p, const Vec3& w, MediaContext& ctx) const {
  double pdf = 0;
  for (size_t k = 0; k < emitters_.size(); ++k)
    pdf += emitterProb_[k] * media_[emitters_[k]]->emissionLinePdf(p, w, ctx.states[emitters_[k]].get());
  return pdf;
}

// Tentative collisions x_i of rate sigma_maj; with T_i the ratio-tracking
// product of (1 - sigma_t / sigma_maj) over the collisions before x_i,
// E[sum_i T_i eps(x_i) / sigma_maj] = integral T(s) eps(s) ds (Campbell's
// theorem for the Poisson process, and E[T_i | x_i] = T(0, x_i)). The
// Russian roulette of transmittance() keeps it unbiased.
RGB MediaSystem::emissionAlong(const Ray& r, double tMax, RNG& rng, MediaContext& ctx) const {
  RGB L(0.0), T(1.0);
  if (!emissive_) return L;
  // Nothing emits past the exit of the emission bounds.
  double t0 = 0, t1 = tMax;
  if (!emissionBounds_.intersect(r, t0, t1)) return L;
  tMax = std::min(tMax, t1);
  ++ctx.flights;
  MajorantIterator segs(*this, r, tMax, ctx);
  MajorantSegment seg;
  while (segs.next(&seg)) {
    if (seg.exact && !seg.emissive) {
      const double len = seg.t1 - seg.t0;
      for (int c = 0; c < 3; ++c) T[c] *= seg.sigmaT[c] > 0 ? std::exp(-seg.sigmaT[c] * len) : 1.0;
    } else {
      const double sigmaMaj = seg.sigmaMaj;
      double t = seg.t0;
      for (;;) {
        t -= std::log(1.0 - rng.uniform()) / sigmaMaj;
        if (!(t < seg.t1)) break;
        ++ctx.trackingSteps;
        const Vec3 p = r.at(t);
        if (seg.emissive) L += T * emission(p, ctx) * (1.0 / sigmaMaj);
        RGB sigmaA, sigmaS;
        coefficients(p, ctx, &sigmaA, &sigmaS);
        for (int c = 0; c < 3; ++c) T[c] *= std::max(0.0, 1.0 - (sigmaA[c] + sigmaS[c]) / sigmaMaj);
        const double m = T.maxComponent();
        if (m <= 0) return L;
        if (m < 0.1) {
          const double q = 0.75;
          if (rng.uniform() < q) return L;
          T *= 1.0 / (1.0 - q);
        }
      }
    }
    if (T.maxComponent() <= 0) return L;
  }
  return L;
}

}  // namespace murk
