#include "integrators/emission_distance.h"

#include <algorithm>
#include <cmath>

namespace murk {

bool EquiangularSampler::init(const Ray& r, const Vec3& c, double a0, double b0) {
  if (!(b0 > a0) || !std::isfinite(a0) || !std::isfinite(b0)) return false;
  a = a0;
  b = b0;
  delta = dot(c - r.o, r.d);
  D = std::max(length(c - r.at(delta)), 1e-7 * (b - a));
  thetaA = std::atan2(a - delta, D);
  thetaB = std::atan2(b - delta, D);
  return thetaB > thetaA;
}

double EquiangularSampler::sample(double u) const {
  const double theta = thetaA + u * (thetaB - thetaA);
  return std::clamp(delta + D * std::tan(theta), a, b);
}

double EquiangularSampler::pdf(double t) const {
  if (!(t >= a && t <= b)) return 0;
  const double x = t - delta;
  return D / ((thetaB - thetaA) * (D * D + x * x));
}

void FlightDensityProxy::build(const MediaSystem& media, const Ray& r, double a, double b, MediaContext& ctx) {
  a_ = a;
  b_ = b;
  h_ = (b - a) / kStations;
  tau_[0] = 0;
  for (int k = 0; k < kStations; ++k) {
    RGB sA, sS;
    media.coefficients(r.at(a + (k + 0.5) * h_), ctx, &sA, &sS);
    sigma_[k] = (sA + sS).average();
    tau_[k + 1] = tau_[k] + sigma_[k] * h_;
  }
}

double FlightDensityProxy::density(double t) const {
  if (!(t >= a_ && t <= b_)) return 0;
  const int k = std::min(kStations - 1, int((t - a_) / h_));
  const double tau = tau_[k] + sigma_[k] * (t - (a_ + k * h_));
  return sigma_[k] * std::exp(-tau);
}

bool EmissionDistance::begin(const MediaSystem& media, const Ray& r, double tMax, RNG& rng, MediaContext& ctx) {
  const double uSel = rng.uniform(), u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  double a = 0, b = tMax;
  if (!media.bounds().intersect(r, a, b) || !(b > a)) return false;
  Vec3 c;
  double pdfV = 0;
  if (!media.sampleEmission(uSel, u0, u1, u2, u3, &c, &pdfV)) return false;
  if (!eq_.init(r, c, a, b)) return false;
  proxy_.build(media, r, a, b, ctx);
  return true;
}

double EmissionDistance::weightEquiangular(double t) const {
  const double p = eq_.pdf(t), q = proxy_.density(t);
  if (!(p > 0)) return 0;
  if (!(q > 0)) return 1;
  const double p2 = p * p, q2 = q * q;
  return p2 / (p2 + q2);
}

}  // namespace murk
