// Deterministic random numbers. Every camera sample and photon path owns a
// stream keyed by a hash of (seed, pixel, sample) or (seed, photon index), so
// images do not depend on thread count or scheduling (as pbrt-v4 samplers do).
#pragma once

#include <cstdint>

namespace murk {

inline uint64_t mix64(uint64_t v) {  // splitmix64 finaliser
  v ^= v >> 30;
  v *= 0xbf58476d1ce4e5b9ULL;
  v ^= v >> 27;
  v *= 0x94d049bb133111ebULL;
  v ^= v >> 31;
  return v;
}
inline uint64_t hashCombine(uint64_t a, uint64_t b) {
  return mix64(a ^ (mix64(b) + 0x9e3779b97f4a7c15ULL + (a << 6) + (a >> 2)));
}
inline uint64_t hashValues(uint64_t a, uint64_t b) { return hashCombine(a, b); }
inline uint64_t hashValues(uint64_t a, uint64_t b, uint64_t c) { return hashCombine(hashCombine(a, b), c); }
inline uint64_t hashValues(uint64_t a, uint64_t b, uint64_t c, uint64_t d) {
  return hashCombine(hashValues(a, b, c), d);
}

// PCG32 (O'Neill 2014), XSH-RR variant.
class RNG {
 public:
  RNG() { seed(0x853c49e6748fea9bULL, 0xda3e39cb94b95bdbULL); }
  RNG(uint64_t seq, uint64_t offset = 0x853c49e6748fea9bULL) { seed(offset, seq); }
  void seed(uint64_t initstate, uint64_t seq) {
    state_ = 0u;
    inc_ = (seq << 1u) | 1u;
    next();
    state_ += initstate;
    next();
  }
  uint32_t next() {
    const uint64_t old = state_;
    state_ = old * 0x5851f42d4c957f2dULL + inc_;
    const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((~rot + 1u) & 31));
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() {
    const uint64_t hi = next(), lo = next();
    return double(((hi << 32) | lo) >> 11) * 0x1.0p-53;
  }
  uint32_t uniformInt(uint32_t n) { return uint32_t(uniform() * n); }

 private:
  uint64_t state_ = 0, inc_ = 0;
};

}  // namespace murk
