// The adaptive ray marcher's step rule (Blasi, Le Saec & Schlick 1993 as the
// seed report describes it): "the length of the small segment is
// recursively halved if the currently computed radiance differs too much
// from the radiance in the previous point ... and doubled if the radiance of
// the previous three points does not differ too much".
//
// The rule sees one scalar per march point, v_i, and compares consecutive
// points by the relative difference |v_i - v_{i-1}| / max(v_i, v_{i-1}).
// What v is depends on render.march.rule:
//   "key"      (murk's default) the luminance of the photon source at the
//              point plus sigma_t and the lights' unoccluded proxy: a
//              property of the point, so a step is judged by how fast the
//              medium and its light change;
//   "radiance" (the seed's rule) the luminance of the radiance accumulated
//              along the ray up to and including the point's step.
// Kept apart from the marcher so that it can be tested with known values.
#pragma once

#include <algorithm>
#include <cmath>

namespace murk {

class MarchStepRule {
 public:
  MarchStepRule(double tolerance, double minStep, double maxStep)
      : tol_(tolerance), minStep_(minStep), maxStep_(maxStep) {}

  // Relative difference of two consecutive values (0 when both are 0).
  static double difference(double v, double prev) { return std::abs(v - prev) / std::max({v, prev, 1e-12}); }
  // May the point with value v, taken with a step of length hs, stand? The
  // first point of a ray has nothing to compare with, and a step at the
  // minimum cannot shrink.
  bool accept(double v, double hs) const {
    return prev_ < 0 || hs <= minStep_ * 1.0000001 || difference(v, prev_) <= tol_;
  }
  // The step after a rejection: half, not below the minimum.
  double halve(double hs) const { return std::max(minStep_, 0.5 * hs); }
  // Records the accepted point (value v, taken with step hs, halved when
  // hs was reached by halving the nominal step h) and returns the next
  // nominal step. A halved point starts a new run of agreeing points: it
  // agrees with its predecessor only because its step was cut, so it does
  // not count towards the three that double the step (counting it let the
  // step double straight back after one halving).
  double next(double v, double hs, bool halved, double h) {
    if (halved) {
      h = hs;
      agree_ = 0;
    } else {
      const bool agrees = prev_ < 0 || difference(v, prev_) <= tol_;
      agree_ = agrees ? agree_ + 1 : 0;
      if (agree_ >= 3) {  // the last three points agree: double
        h = std::min(maxStep_, 2 * h);
        agree_ = 0;
      }
    }
    prev_ = v;
    return h;
  }
  int agreeing() const { return agree_; }

 private:
  double tol_, minStep_, maxStep_;
  double prev_ = -1;
  int agree_ = 0;
};

}  // namespace murk
