// Errors carry their source: a file, a JSON path, a grid, a voxel.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace murk {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

template <typename... Args>
std::string strCat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

template <typename... Args>
[[noreturn]] void fail(const Args&... args) {
  throw Error(strCat(args...));
}

#define MURK_CHECK(cond, ...)                                                                                     \
  do {                                                                                                            \
    if (!(cond)) ::murk::fail("internal check failed: " #cond " at " __FILE__ ":", __LINE__, " ", ##__VA_ARGS__); \
  } while (0)

}  // namespace murk
