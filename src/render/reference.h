// A converged, cached path-traced reference with its own noise estimate:
// what `murk reference` and murk.reference() compute.
#pragma once

#include <string>
#include <vector>

namespace murk {

struct ReferenceOptions {
  long long spp = 1024;  // total; rendered as two halves of spp / 2
  int threads = 0;       // 0 = all cores; the image does not depend on it
  std::string cacheDir;  // empty: $HOME/.cache/murk/references
  std::string output;    // also written here when not empty (atomically)
  bool progress = false;
};

struct ReferenceResult {
  std::string path;    // output when given, else the cached file
  std::string cached;  // the cache entry
  bool hit = false;    // the cache already held it
  long long spp = 0;
  double noiseRmse = 0;       // RMS over pixels and channels of (A - B) / 2: the average's standard error
  std::string noiseRmseText;  // as stored in the EXR header (murk:reference_noise_rmse)
};

// Two independent halves (seeds 2s+1 and 2s+2) averaged; cached by the
// effective scene, spp and murk's version. Throws murk::Error naming the
// scene file or the cache entry.
ReferenceResult renderReference(const std::string& scenePath, const std::vector<std::string>& overrides,
                                const ReferenceOptions& opt);

}  // namespace murk
