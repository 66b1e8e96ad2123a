// libFuzzer target: the image reader that `murk compare` uses (EXR, and PNG
// in the replay), on a file in /dev/shm (tmpfs): readImage opens files
// through OIIO, and this fuzzes that same path (checks in image_check.cpp
// included).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

#include "core/error.h"
#include "image/image.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // A corrupt file is tried by every OIIO reader, loading each plugin: about
  // 2 inputs a second. The fuzz script sets OPENIMAGEIO_OPTIONS=
  // try_all_readers=0, so the reader named by the extension (chosen from the
  // magic number: PNG or EXR) is the one fuzzed.
  static const std::string base = "/dev/shm/murk-fuzz-exr-" + std::to_string(::getpid());
  const bool png = size >= 4 && data[0] == 0x89 && data[1] == 'P' && data[2] == 'N' && data[3] == 'G';
#ifdef MURK_FUZZING_BUILD
  // The campaign fuzzes the EXR reader (what `murk compare` reads). PNG
  // inputs stay in the replay: OIIO's PNG reader leaks on corrupt files
  // (tests/fuzz/lsan.supp), and matching that suppression needs full
  // malloc stacks (fast_unwind_on_malloc=0), which made every input slow.
  if (png) return 0;
#endif
  const std::string path = base + (png ? ".png" : ".exr");
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    // murk reads up to 2^31 values; here 2^22 (a 1024^2 RGBA image), so
    // that corrupt headers declaring large images within murk's bound are
    // refused before any pixel is decoded, not decoded at 4 MB a row: the
    // same checks, at a bound that keeps inputs fast.
    std::map<std::string, std::string> meta;
    const murk::Image img = murk::readImage(path, &meta, uint64_t(1) << 22);
    const size_t n = size_t(img.width) * img.height;
    if (img.rgb.size() != n * 3 || (!img.alpha.empty() && img.alpha.size() != n)) __builtin_trap();
    for (const murk::ImageLayer& l : img.layers)
      if (l.data.size() != n * l.channels) __builtin_trap();
  } catch (const murk::Error&) {}
  return 0;
}
