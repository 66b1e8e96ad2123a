#include "image/image_check.h"

#include "core/error.h"
#include "image/image.h"

namespace murk {

bool imageFileComplete(const std::string& path, std::string* why) {
  try {
    const Image img = readImage(path);
    if (img.width <= 0 || img.height <= 0) {
      *why = "it has no pixels";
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
