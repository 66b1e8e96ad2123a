#include "scene/obj.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace murk {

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
      m.positions.push_back(p);
    } else if (tag == "vn") {
      Vec3 n;
      if (!(ls >> n.x >> n.y >> n.z)) fail(path, ":", lineNo, ": malformed normal");
      m.normals.push_back(n);
    } else if (tag == "f") {
      std::vector<int> vi, ni;
      std::string tok;
      while (ls >> tok) {
        int v = 0, n = 0;
        const size_t s1 = tok.find('/');
        try {
          v = std::stoi(tok.substr(0, s1));
          if (s1 != std::string::npos) {
            const size_t s2 = tok.find('/', s1 + 1);
            if (s2 != std::string::npos && s2 + 1 < tok.size()) n = std::stoi(tok.substr(s2 + 1));
          }
        } catch (const std::exception&) {
          fail(path, ":", lineNo, ": malformed face element \"", tok, "\"");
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
