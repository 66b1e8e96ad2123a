#include "integrators/light_visibility.h"

#include <tbb/concurrent_unordered_map.h>

#include <array>
#include <cmath>

#include "core/rng.h"
#include "integrators/integrator.h"
#include "integrators/shadow.h"
#include "world/scene.h"

namespace murk {

namespace {
// Lattice coordinates of a point, 21 bits each (the domain holds at most
// kMaxCells + 1 points per axis).
constexpr int kMaxCells = 24;
inline uint64_t latticeKey(int i, int j, int k) { return (uint64_t(i) << 42) | (uint64_t(j) << 21) | uint64_t(k); }
}  // namespace

struct LightVisibility::Impl {
  const Scene& scene;
  int nLights = 0;
  Vec3 origin;           // lattice point (0, 0, 0)
  double h = 0;          // spacing
  int n[3] = {0, 0, 0};  // points per axis
  double timeMid = 0;
  using Values = std::array<float, kMaxLights>;
  mutable tbb::concurrent_unordered_map<uint64_t, Values> values;

  explicit Impl(const Scene& s) : scene(s) {}

  // T_i(q) for every light at lattice point (i, j, k): a pure function of
  // the point (its own random stream and media context).
  Values compute(int i, int j, int k) const {
    const Vec3 q = origin + Vec3(i, j, k) * h;
    ThreadState ts;
    ts.media = scene.media.makeContext();
    scene.media.setTime(*ts.media, timeMid);
    RNG rng(hashValues(0x4c56495349424cULL, uint64_t(i), uint64_t(j), uint64_t(k)));
    Values v{};
    for (int li = 0; li < nLights; ++li) {
      if (scene.lights->light(size_t(li)).isVolume()) {  // seen along lines: no hint
        v[size_t(li)] = 1.0f;
        continue;
      }
      double sumC = 0, sumCT = 0;
      for (int s = 0; s < kSamples; ++s) {
        // Stratified in u1 so a quad's samples spread over it.
        const double u1 = (s + rng.uniform()) / kSamples, u2 = rng.uniform();
        LightSample ls;
        if (!scene.lights->sampleLight(li, q, u1, u2, &ls) || !(ls.pdf > 0)) continue;
        const double c = ls.Li.luminance() / ls.pdf;
        if (!(c > 0)) continue;
        sumC += c;
        sumCT += c * shadowTransmittance(scene, q, q, ls, rng, ts).average();
      }
      v[size_t(li)] = sumC > 0 ? float(sumCT / sumC) : 0.0f;
    }
    return v;
  }

  const Values& at(int i, int j, int k) const {
    const uint64_t key = latticeKey(i, j, k);
    auto it = values.find(key);
    if (it != values.end()) return it->second;
    // Two threads may fill the same point at once: both compute the same
    // values, the first insert wins.
    return values.insert({key, compute(i, j, k)}).first->second;
  }
};

LightVisibility::LightVisibility(const Scene& scene) {
  const int nLights = int(scene.lights->size());
  if (scene.media.empty() || nLights < 2 || nLights > kMaxLights) return;
  const BBox b = scene.media.bounds();
  if (b.empty()) return;
  const Vec3 diag = b.diagonal();
  const double extent = std::max({diag.x, diag.y, diag.z});
  if (!(extent > 0) || !std::isfinite(extent)) return;
  // Spacing: 16 voxels of the finest medium, but with 16 to kMaxCells cells
  // along the longest side of the media's bounds (a small grid of large
  // voxels still gets a lattice that resolves its self-shadowing).
  double h = 16 * scene.media.featureSize();
  if (!(h > 0) || !std::isfinite(h)) h = extent / 16;
  h = std::max(std::min(h, extent / 16), extent / kMaxCells);
  impl_ = std::make_unique<Impl>(scene);
  impl_->nLights = nLights;
  impl_->h = h;
  impl_->origin = b.lo - Vec3(h, h, h) * 0.5;
  for (int a = 0; a < 3; ++a) impl_->n[a] = int(std::ceil((diag[a] + h) / h)) + 1;
  impl_->timeMid = 0.5 * (scene.camera->shutterOpen() + scene.camera->shutterClose());
}

LightVisibility::~LightVisibility() = default;

const double* LightVisibility::factors(const Vec3& x, double* phi) const {
  if (!impl_) return nullptr;
  const Impl& m = *impl_;
  for (int li = 0; li < m.nLights; ++li) phi[li] = 1;
  const Vec3 g = (x - m.origin) / m.h;
  int c[3];
  double f[3];
  for (int a = 0; a < 3; ++a) {
    const double fl = std::floor(g[a]);
    if (!(fl >= 0) || fl + 1 >= m.n[a]) return phi;  // outside the domain: unchanged
    c[a] = int(fl);
    f[a] = g[a] - fl;
  }
  double T[kMaxLights] = {};
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const double w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
    if (w == 0) continue;
    const Impl::Values& v = m.at(c[0] + dx, c[1] + dy, c[2] + dz);
    for (int li = 0; li < m.nLights; ++li) T[li] += w * v[size_t(li)];
  }
  for (int li = 0; li < m.nLights; ++li) phi[li] = kDelta + (1 - kDelta) * std::clamp(T[li], 0.0, 1.0);
  return phi;
}

size_t LightVisibility::points() const { return impl_ ? impl_->values.size() : 0; }
double LightVisibility::spacing() const { return impl_ ? impl_->h : 0; }

}  // namespace murk
