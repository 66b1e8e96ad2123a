// libFuzzer target: the image reader that `murk compare` uses (EXR, PNG),
// on a file in /dev/shm (tmpfs): readImage opens files through OIIO, and
// this fuzzes that same path (checks in image_check.cpp included).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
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
  const std::string path = base + (png ? ".png" : ".exr");
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    const murk::Image img = murk::readImage(path);
    if (img.rgb.size() != size_t(img.width) * img.height * 3) __builtin_trap();
  } catch (const murk::Error&) {
  }
  return 0;
}
