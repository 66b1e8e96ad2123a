#include "media/homogeneous.h"

#include "core/error.h"

namespace murk {

HomogeneousMedium::HomogeneousMedium(const RGB& sigmaA, const RGB& sigmaS, const PhaseFunction& phase, const BBox& box)
    : Medium(phase), sigmaA_(sigmaA), sigmaS_(sigmaS), sigmaT_(sigmaA + sigmaS), box_(box) {
  infinite_ = std::isinf(box.lo.x) || std::isinf(box.hi.x);
}

void HomogeneousMedium::coefficients(const Vec3& p, MediumThreadState*, RGB* sa, RGB* ss) const {
  const bool inside = infinite_ || (p.x >= box_.lo.x && p.x <= box_.hi.x && p.y >= box_.lo.y && p.y <= box_.hi.y &&
                                    p.z >= box_.lo.z && p.z <= box_.hi.z);
  *sa = inside ? sigmaA_ : RGB(0.0);
  *ss = inside ? sigmaS_ : RGB(0.0);
}

void HomogeneousMedium::beginSegments(const Ray& r, double tMin, double tMax, SegmentCursor* c) const {
  c->ray = r;
  double t0 = tMin, t1 = tMax;
  c->done = !(infinite_ || box_.intersect(r, t0, t1)) || t0 >= t1;
  c->t = t0;
  c->tEnd = t1;
}

bool HomogeneousMedium::nextSegment(SegmentCursor* c, MediumThreadState*, MajorantSegment* out) const {
  if (c->done) return false;
  c->done = true;
  out->t0 = c->t;
  out->t1 = c->tEnd;
  out->sigmaMaj = sigmaT_.maxComponent();
  out->exact = true;
  out->sigmaT = sigmaT_;
  return true;
}

std::string HomogeneousMedium::describe() const {
  return strCat("homogeneous sigma_t=(", sigmaT_.r, ",", sigmaT_.g, ",", sigmaT_.b, ")",
                infinite_ ? " filling space" : " in a box");
}

}  // namespace murk
