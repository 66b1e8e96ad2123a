#include "lights/light_sampler.h"

namespace murk {

namespace {
// cos(max(0, a - b)) and sin(max(0, a - b)) from the sines and cosines of
// angles a, b in [0, pi] (pbrt-v4, LightBounds::Importance).
inline double cosSubClamped(double sinA, double cosA, double sinB, double cosB) {
  if (cosA > cosB) return 1;
  return cosA * cosB + sinA * sinB;
}
inline double sinSubClamped(double sinA, double cosA, double sinB, double cosB) {
  if (cosA > cosB) return 0;
  return sinA * cosB - cosA * sinB;
}
}  // namespace

double LightBounds::importance(const LightSampleContext& ctx) const {
  // Distance to the centre, clamped to the radius so that points inside the
  // bounds do not blow up (pbrt-v4 clamps d^2 to |diagonal| / 2, a length;
  // the squared radius keeps the units).
  const Vec3 toP = ctx.p - centre;
  const double d2raw = length2(toP);
  const double d2 = std::max({d2raw, radius * radius, 1e-12});
  const Vec3 wi = d2raw > 0 ? toP / std::sqrt(d2raw) : Vec3(0, 0, 1);
  double cosW = dot(w, wi);
  if (twoSided) cosW = std::abs(cosW);
  const double sinW = safeSqrt(1 - cosW * cosW);
  // theta_b: half-angle of the cone from ctx.p that holds the bounding sphere.
  double cosB = -1;
  if (d2raw > radius * radius) cosB = safeSqrt(1 - radius * radius / d2raw);
  const double sinB = safeSqrt(1 - cosB * cosB);
  // theta' = max(0, theta_w - theta_o - theta_b): the smallest angle between
  // an emitting normal and the direction to ctx.p.
  const double sinO = safeSqrt(1 - cosThetaO * cosThetaO);
  const double cosX = cosSubClamped(sinW, cosW, sinO, cosThetaO);
  const double sinX = sinSubClamped(sinW, cosW, sinO, cosThetaO);
  const double cosP = cosSubClamped(sinX, cosX, sinB, cosB);
  if (cosP <= cosThetaE) return 0;
  double I = phi * cosP / d2;
  if (length2(ctx.n) > 0) {
    // The receiver's |cos theta_i|, bounded the same way (two-sided surfaces).
    const double cosI = std::abs(dot(wi, ctx.n)) / std::sqrt(length2(ctx.n));
    const double sinI = safeSqrt(1 - cosI * cosI);
    I *= cosSubClamped(sinI, cosI, sinB, cosB);
  }
  return std::max(I, 0.0);
}

LightSampler::LightSampler(const Lights& lights) : lights_(lights) {}

double LightSampler::importance(int li, const LightSampleContext& ctx) const {
  return lights_.light(size_t(li)).importance(ctx);
}

double LightSampler::pmf(const LightSampleContext& ctx, int li, const double* phi) const {
  if (lights_.size() == 1) return li == 0 ? 1.0 : 0.0;
  double total = 0, mine = 0;
  for (size_t i = 0; i < lights_.size(); ++i) {
    const double I = importance(int(i), ctx) * (phi ? phi[i] : 1.0);
    total += I;
    if (int(i) == li) mine = I;
  }
  return total > 0 ? mine / total : 0.0;
}

int LightSampler::select(const LightSampleContext& ctx, double u, double* pmf, const double* phi) const {
  *pmf = 0;
  if (lights_.empty()) return -1;
  if (lights_.size() == 1) {
    *pmf = 1;
    return 0;
  }
  double total = 0;
  for (size_t i = 0; i < lights_.size(); ++i) total += importance(int(i), ctx) * (phi ? phi[i] : 1.0);
  if (!(total > 0)) return -1;
  // Walk the running sum: light i when acc_{i-1} <= u total < acc_i; the
  // last light with importance > 0 takes what rounding leaves over.
  const double target = u * total;
  double acc = 0;
  int last = -1;
  double lastI = 0;
  for (size_t i = 0; i < lights_.size(); ++i) {
    const double I = importance(int(i), ctx) * (phi ? phi[i] : 1.0);
    if (I <= 0) continue;
    acc += I;
    last = int(i);
    lastI = I;
    if (target < acc) break;
  }
  *pmf = lastI / total;
  return last;
}

bool LightSampler::sample(const LightSampleContext& ctx, double uSelect, double u1, double u2, LightSample* s,
                          const double* phi) const {
  double sel = 0;
  const int li = select(ctx, uSelect, &sel, phi);
  if (li < 0 || sel <= 0 || !lights_.sampleLight(li, ctx.p, u1, u2, s)) return false;
  s->pdf *= sel;
  return true;
}

}  // namespace murk
