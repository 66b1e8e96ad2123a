#include "scene/frames.h"

#include <cctype>
#include <cstdio>
#include <sstream>

#include "core/error.h"

namespace murk {

namespace {
// Finds the first pattern; sets its [begin, end) and zero-pad width.
bool findPattern(const std::string& s, size_t* begin, size_t* end, int* width) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '#') {
      size_t j = i;
      while (j < s.size() && s[j] == '#') ++j;
      *begin = i;
      *end = j;
      *width = int(j - i);
      return true;
    }
    if (s[i] == '%') {
      size_t j = i + 1;
      int w = 0;
      while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) w = w * 10 + (s[j++] - '0');
      if (j < s.size() && s[j] == 'd') {
        *begin = i;
        *end = j + 1;
        *width = w;
        return true;
      }
    }
  }
  return false;
}
}  // namespace

bool hasFramePattern(const std::string& s) {
  size_t b, e;
  int w;
  return findPattern(s, &b, &e, &w);
}

std::string substituteFrame(const std::string& pattern, int frame) {
  std::string out = pattern;
  size_t b, e;
  int w;
  // Every occurrence, so "shot.####/smoke.####.vdb" works.
  size_t from = 0;
  while (from < out.size()) {
    std::string rest = out.substr(from);
    if (!findPattern(rest, &b, &e, &w)) break;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%0*d", w, frame);
    out = out.substr(0, from + b) + buf + out.substr(from + e);
    from += b + std::string(buf).size();
  }
  return out;
}

std::vector<int> parseFrameList(const std::string& spec) {
  std::vector<int> frames;
  std::stringstream ss(spec);
  std::string part;
  auto bad = [&](const std::string& why) {
    fail("--frames \"", spec, "\": ", why, " (expected e.g. 150-159, 1-9:2 or 1,5,7)");
  };
  auto toInt = [&](const std::string& t) {
    if (t.empty()) bad("missing number");
    size_t pos = 0;
    int v = 0;
    try {
      v = std::stoi(t, &pos);
    } catch (const std::exception&) {
      bad("\"" + t + "\" is not a number");
    }
    if (pos != t.size()) bad("\"" + t + "\" is not a number");
    return v;
  };
  while (std::getline(ss, part, ',')) {
    int step = 1;
    const size_t colon = part.find(':');
    if (colon != std::string::npos) {
      step = toInt(part.substr(colon + 1));
      if (step <= 0) bad("step must be positive");
      part = part.substr(0, colon);
    }
    const size_t dash = part.find('-', 1);  // allow a leading minus sign
    if (dash == std::string::npos) {
      frames.push_back(toInt(part));
    } else {
      const int a = toInt(part.substr(0, dash)), b = toInt(part.substr(dash + 1));
      if (b < a) bad("range end before its start");
      if (int64_t(b - a) / step > 1000000) bad("too many frames");
      for (int f = a; f <= b; f += step) frames.push_back(f);
    }
  }
  if (frames.empty()) bad("no frames");
  return frames;
}

}  // namespace murk
