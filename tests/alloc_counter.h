// Peak heap use of a piece of code, for tests that bound a reader's memory:
// replaces the global operator new / delete, so include it in exactly one
// file of a test executable (each tests/test_*.cpp is its own executable).
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace murk::test {
inline std::atomic<size_t> gLive{0}, gPeak{0};
inline void* countedAlloc(size_t n) {
  void* p = std::malloc(n + 16);
  if (!p) throw std::bad_alloc();
  *static_cast<size_t*>(p) = n;
  const size_t live = gLive += n;
  size_t peak = gPeak.load();
  while (live > peak && !gPeak.compare_exchange_weak(peak, live)) {}
  return static_cast<char*>(p) + 16;
}
inline void countedFree(void* q) {
  if (!q) return;
  void* p = static_cast<char*>(q) - 16;
  gLive -= *static_cast<size_t*>(p);
  std::free(p);
}

// Peak bytes allocated above what was live when f started.
template <class F>
size_t peakOf(F&& f) {
  const size_t base = gLive.load();
  gPeak = base;
  f();
  return gPeak.load() - base;
}
}  // namespace murk::test

void* operator new(size_t n) { return murk::test::countedAlloc(n); }
void* operator new[](size_t n) { return murk::test::countedAlloc(n); }
void operator delete(void* p) noexcept { murk::test::countedFree(p); }
void operator delete[](void* p) noexcept { murk::test::countedFree(p); }
void operator delete(void* p, size_t) noexcept { murk::test::countedFree(p); }
void operator delete[](void* p, size_t) noexcept { murk::test::countedFree(p); }
