// Byte sizes for render.memory_limit and messages; in core so that the scene
// parser and the memory estimate (render/resources.h) share them.
#pragma once

#include <string>

namespace murk {

// "8G", "512 MiB", "1.5GB", "1000000" (bytes): binary multiples (K = 1024).
// False if s is not such a size.
bool parseByteSize(const std::string& s, double* bytes);

std::string formatBytes(double bytes);

}  // namespace murk
