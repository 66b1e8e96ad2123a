#include "media/media.h"

#include "core/error.h"
#include "core/interrupt.h"
#include "media/emission_line_pdf.h"

namespace murk {

MajorantIterator::MajorantIterator(const MediaSystem& media, const Ray& r, double tMax, MediaContext& ctx)
    : media_(media), ctx_(ctx), n_(int(media.size())), tMax_(tMax) {
  for (int i = 0; i < n_; ++i) {
    new (&slots_[i].cursor) SegmentCursor();
    new (&cur_[i].s) MajorantSegment();
    media_.medium(i).beginSegments(r, 0.0, tMax, &slots_[i].cursor);
    valid_[i] = media_.medium(i).nextSegment(&slots_[i].cursor, ctx.states[i].get(), &cur_[i].s);
  }
}

bool MajorantIterator::next(MajorantSegment* out) {
  for (;;) {
    if (t_ >= tMax_) return false;
    double end = tMax_, start = kInfinity;
    bool any = false;
    for (int i = 0; i < n_; ++i) {
      while (valid_[i] && cur_[i].s.t1 <= t_)
        valid_[i] = media_.medium(i).nextSegment(&slots_[i].cursor, ctx_.states[i].get(), &cur_[i].s);
      if (valid_[i]) {
        any = true;
        start = std::min(start, std::max(t_, cur_[i].s.t0));
      }
    }
    if (!any) return false;
    t_ = start;  // skip the gap where no medium has a piece
    double maj = 0;
    RGB sigmaT(0.0);
    bool exact = true, emissive = false;
    for (int i = 0; i < n_; ++i) {
      if (!valid_[i]) continue;
      if (cur_[i].s.t0 > t_) {
        end = std::min(end, cur_[i].s.t0);
        continue;
      }
      end = std::min(end, cur_[i].s.t1);
      maj += cur_[i].s.sigmaMaj;
      exact = exact && cur_[i].s.exact;
      emissive = emissive || cur_[i].s.emissive;
      sigmaT += cur_[i].s.sigmaT;
    }
    out->t0 = t_;
    out->t1 = end;
    out->sigmaMaj = maj;
    out->exact = exact;
    out->sigmaT = sigmaT;
    out->emissive = emissive;
    t_ = end;
    if (maj > 0 && out->t1 > out->t0) return true;
  }
}

void MediaSystem::add(std::unique_ptr<Medium> m) {
  if (media_.size() >= size_t(kMaxMedia)) fail("at most ", kMaxMedia, " media are supported");
  emissive_ = emissive_ || m->emissive();
  moving_ = moving_ || m->moves();
  if (m->emissive()) emissionBounds_.expand(m->emissionBounds());
  if (m->emissive() && m->emissionPower() > 0) {
    emitters_.push_back(int(media_.size()));
    emitterProb_.push_back(0);  // normalised below
  }
  media_.push_back(std::move(m));
  if (!emitters_.empty()) {
    double sum = 0;
    for (int i : emitters_) sum += media_[i]->emissionPower();
    for (size_t k = 0; k < emitters_.size(); ++k) emitterProb_[k] = media_[emitters_[k]]->emissionPower() / sum;
    emitterPower_ = sum;
  }
}

RGB MediaSystem::emission(const Vec3& p, MediaContext& ctx) const {
  RGB e(0.0);
  for (size_t i = 0; i < media_.size(); ++i)
    if (media_[i]->emissive()) e += media_[i]->emission(p, ctx.states[i].get());
  return e;
}

void MediaSystem::setTime(MediaContext& ctx, double time) const {
  ctx.time = time;
  for (auto& s : ctx.states)
    if (s) s->time = time;  // homogeneous media keep no state
}

bool MediaSystem::sampleEmission(double uSel, double u0, double u1, double u2, double u3, Vec3* x, double* pdfV) const {
  if (emitters_.empty()) return false;
  size_t k = 0;
  for (double c = emitterProb_[0]; uSel >= c && k + 1 < emitters_.size(); c += emitterProb_[++k]) {}
  if (!media_[emitters_[k]]->sampleEmissionPoint(u0, u1, u2, u3, x, pdfV)) return false;
  *pdfV *= emitterProb_[k];
  return *pdfV > 0;
}

bool MediaSystem::sampleEmittedPhoton(double uSel, double u0, double u1, double u2, double u3, MediaContext& ctx,
                                      Vec3* x, RGB* flux) const {
  if (emitters_.empty()) return false;
  size_t k = 0;
  for (double c = emitterProb_[0]; uSel >= c && k + 1 < emitters_.size(); c += emitterProb_[++k]) {}
  if (!(emitterProb_[k] > 0)) return false;
  const int i = emitters_[k];
  if (!media_[i]->sampleEmittedPhoton(u0, u1, u2, u3, ctx.states[i].get(), x, flux)) return false;
  *flux *= 1.0 / emitterProb_[k];
  return true;
}

double MediaSystem::emissionPdf(const Vec3& x, MediaContext& ctx) const {
  double pdf = 0;
  for (size_t k = 0; k < emitters_.size(); ++k)
    pdf += emitterProb_[k] * media_[emitters_[k]]->emissionPointPdf(x, ctx.states[emitters_[k]].get());
  return pdf;
}

double MediaSystem::majorantAt(const Vec3& p, MediaContext& ctx) const {
  double m = 0;
  for (size_t i = 0; i < media_.size(); ++i) m += media_[i]->majorantAt(p, ctx.states[i].get());
  return m;
}

BBox MediaSystem::bounds() const {
  BBox b;
  for (const auto& m : media_) b.expand(m->bounds());
  return b;
}

std::unique_ptr<MediaContext> MediaSystem::makeContext() const {
  auto ctx = std::make_unique<MediaContext>();
  for (const auto& m : media_) ctx->states.push_back(m->makeThreadState());
  return ctx;
}

void MediaSystem::coefficients(const Vec3& p, MediaContext& ctx, RGB* sigmaA, RGB* sigmaS) const {
  *sigmaA = RGB(0.0);
  *sigmaS = RGB(0.0);
  for (size_t i = 0; i < media_.size(); ++i) {
    RGB a, s;
    media_[i]->coefficients(p, ctx.states[i].get(), &a, &s);
    *sigmaA += a;
    *sigmaS += s;
  }
}

const PhaseFunction& MediaSystem::phaseAt(const Vec3& p, MediaContext& ctx) const {
  if (media_.size() == 1) return media_[0]->phase();
  size_t best = 0;
  double bestS = -1;
  for (size_t i = 0; i < media_.size(); ++i) {
    RGB a, s;
    media_[i]->coefficients(p, ctx.states[i].get(), &a, &s);
    if (s.average() > bestS) {
      bestS = s.average();
      best = i;
    }
  }
  return media_[best]->phase();
}

namespace {

// Progress guard of the tracking loops (delta tracking, ratio tracking): a
// step below the resolution of t (sigma_maj t beyond ~1e16: only reachable
// past the optical-depth limits of core/limits.h) leaves t unchanged and the
// loop would never end; 16 such steps in a row (one happens with
// probability 2^-53 per step, when u = 0) end the flight, counted in
// ctx.stalledFlights. Every 2^16 steps it also polls SIGINT / SIGTERM. In
// any renderable scene it never triggers, so results are unchanged.
inline bool stepProgresses(double t, double tPrev, int* stalled, MediaContext& ctx) {
  if (t > tPrev) {
    *stalled = 0;
  } else if (++*stalled >= 16) {
    ++ctx.stalledFlights;
    return false;
  }
  if ((ctx.trackingSteps & 0xffff) == 0 && interruptRequested()) return false;
  return true;
}

}  // namespace

FreeFlight MediaSystem::sampleFreeFlight(const Ray& r, double tMax, RNG& rng, MediaContext& ctx, int hero,
                                         const RGB* rMedium, double misDirPdf, bool albedoWeighted) const {
  FreeFlight f;
  if (media_.empty()) return f;
  ++ctx.flights;
  MajorantIterator segs(*this, r, tMax, ctx);
  MajorantSegment seg;
  double wPick = -1;  // the pick-up's MIS weight, the same along the line; computed at the first pick-up
  while (segs.next(&seg)) {
    const double sigmaMaj = seg.sigmaMaj;
    double t = seg.t0;
    int stalled = 0;
    for (;;) {
      const double tPrev = t;
      t -= std::log(1.0 - rng.uniform()) / sigmaMaj;
      if (!(t < seg.t1)) break;
      ++ctx.trackingSteps;
      if (!stepProgresses(t, tPrev, &stalled, ctx)) {  // denser than t can resolve, or interrupted
        f.event = FreeFlight::Event::Absorbed;
        f.t = t;
        return f;
      }
      const Vec3 p = r.at(t);
      if (rMedium && seg.emissive) {
        // Emission pick-up at the tentative collision: f_c / avg_c(p_c) with
        // f_c / p_hero = weight_c eps_c / sigma_maj and p_c / p_hero =
        // rMedium_c weight_c (the majorant is the same in every channel).
        const RGB eps = emission(p, ctx);
        if (!eps.isBlack()) {
          const double avg = (*rMedium * f.weight).average();
          if (wPick < 0)  // MIS against NEE towards emission along lines
            wPick = misDirPdf > 0 ? 1 - emissionNeeWeight(emissionLinePdf(r.o, r.d, ctx), misDirPdf) : 1.0;
          const double w = wPick;
          if (avg > 0) f.Le += f.weight * eps * (w / (sigmaMaj * avg));
        }
      }
      RGB sigmaA, sigmaS;
      coefficients(p, ctx, &sigmaA, &sigmaS);
      RGB sigmaN = RGB(sigmaMaj) - sigmaA - sigmaS;
      for (int c = 0; c < 3; ++c) sigmaN[c] = std::max(0.0, sigmaN[c]);
      // sigma_a + sigma_s + sigma_n = sigma_maj in the hero channel, so the
      // three event probabilities sum to one.
      const double pA = sigmaA[hero] / sigmaMaj;
      const double pS = sigmaS[hero] / sigmaMaj;
      const double u = rng.uniform();
      if (albedoWeighted && u < pA + pS) {
        f.t = t;
        if (sigmaS.isBlack()) {
          f.event = FreeFlight::Event::Absorbed;
          return f;
        }
        const RGB sigmaT = sigmaA + sigmaS;
        f.event = FreeFlight::Event::Scattered;
        f.weight *= sigmaT / sigmaT[hero];
        for (int c = 0; c < 3; ++c) f.albedo[c] = sigmaT[c] > 0 ? sigmaS[c] / sigmaT[c] : 0.0;
        f.phase = &phaseAt(p, ctx);
        return f;
      }
      if (u < pA) {
        f.event = FreeFlight::Event::Absorbed;
        f.t = t;
        return f;
      }
      if (u < pA + pS) {
        f.event = FreeFlight::Event::Scattered;
        f.t = t;
        f.weight *= sigmaS / sigmaS[hero];
        f.phase = &phaseAt(p, ctx);
        return f;
      }
      // Null collision: chosen with probability sigma_n[hero] / sigma_maj > 0.
      f.weight *= sigmaN / sigmaN[hero];
    }
  }
  return f;
}

RGB MediaSystem::transmittance(const Ray& r, double tMax, RNG& rng, MediaContext& ctx) const {
  RGB T(1.0);
  if (media_.empty()) return T;
  ++ctx.flights;
  MajorantIterator segs(*this, r, tMax, ctx);
  MajorantSegment seg;
  while (segs.next(&seg)) {
    if (seg.exact) {
      const double len = seg.t1 - seg.t0;
      for (int c = 0; c < 3; ++c) T[c] *= seg.sigmaT[c] > 0 ? std::exp(-seg.sigmaT[c] * len) : 1.0;
    } else {
      const double sigmaMaj = seg.sigmaMaj;
      double t = seg.t0;
      int stalled = 0;
      for (;;) {
        const double tPrev = t;
        t -= std::log(1.0 - rng.uniform()) / sigmaMaj;
        if (!(t < seg.t1)) break;
        ++ctx.trackingSteps;
        if (!stepProgresses(t, tPrev, &stalled, ctx)) return RGB(0.0);
        RGB sigmaA, sigmaS;
        coefficients(r.at(t), ctx, &sigmaA, &sigmaS);
        for (int c = 0; c < 3; ++c) T[c] *= std::max(0.0, 1.0 - (sigmaA[c] + sigmaS[c]) / sigmaMaj);
        const double m = T.maxComponent();
        if (m <= 0) return RGB(0.0);
        if (m < 0.1) {  // Russian roulette keeps the estimator unbiased
          const double q = 0.75;
          if (rng.uniform() < q) return RGB(0.0);
          T *= 1.0 / (1.0 - q);
        }
      }
    }
    if (T.maxComponent() <= 0) return RGB(0.0);
  }
  return T;
}

double MediaSystem::featureSize() const {
  double h = kInfinity;
  for (const auto& m : media_) h = std::min(h, m->featureSize());
  return h;
}

size_t MediaSystem::memoryBytes() const {
  size_t b = 0;
  for (const auto& m : media_) b += m->memoryBytes();
  return b;
}

}  // namespace murk
