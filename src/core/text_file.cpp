#include "core/text_file.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "core/interrupt.h"

namespace murk {

namespace fs = std::filesystem;

void writeTextFileAtomic(const std::string& path, const std::string& text) {
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(dir)) fail(path, ": output folder \"", dir.string(), "\" does not exist");
  const fs::path tmp = dir / strCat(".", target.filename().string(), ".tmp", ::getpid());
  const PendingOutput pending(tmp.string());  // removed if a signal ends the process now
  std::FILE* f = std::fopen(tmp.string().c_str(), "wb");
  if (!f) fail(path, ": cannot open for writing");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.string().c_str());
    fail(path, ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.string().c_str());
    fail(path, ": cannot move the finished file into place: ", ec.message());
  }
}

}  // namespace murk
