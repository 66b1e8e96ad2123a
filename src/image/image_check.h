// Whether an existing output file is a whole image (for --skip-existing: a
// file left truncated or corrupt by a killed writer or a full disk is not).
#pragma once

#include <string>

namespace murk {

// Reads every pixel of path; false with the reason when it cannot.
bool imageFileComplete(const std::string& path, std::string* why);

}  // namespace murk
