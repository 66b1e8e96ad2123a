// The medium interface: a field of absorption and scattering coefficients
// plus a piecewise-constant majorant along rays (pbrt-v4's RayMajorantIterator
// idea, kept allocation-free: the cursor is plain data on the caller's stack).
#pragma once

#include <memory>
#include <string>

#include "core/math.h"
#include "media/phase.h"

namespace murk {

// One piece of the majorant along a ray: for t in [t0, t1) the extinction
// sigma_t(x(t)) <= sigmaMaj in every channel. Where `exact` holds, sigma_t is
// the constant `sigmaT` on the whole piece (homogeneous media).
struct MajorantSegment {
  double t0 = 0, t1 = 0;
  double sigmaMaj = 0;
  bool exact = false;
  RGB sigmaT;
  // Format 1.1: some point of the piece may emit (eps(x) > 0). sigmaMaj is
  // then > 0 even where sigma_t is 0, so tracking visits emissive space;
  // pieces without emission cost nothing extra.
  bool emissive = false;
};

// Traversal state for one medium along one ray. Plain data, so nested
// traversals (shadow rays from inside a march) each keep their own.
struct SegmentCursor {
  Ray ray;  // in the medium's traversal space (index space for VDB)
  double t = 0, tEnd = 0;
  bool done = true;
  int cell[3] = {0, 0, 0}, step[3] = {0, 0, 0};
  double tNext[3] = {0, 0, 0}, tDelta[3] = {0, 0, 0};
};

// Per-thread caches of a medium (VDB value accessors). Not shared between
// threads.
class MediumThreadState {
 public:
  virtual ~MediumThreadState() = default;
  // The camera sample's time (format 1.1 motion blur; 0 without a shutter).
  double time = 0;
};

class Medium {
 public:
  explicit Medium(const PhaseFunction& phase) : phase_(phase) {}
  virtual ~Medium() = default;

  const PhaseFunction& phase() const { return phase_; }
  // World-space box outside which sigma_t is zero (may be infinite).
  virtual BBox bounds() const = 0;
  virtual std::unique_ptr<MediumThreadState> makeThreadState() const = 0;
  virtual void coefficients(const Vec3& p, MediumThreadState* ts, RGB* sigmaA, RGB* sigmaS) const = 0;
  // Starts a traversal of the world ray r (unit direction) over [tMin, tMax].
  virtual void beginSegments(const Ray& r, double tMin, double tMax, SegmentCursor* c) const = 0;
  // Next majorant piece in order of increasing t; false when exhausted.
  virtual bool nextSegment(SegmentCursor* c, MediumThreadState* ts, MajorantSegment* out) const = 0;
  // Format 1.1 emission: eps(x), radiance per unit length (not multiplied by
  // sigma_a). Zero for media without an "emission" key.
  virtual bool emissive() const { return false; }
  // Format 1.1 motion blur: true when a velocity grid moves the medium.
  virtual bool moves() const { return false; }
  virtual RGB emission(const Vec3& p, MediumThreadState* ts) const { return RGB(0.0); }
  // Next-event estimation towards emission: a point x drawn in proportion to
  // a bound of the emitted power (per voxel), its volume pdf (world units),
  // the pdf of any x, and the power bound the media are chosen by.
  virtual double emissionPower() const { return 0; }
  virtual bool sampleEmissionPoint(double u0, double u1, double u2, double u3, Vec3* x, double* pdfV) const {
    return false;
  }
  virtual double emissionPointPdf(const Vec3& x, MediumThreadState* ts) const { return 0; }
  // The solid-angle pdf of that NEE's direction w seen from p: the integral
  // of emissionPointPdf(p + s w) s^2 over s > 0 (media/emission_line_pdf.h).
  virtual double emissionLinePdf(const Vec3& p, const Vec3& w, MediumThreadState* ts) const { return 0; }
  // World box outside which eps is 0 at every time of the shutter.
  virtual BBox emissionBounds() const { return BBox(); }
  // Photon emission (photon integrator): a point x with flux
  // 4 pi eps(x) / pdf(x), pdf(x) > 0 wherever eps(x) > 0, so that the flux
  // over many draws is unbiased for the emitted power (per channel).
  virtual bool sampleEmittedPhoton(double u0, double u1, double u2, double u3, MediumThreadState* ts, Vec3* x,
                                   RGB* flux) const {
    return false;
  }
  // The majorant sigma_maj that nextSegment gives at p (0 outside pieces).
  virtual double majorantAt(const Vec3& p, MediumThreadState* ts) const { return 0; }
  virtual std::string describe() const = 0;
  // Smallest length over which the coefficients vary (a voxel edge), or
  // infinity for constant media; march defaults derive from it.
  virtual double featureSize() const { return kInfinity; }
  virtual size_t memoryBytes() const { return 0; }

 private:
  PhaseFunction phase_;
};

}  // namespace murk
