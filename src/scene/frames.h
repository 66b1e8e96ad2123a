// Frame numbers in file names: "####" (width = number of #) or printf-style
// "%04d" (also "%d"), as render farms and Houdini caches write them.
#pragma once

#include <string>
#include <vector>

namespace murk {

bool hasFramePattern(const std::string& s);
std::string substituteFrame(const std::string& pattern, int frame);
// "150-159", "1-10:2", "3", "1,4,7-9"; throws murk::Error on bad syntax.
std::vector<int> parseFrameList(const std::string& spec);

}  // namespace murk
