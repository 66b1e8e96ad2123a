#include "scene/obj.h"

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace murk {

namespace {

// A whole token as a non-zero integer (OBJ indices are 1-based, negative =
// relative): "1.5" or "1a" are malformed, not read by their leading digits.
bool parseObjIndex(const std::string& s, int* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size() || v < -INT32_MAX || v > INT32_MAX) return false;
  *out = int(v);
  return true;
}

// Coordinates must fit a float (surfaces are stored in float for Embree).
bool floatRange(const Vec3& p) {
  return std::abs(p.x) <= FLT_MAX && std::abs(p.y) <= FLT_MAX && std::abs(p.z) <= FLT_MAX;
}

}  // namespace

TriangleMesh loadObj(const std::string& path, const std::string& where) {
  std::ifstream in(path);
  if (!in) fail(where, ": cannot open mesh file \"", path, "\"");
  TriangleMesh m;
  std::string line;
  int lineNo = 0;
  auto resolve = [&](int idx, size_t count) -> int {
    const int r = idx > 0 ? idx - 1 : int(count) + idx;
    if (idx == 0 || r < 0 || r >= int(count))
      fail(path, ":", lineNo, ": index ", idx, " out of range (", count, " defined)");
    return r;
  };
  while (std::getline(in, line)) {
    ++lineNo;
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Vec3 p;
      if (!(ls >> p.x >> p.y >> p.z)) fail(path, ":", lineNo, ": malformed vertex");
      if (!floatRange(p)) fail(path, ":", lineNo, ": vertex coordinate out of float range or not finite");
      m.positions.push_back(p);
    } else if (tag == "vn") {
      Vec3 n;
      if (!(ls >> n.x >> n.y >> n.z)) fail(path, ":", lineNo, ": malformed normal");
      if (!floatRange(n)) fail(path, ":", lineNo, ": normal component out of float range or not finite");
      m.normals.push_back(n);
    } else if (tag == "f") {
      std::vector<int> vi, ni;
      std::string tok;
      while (ls >> tok) {
        int v = 0, n = 0, t = 0;
        // v, v/t, v//n or v/t/n, each part a whole integer.
        const size_t s1 = tok.find('/');
        const size_t s2 = s1 == std::string::npos ? std::string::npos : tok.find('/', s1 + 1);
        bool ok = parseObjIndex(tok.substr(0, s1), &v);
        if (ok && s1 != std::string::npos) {
          const std::string tt = tok.substr(s1 + 1, s2 == std::string::npos ? std::string::npos : s2 - s1 - 1);
          ok = (tt.empty() && s2 != std::string::npos) || parseObjIndex(tt, &t);
          if (ok && s2 != std::string::npos) ok = parseObjIndex(tok.substr(s2 + 1), &n) ||
                                                 (tok.size() == s2 + 1 && !tt.empty());
        }
        (void)t;  // texture coordinates are not used
        if (!ok) {
          const std::string shown = tok.size() > 40 ? tok.substr(0, 37) + "..." : tok;
          fail(path, ":", lineNo, ": malformed face element \"", shown, "\"");
        }
        vi.push_back(resolve(v, m.positions.size()));
        ni.push_back(n != 0 ? resolve(n, m.normals.size()) : -1);
      }
      if (vi.size() < 3) fail(path, ":", lineNo, ": face with fewer than 3 vertices");
      for (size_t k = 1; k + 1 < vi.size(); ++k) {
        m.triangles.push_back({vi[0], vi[k], vi[k + 1]});
        m.triNormals.push_back({ni[0], ni[k], ni[k + 1]});
      }
    }
  }
  if (m.triangles.empty()) fail(where, ": mesh file \"", path, "\" has no faces");
  return m;
}

}  // namespace murk
