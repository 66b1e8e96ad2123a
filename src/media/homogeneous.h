// A constant medium filling a box, or all of space.
#pragma once

#include "media/medium.h"

namespace murk {

class HomogeneousMedium final : public Medium {
 public:
  HomogeneousMedium(const RGB& sigmaA, const RGB& sigmaS, const PhaseFunction& phase,
                    const BBox& box /* empty() is never true for all of space */);
  BBox bounds() const override { return box_; }
  std::unique_ptr<MediumThreadState> makeThreadState() const override { return nullptr; }
  void coefficients(const Vec3& p, MediumThreadState*, RGB* sigmaA, RGB* sigmaS) const override;
  void beginSegments(const Ray& r, double tMin, double tMax, SegmentCursor* c) const override;
  bool nextSegment(SegmentCursor* c, MediumThreadState*, MajorantSegment* out) const override;
  std::string describe() const override;
  double majorantAt(const Vec3& p, MediumThreadState*) const override {
    const bool inside = infinite_ || (p.x >= box_.lo.x && p.x <= box_.hi.x && p.y >= box_.lo.y && p.y <= box_.hi.y &&
                                      p.z >= box_.lo.z && p.z <= box_.hi.z);
    return inside ? sigmaT_.maxComponent() : 0.0;
  }

 private:
  RGB sigmaA_, sigmaS_, sigmaT_;
  BBox box_;
  bool infinite_;
};

}  // namespace murk
