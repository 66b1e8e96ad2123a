// libFuzzer target: the OBJ reader, from memory (readObj is what loadObj
// runs on the opened file, so the same code is fuzzed without a file per
// input).
#include <cstddef>
#include <cstdint>
#include <istream>
#include <streambuf>
#include <string>

#include "core/error.h"
#include "scene/obj.h"

namespace {
// A read-only stream over the fuzzer's bytes (no copy).
struct MemoryBuffer : std::streambuf {
  MemoryBuffer(const uint8_t* data, size_t size) {
    char* p = const_cast<char*>(reinterpret_cast<const char*>(data));
    setg(p, p, p + size);
  }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  MemoryBuffer buf(data, size);
  std::istream in(&buf);
  try {
    const murk::TriangleMesh m = murk::readObj(in, "fuzz.obj", "fuzz.json: shapes[0]");
    if (!m.triNormals.empty() && m.triNormals.size() != m.triangles.size()) __builtin_trap();
    for (size_t i = 0; i < m.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const int v = m.triangles[i][k];
        if (v < 0 || size_t(v) >= m.positions.size()) __builtin_trap();
        if (!m.triNormals.empty()) {
          const int n = m.triNormals[i][k];
          if (n < -1 || n >= int(m.normals.size())) __builtin_trap();
        }
      }
  } catch (const murk::Error&) {}
  return 0;
}
