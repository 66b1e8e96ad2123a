#include "scene/obj.h"

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <istream>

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

// A whole token as a number (strtod: overflow gives +-HUGE_VAL, caught by
// floatRange; "nan" and "inf" are read and refused there).
bool parseObjCoordinate(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

// Coordinates must fit a float (surfaces are stored in float for Embree).
bool floatRange(const Vec3& p) {
  return std::abs(p.x) <= FLT_MAX && std::abs(p.y) <= FLT_MAX && std::abs(p.z) <= FLT_MAX;
}

// One corner of a face: position and normal index (-1 = none).
struct Corner {
  int v, n;
};

void addTriangle(const Corner& a, const Corner& b, const Corner& c, TriangleMesh* m) {
  m->triangles.push_back({a.v, b.v, c.v});
  if (!m->triNormals.empty() || a.n >= 0 || b.n >= 0 || c.n >= 0) {
    // The first normal of the file: the triangles before it have none.
    m->triNormals.resize(m->triangles.size() - 1, {-1, -1, -1});
    m->triNormals.push_back({a.n, b.n, c.n});
  }
}

// Triangulates a polygon as its corners arrive by cutting off ears: level 0
// cuts (c0, c1, c2), (c2, c3, c4), ...; the corners it keeps (c0, c2, c4,
// ...) are level 1's polygon, cut the same way, and so on; what is left at
// the end (at most two corners per level, in order) is fanned from c0.
// Triangles and quads come out exactly as the fan (c0, c[k-1], c[k]) did; a
// convex planar polygon is covered the same, but by triangles whose sizes
// halve level by level, so a point of it lies in the bounding boxes of
// O(log n) of them. The fan of a polygon with n corners on its outline
// makes slivers from c0 whose boxes overlap O(n) deep, and ray traversal
// (Embree) was that much slower: 10^6 corners took minutes to render.
// Memory: two corners per level, one level per doubling of the corners.
class PolygonTriangulator {
 public:
  void add(const Corner& c, TriangleMesh* m) { push(0, c, m); }
  void finish(TriangleMesh* m) {
    // The polygon left: the top level's corners, then each lower level's
    // pending middle corner, in the order of the face.
    Corner left[2 * kLevels];
    int count = 0;
    for (int k = levels_ - 1; k >= 0; --k) {
      const Level& L = level_[k];
      if (k == levels_ - 1 && L.hasAnchor) left[count++] = L.anchor;
      if (L.hasMiddle) left[count++] = L.middle;
    }
    for (int i = 2; i < count; ++i) addTriangle(left[0], left[i - 1], left[i], m);
  }

 private:
  static constexpr int kLevels = 64;  // 2^63 corners
  struct Level {
    Corner anchor{}, middle{};
    bool hasAnchor = false, hasMiddle = false, passed = false;
  };
  void push(int k, const Corner& c, TriangleMesh* m) {
    MURK_CHECK(k < kLevels, "OBJ face with more than 2^63 corners");
    if (k == levels_) levels_ = k + 1;
    Level& L = level_[k];
    if (!L.hasAnchor) {
      L.anchor = c;
      L.hasAnchor = true;
    } else if (!L.hasMiddle) {
      L.middle = c;
      L.hasMiddle = true;
    } else {
      addTriangle(L.anchor, L.middle, c, m);
      // The level's first corner goes up with its first ear (not before:
      // the top level keeps it, or every corner would climb every level).
      if (!L.passed) push(k + 1, L.anchor, m);
      L.passed = true;
      L.anchor = c;
      L.hasMiddle = false;
      push(k + 1, c, m);
    }
  }
  Level level_[kLevels];
  int levels_ = 0;
};

bool isBlank(int c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Reads the file's characters one token at a time, never a whole line.
class Tokens {
 public:
  explicit Tokens(std::streambuf* sb) : sb_(sb) {}

  // The next token of the current line into `tok` (false at the end of the
  // line). A token longer than kMaxObjToken keeps its first kMaxObjToken
  // characters and sets `truncated`; the rest is skipped.
  bool next(std::string* tok, bool* truncated) {
    tok->clear();
    *truncated = false;
    int c = sb_->sgetc();
    while (isBlank(c)) c = sb_->snextc();
    if (c == EOF || c == '\n') return false;
    while (c != EOF && c != '\n' && !isBlank(c)) {
      if (tok->size() < kMaxObjToken)
        tok->push_back(char(c));
      else
        *truncated = true;
      c = sb_->snextc();
    }
    return true;
  }
  // Skips the rest of the line and its newline; false at the end of the file.
  bool endLine() {
    int c = sb_->sgetc();
    while (c != EOF && c != '\n') c = sb_->snextc();
    if (c == EOF) return false;
    sb_->sbumpc();
    return sb_->sgetc() != EOF;
  }

 private:
  std::streambuf* sb_;
};

}  // namespace

TriangleMesh readObj(std::istream& in, const std::string& name, const std::string& where) {
  TriangleMesh m;
  std::streambuf* sb = in.rdbuf();
  if (!sb) fail(where, ": cannot read mesh file \"", name, "\"");
  Tokens toks(sb);
  std::string tag, tok;
  tag.reserve(kMaxObjToken);
  tok.reserve(kMaxObjToken);
  bool truncated = false;
  size_t lineNo = 0;
  auto resolve = [&](int idx, size_t count) -> int {
    const int r = idx > 0 ? idx - 1 : int(count) + idx;
    if (idx == 0 || r < 0 || r >= int(count))
      fail(name, ":", lineNo, ": index ", idx, " out of range (", count, " defined)");
    return r;
  };
  auto readVec3 = [&](const char* what) {
    Vec3 p;
    for (int a = 0; a < 3; ++a) {
      double x = 0;
      if (!toks.next(&tok, &truncated) || truncated || !parseObjCoordinate(tok, &x))
        fail(name, ":", lineNo, ": malformed ", what);
      p[a] = x;
    }
    return p;
  };
  bool more = sb->sgetc() != EOF;
  while (more) {
    ++lineNo;
    if (!toks.next(&tag, &truncated) || truncated) {
      more = toks.endLine();
      continue;
    }
    if (tag == "v") {
      const Vec3 p = readVec3("vertex");
      if (!floatRange(p)) fail(name, ":", lineNo, ": vertex coordinate out of float range or not finite");
      m.positions.push_back(p);
    } else if (tag == "vn") {
      const Vec3 n = readVec3("normal");
      if (!floatRange(n)) fail(name, ":", lineNo, ": normal component out of float range or not finite");
      m.normals.push_back(n);
    } else if (tag == "f") {
      PolygonTriangulator poly;
      size_t count = 0;
      while (toks.next(&tok, &truncated)) {
        int v = 0, n = 0, t = 0;
        // v, v/t, v//n or v/t/n, each part a whole integer.
        const size_t s1 = tok.find('/');
        const size_t s2 = s1 == std::string::npos ? std::string::npos : tok.find('/', s1 + 1);
        bool ok = !truncated && parseObjIndex(tok.substr(0, s1), &v);
        if (ok && s1 != std::string::npos) {
          const std::string tt = tok.substr(s1 + 1, s2 == std::string::npos ? std::string::npos : s2 - s1 - 1);
          ok = (tt.empty() && s2 != std::string::npos) || parseObjIndex(tt, &t);
          if (ok && s2 != std::string::npos)
            ok = parseObjIndex(tok.substr(s2 + 1), &n) || (tok.size() == s2 + 1 && !tt.empty());
        }
        (void)t;  // texture coordinates are not used
        if (!ok) {
          const std::string shown = tok.size() > 40 ? tok.substr(0, 37) + "..." : tok;
          fail(name, ":", lineNo, ": malformed face element \"", shown, "\"");
        }
        const int vi = resolve(v, m.positions.size());
        const int ni = n != 0 ? resolve(n, m.normals.size()) : -1;
        poly.add({vi, ni}, &m);
        ++count;
      }
      poly.finish(&m);
      if (count < 3) fail(name, ":", lineNo, ": face with fewer than 3 vertices");
    }
    more = toks.endLine();
  }
  if (m.triangles.empty()) fail(where, ": mesh file \"", name, "\" has no faces");
  return m;
}

TriangleMesh loadObj(const std::string& path, const std::string& where) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(where, ": cannot open mesh file \"", path, "\"");
  return readObj(in, path, where);
}

}  // namespace murk
