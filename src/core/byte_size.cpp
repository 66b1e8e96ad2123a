// Byte sizes for render.memory_limit and messages (core/byte_size.h).
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/byte_size.h"

namespace murk {

std::string formatBytes(double b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  while (b >= 1024 && u < 6) b /= 1024, ++u;
  char buf[48];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", b, units[u]);
  return buf;
}

bool parseByteSize(const std::string& s, double* bytes) {
  const char* p = s.c_str();
  char* end = nullptr;
  const double v = std::strtod(p, &end);
  if (end == p || !std::isfinite(v) || v <= 0) return false;
  std::string unit;
  for (const char* q = end; *q; ++q)
    if (!std::isspace(static_cast<unsigned char>(*q))) unit += char(std::toupper(static_cast<unsigned char>(*q)));
  static const std::pair<const char*, int> units[] = {{"", 0},    {"B", 0},  {"K", 1},   {"KB", 1}, {"KIB", 1},
                                                      {"M", 2},   {"MB", 2}, {"MIB", 2}, {"G", 3},  {"GB", 3},
                                                      {"GIB", 3}, {"T", 4},  {"TB", 4},  {"TIB", 4}};
  for (const auto& [name, power] : units)
    if (unit == name) {
      *bytes = v * std::pow(1024.0, power);
      return std::isfinite(*bytes);
    }
  return false;
}

}  // namespace murk
