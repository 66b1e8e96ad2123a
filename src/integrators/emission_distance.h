// Format 1.1, path tracer: distances drawn towards emissive media.
//
// Free-flight sampling puts a ray's scattering vertex at t with density
// sigma_t(t) T(0, t), blind to where in-scattered emission is large, so a
// thin smoke lit by a fire gets its light from the rare vertices that land
// next to the fire (issue #13). The second technique here, as Cycles does
// for lights in volumes, is equiangular sampling (Kulla & Fajardo 2012,
// "Importance sampling techniques for path tracing in participating media",
// section 4.1) towards a point c drawn per ray from the emissive-voxel
// sampler: on the ray segment [a, b] through the media,
//   t = Delta + D tan(theta),  theta uniform in [theta_a, theta_b]   (K&F eq. 6)
//   p_eq(t) = D / ((theta_b - theta_a) (D^2 + (t - Delta)^2))          (K&F eq. 5)
// with Delta = (c - o).d and D the distance of c from the line.
//
// It is a separate estimator of the in-scattered emission that NEE
// (PathIntegrator::directEmission) finds at a vertex: integral over [a, b]
// of T(0, t) sigma_s(t) G(t) dt, with T estimated by ratio tracking. The two
// distance techniques are combined by the power heuristic with weights
// w_eq(t) + w_ff(t) = 1 at every t. The weights need the free-flight
// density at the other technique's sample, which delta tracking cannot
// evaluate (T(0, t) in a heterogeneous medium); any deterministic function
// of t (given the ray and c) keeps the sum unbiased, so the weights use a
// deterministic stand-in q_ff(t) = sigma_t~(t) exp(-tau~(t)): sigma_t at
// kStations midpoints of [a, b] (the channel mean), piecewise constant, and
// its integral. Only the weights are approximate; each estimator is exact in
// expectation.
#pragma once

#include "core/math.h"
#include "core/rng.h"
#include "media/media.h"

namespace murk {

// Kulla & Fajardo 2012, eqs. 5-6, on [a, b] towards c.
struct EquiangularSampler {
  double a = 0, b = 0, delta = 0, D = 1, thetaA = 0, thetaB = 0;
  // False when the segment is empty. D is kept above 1e-7 (b - a) so that
  // the pdf stays finite when c lies on the line (the pair sample/pdf is
  // still exact for that D).
  bool init(const Ray& r, const Vec3& c, double a0, double b0);
  double sample(double u) const;
  double pdf(double t) const;  // 0 outside [a, b]
};

// The deterministic stand-in for the free-flight density (MIS weights only).
class FlightDensityProxy {
 public:
  static constexpr int kStations = 16;
  void build(const MediaSystem& media, const Ray& r, double a, double b, MediaContext& ctx);
  double density(double t) const;  // sigma_t~(t) exp(-tau~(t)), 0 outside [a, b]

 private:
  double a_ = 0, b_ = 0, h_ = 1;
  double sigma_[kStations];
  double tau_[kStations + 1];  // tau~ at the station edges a + k h
};

// Both techniques on one ray segment: begin() draws c, builds the sampler
// and the proxy; sample() draws the equiangular distance; the weights are
// the power heuristic on p_eq and q_ff and sum to 1.
class EmissionDistance {
 public:
  // False (nothing to do: the ray misses the media, or no emission can be
  // sampled) leaves the free-flight estimator with weight 1. Draws 5
  // uniforms for c, always, so that the random sequence does not depend on
  // the outcome.
  bool begin(const MediaSystem& media, const Ray& r, double tMax, RNG& rng, MediaContext& ctx);
  double sample(double u) const { return eq_.sample(u); }
  double pdf(double t) const { return eq_.pdf(t); }
  double weightEquiangular(double t) const;
  double weightFreeFlight(double t) const { return 1.0 - weightEquiangular(t); }
  const EquiangularSampler& sampler() const { return eq_; }

 private:
  EquiangularSampler eq_;
  FlightDensityProxy proxy_;
};

}  // namespace murk
