#include "image/image_check.h"

#include <map>

#include "core/error.h"
#include "image/image.h"

namespace murk {

bool imageFileComplete(const std::string& path, std::string* why) {
  try {
    std::map<std::string, std::string> meta;
    const Image img = readImage(path, &meta);
    if (img.width <= 0 || img.height <= 0) {
      *why = "it has no pixels";
      return false;
    }
    // A progressive render's checkpoint is whole but not finished.
    if (const auto it = meta.find("murk:checkpoint"); it != meta.end() && it->second == "1") {
      *why = "it is a checkpoint of an unfinished render; --resume continues it";
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    std::string m = e.what();
    if (m.size() > 200) m = m.substr(0, 197) + "...";
    *why = m;
    return false;
  }
}

}  // namespace murk
