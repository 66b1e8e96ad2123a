// Small text outputs (statistics JSON) written like the images: to a
// temporary name in the same folder, then renamed, so a reader never sees a
// partial file and a failed write keeps the previous one.
#pragma once

#include <string>

namespace murk {

// Throws murk::Error naming the path when the folder is missing or the write fails.
void writeTextFileAtomic(const std::string& path, const std::string& text);

}  // namespace murk
