// Owen-scrambled Sobol points for the first dimensions of each pixel's
// samples (pbrt-v4's lowdiscrepancy.h and PaddedSobolSampler): sample i of
// n takes point i of a (0,2)-sequence, so any power-of-two prefix puts one
// sample in every elementary interval of the pixel. Scrambling keeps each
// point uniform over [0,1)^2 (unbiased) and is keyed by a hash of the pixel,
// so images stay independent of threads and tiles. Edges (a visible light's
// outline, a box's silhouette) then converge as ~n^-1.5 instead of n^-1.
#pragma once

#include <cstdint>

#include "core/rng.h"

namespace murk {

inline uint32_t reverseBits32(uint32_t v) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
  v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
  return (v >> 16) | (v << 16);
}

// Sobol dimension 0 (van der Corput) and 1 as 32-bit fixed-point fractions
// (Kollig & Keller 2002: the second dimension's generator is v ^= v >> 1).
inline uint32_t sobol0(uint32_t i) { return reverseBits32(i); }
inline uint32_t sobol1(uint32_t i) {
  uint32_t r = 0;
  for (uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
    if (i & 1) r ^= v;
  return r;
}

// Sobol dimension 1 with its bits reversed (the generator reversed too), so
// that scrambling, which works on reversed values, needs no reversal first.
inline uint32_t sobol1Reversed(uint32_t i) {
  uint32_t r = 0;
  for (uint32_t v = 1; i; i >>= 1, v ^= v << 1)
    if (i & 1) r ^= v;
  return r;
}

// Nested uniform (Owen) scrambling by a hash on the bit-reversed value
// (Laine & Karras 2011 as refined by pbrt-v4's FastOwenScrambler): each bit
// is flipped by a function of the bits above it only. Takes and returns
// reversed values.
inline uint32_t owenScrambleReversed(uint32_t v, uint32_t seed) {
  v ^= v * 0x3d20adeau;
  v += seed;
  v *= (seed >> 16) | 1u;
  v ^= v * 0x05526c56u;
  v ^= v * 0x53a22864u;
  return v;
}
inline uint32_t owenScramble(uint32_t v, uint32_t seed) {
  return reverseBits32(owenScrambleReversed(reverseBits32(v), seed));
}

// A random permutation of [0, n) evaluated at i without tables (Kensler
// 2013, "Correlated Multi-Jittered Sampling"), as pbrt-v4's PermutationElement.
inline uint32_t permutationElement(uint32_t i, uint32_t n, uint32_t p) {
  if (n <= 1) return 0;
  uint32_t w = n - 1;
  w |= w >> 1;
  w |= w >> 2;
  w |= w >> 4;
  w |= w >> 8;
  w |= w >> 16;
  do {
    i ^= p;
    i *= 0xe170893du;
    i ^= p >> 16;
    i ^= (i & w) >> 4;
    i ^= p >> 8;
    i *= 0x0929eb3fu;
    i ^= p >> 23;
    i ^= (i & w) >> 1;
    i *= 1 | p >> 27;
    i *= 0x6935fa69u;
    i ^= (i & w) >> 11;
    i *= 0x74dcb303u;
    i ^= (i & w) >> 2;
    i *= 0x9e501cc3u;
    i ^= (i & w) >> 2;
    i *= 0xc860a3dfu;
    i &= w;
    i ^= i >> 5;
  } while (i >= n);
  return (i + p) % n;
}

inline double toUnit(uint32_t v) { return double(v) * 0x1.0p-32; }  // [0, 1)

// Sample `index` in the 2D set `dim` of pixel `pixelHash`: each set gets its
// own scramble and its own shuffle of the sample order, so the sets are
// stratified but not correlated with one another ("padding"). Samples come
// in blocks [start, start + count) (one block of spp; adaptive sampling adds
// doubling blocks [n, 2n), each a net of its own): the shuffle stays inside
// the block, so every block is stratified in every set.
struct PixelSample {
  uint64_t pixelHash = 0;
  uint32_t index = 0, count = 1, start = 0;
  void get2D(uint32_t dim, double* u0, double* u1) const {
    const uint64_t h = mix64(pixelHash ^ mix64((uint64_t(dim) << 32 | start) ^ 0x736f626f2d736574ULL));
    const uint32_t i =
        dim == 0 ? index : start + permutationElement(index - start, count, uint32_t(mix64(h + 0x9e3779b97f4a7c15ULL)));
    // sobol0(i) reversed is i itself.
    *u0 = toUnit(reverseBits32(owenScrambleReversed(i, uint32_t(h))));
    *u1 = toUnit(reverseBits32(owenScrambleReversed(sobol1Reversed(i), uint32_t(h >> 32) ^ 0x9e3779b9u)));
  }
};

}  // namespace murk
