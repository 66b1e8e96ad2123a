// libFuzzer target: the scene parser with --set overrides. Input: scene
// JSON, optionally followed by a line "#SET" and one override per line.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.h"
#include "scene/scene_desc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t marker = input.find("\n#SET\n");
  const std::string text = input.substr(0, marker);
  std::vector<std::string> overrides;
  if (marker != std::string::npos) {
    size_t start = marker + 6;
    while (start <= input.size() && overrides.size() < 16) {
      const size_t end = input.find('\n', start);
      overrides.push_back(input.substr(start, end == std::string::npos ? std::string::npos : end - start));
      if (end == std::string::npos) break;
      start = end + 1;
    }
  }
  try {
    murk::parseSceneText(text, "fuzz.json", "/nonexistent", overrides);
  } catch (const murk::Error& e) {
    // Messages must stay a few lines whatever the input.
    if (std::string(e.what()).size() > 4000) __builtin_trap();
  }
  return 0;
}
