// libFuzzer target: the OBJ reader (loadObj reads a file: the input is
// written to a temporary one).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/error.h"
#include "scene/obj.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/murk-fuzz-obj-" + std::to_string(::getpid()) + ".obj";
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    const murk::TriangleMesh m = murk::loadObj(path, "fuzz.json: shapes[0]");
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k)
        if (t[k] < 0 || size_t(t[k]) >= m.positions.size()) __builtin_trap();
  } catch (const murk::Error&) {
  }
  return 0;
}
