// All media of a scene as one field: coefficients add where media overlap.
// Free-flight sampling (delta/spectral tracking) and transmittance (ratio
// tracking) run against the sum of the per-medium majorants.
#pragma once

#include <memory>
#include <vector>

#include "core/math.h"
#include "core/rng.h"
#include "media/medium.h"

namespace murk {

// Per-thread scratch: each medium's accessor caches and counters.
struct MediaContext {
  std::vector<std::unique_ptr<MediumThreadState>> states;
  uint64_t trackingSteps = 0;   // tentative collisions evaluated
  uint64_t flights = 0;         // free-flight / transmittance queries
  uint64_t stalledFlights = 0;  // ended by the progress guard (media.cpp)
  double time = 0;              // the lookups' time (MediaSystem::setTime)
};

struct FreeFlight {
  enum class Event { Escaped, Scattered, Absorbed };
  Event event = Event::Escaped;
  double t = 0;     // distance to the scattering event
  RGB weight{1.0};  // throughput factor (1 for grey media)
  // Albedo weighting (sampleFreeFlight's albedoWeighted): sigma_s / sigma_t
  // per channel at the collision, to multiply the throughput by (f / p of
  // scattering at every real collision); 1 otherwise.
  RGB albedo{1.0};
  const PhaseFunction* phase = nullptr;
  // Format 1.1: emission picked up at the tentative collisions before the
  // event (only when asked for; see sampleFreeFlight). Multiply by the
  // path throughput before the flight.
  RGB Le{0.0};
};

// The spectral-MIS bookkeeping of a path: rMedium is the product of the
// media's channel-pdf ratios p_c / p_hero, kept normalised to average 1;
// applying a free flight's weight keeps the path throughput equal to
// f / (sum_c p_c / 3), the one-sample balance heuristic over channels.
struct SpectralMIS {
  RGB rMedium{1.0};
  // Returns false when no channel can carry the path any more.
  bool apply(const RGB& weight, RGB* throughput) {
    if (weight.r == 1 && weight.g == 1 && weight.b == 1) return true;  // grey media
    *throughput *= weight;
    rMedium *= weight;
    const double avg = rMedium.average();
    if (!(avg > 0)) return false;
    *throughput *= 1.0 / avg;
    rMedium *= 1.0 / avg;
    return true;
  }
};

class MediaSystem;

// Walks the sum of all media's majorants along a ray: pieces [t0, t1) with
// non-zero majorant, in order; the gaps between them are empty space.
class MajorantIterator {
 public:
  static constexpr int kMaxMedia = 16;
  MajorantIterator(const MediaSystem& media, const Ray& r, double tMax, MediaContext& ctx);
  bool next(MajorantSegment* out);

 private:
  const MediaSystem& media_;
  MediaContext& ctx_;
  int n_;
  double tMax_, t_ = 0;
  // Only the first n_ slots are used (and initialised) per ray: one is
  // built for every free flight and shadow ray, and zeroing all 16 cost 9%
  // of a fog render.
  union Slot {
    Slot() {}
    SegmentCursor cursor;
  };
  union Segment {
    Segment() {}
    MajorantSegment s;  // constructed for the first n_ slots only
  };
  Slot slots_[kMaxMedia];
  Segment cur_[kMaxMedia];
  bool valid_[kMaxMedia];
};

class MediaSystem {
 public:
  static constexpr int kMaxMedia = MajorantIterator::kMaxMedia;
  void add(std::unique_ptr<Medium> m);
  bool empty() const { return media_.empty(); }
  size_t size() const { return media_.size(); }
  const Medium& medium(size_t i) const { return *media_[i]; }
  BBox bounds() const;  // union of the media bounds
  std::unique_ptr<MediaContext> makeContext() const;

  void coefficients(const Vec3& p, MediaContext& ctx, RGB* sigmaA, RGB* sigmaS) const;
  // The phase function of the medium with the larger sigma_s at p (first on a tie).
  const PhaseFunction& phaseAt(const Vec3& p, MediaContext& ctx) const;

  // Samples the first real collision along r in (0, tMax) by delta tracking
  // (Woodcock 1965) with event probabilities of the `hero` channel. The
  // weight is f / p_hero per channel, i.e. the ratio p_c / p_hero of the
  // channel pdfs; a path divides its throughput by the average of these
  // ratios, which is the one-sample balance heuristic over channels (spectral
  // MIS, as pbrt-v4's r_u). For grey media the weight is exactly 1.
  //
  // With rMedium (the path's SpectralMIS::rMedium), emission is picked up
  // too: at every tentative collision x before the event, eps(x) / sigma_maj
  // times the null-collision weights so far, spectrally MIS-normalised, is
  // added to FreeFlight::Le (an unbiased estimate of the integral of
  // T(s) eps(x(s)) ds over the flight; the per-unit-length form of pbrt-v4's
  // VolPathIntegrator pick-up beta * sigma_a * Le / sigma_maj).
  // With misDirPdf > 0 (the solid-angle pdf the ray's direction was sampled
  // with at r.o), every pick-up is weighted against next-event estimation
  // towards emission along lines (emissionAlong), by the power heuristic on
  // misDirPdf and emissionLinePdf(r.o, r.d) (media/emission_line_pdf.h).
  //
  // With albedoWeighted, every real collision (probability sigma_t / sigma_maj
  // in the hero channel) scatters, and FreeFlight::albedo = sigma_s / sigma_t
  // carries the absorption in the throughput instead of ending the path there
  // (analog absorption, probability sigma_a / sigma_maj); the weight is then
  // the ratio sigma_t,c / sigma_t,hero of the collision pdfs. This is
  // Mitsuba 3's volpath: far fewer paths end in absorbing media, and Russian
  // roulette on the throughput ends the faint ones. Event Absorbed then only
  // means sigma_s = 0 at the collision.
  FreeFlight sampleFreeFlight(const Ray& r, double tMax, RNG& rng, MediaContext& ctx, int hero = 0,
                              const RGB* rMedium = nullptr, double misDirPdf = 0, bool albedoWeighted = false) const;

  // Format 1.1 emission.
  bool emissive() const { return emissive_; }
  bool moving() const { return moving_; }                // some medium has a velocity grid (format 1.1 motion blur)
  RGB emission(const Vec3& p, MediaContext& ctx) const;  // sum of eps(x) over media
  // NEE towards emission: a medium chosen by emissionPower(), a point in it;
  // pdfV is the volume pdf (with the choice) and equals emissionPdf(x).
  bool sampleEmission(double uSel, double u0, double u1, double u2, double u3, Vec3* x, double* pdfV) const;
  double emissionPdf(const Vec3& x, MediaContext& ctx) const;
  // The solid-angle pdf of sampleEmission's direction from p: the integral
  // of emissionPdf(p + s w) s^2 over s > 0.
  double emissionLinePdf(const Vec3& p, const Vec3& w, MediaContext& ctx) const;
  // Unbiased estimate of the emission reaching r.o along r over (0, tMax),
  // the integral of T(0, s) eps(r(s)) ds: ratio tracking (Novak et al. 2014)
  // with eps / sigma_maj picked up at every tentative collision in emissive
  // pieces, times the running transmittance estimate (media/emission_line.cpp).
  RGB emissionAlong(const Ray& r, double tMax, RNG& rng, MediaContext& ctx) const;
  // Photon emission: a medium chosen by emissionPower(), a point and the
  // flux 4 pi eps(x) / (pdf(x) P(medium)); false without emission.
  bool sampleEmittedPhoton(double uSel, double u0, double u1, double u2, double u3, MediaContext& ctx, Vec3* x,
                           RGB* flux) const;
  double emissionPower() const { return emitterPower_; }      // sum of the media's emissionPower()
  double majorantAt(const Vec3& p, MediaContext& ctx) const;  // sum over media
  // Sets the time every medium's lookups see (motion blur).
  void setTime(MediaContext& ctx, double time) const;

  // Unbiased transmittance estimate along r over (0, tMax): ratio tracking
  // (Novak et al. 2014), exact on homogeneous pieces, Russian roulette once
  // the estimate is small.
  RGB transmittance(const Ray& r, double tMax, RNG& rng, MediaContext& ctx) const;

  size_t memoryBytes() const;
  double featureSize() const;  // smallest voxel edge of any medium

 private:
  std::vector<std::unique_ptr<Medium>> media_;
  bool emissive_ = false, moving_ = false;
  std::vector<int> emitters_;        // indices of emissive media
  std::vector<double> emitterProb_;  // chosen in proportion to emissionPower()
  BBox emissionBounds_;              // union of the emissive media's emissionBounds()
  double emitterPower_ = 0;
};

}  // namespace murk
