// libFuzzer target: murk's VDB loading and medium construction (grid types,
// transforms, values, sizes) and `murk info` on an arbitrary file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/error.h"
#include "media/vdb_medium.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/murk-fuzz-vdb-" + std::to_string(::getpid()) + ".vdb";
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    murk::inspectVdbFile(path);
  } catch (const murk::Error&) {
  }
  try {
    murk::MediumDesc d;
    d.file = path;
    d.jsonPath = "media[0]";
    murk::loadVdbMedium(d, "fuzz.json");
  } catch (const murk::Error&) {
  }
  return 0;
}
