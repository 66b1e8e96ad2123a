// Minimal Wavefront OBJ reader: v, vn, f (polygons cut into triangles,
// negative indices); everything else is ignored. Polygons are assumed
// convex (as the fan triangulation of most readers does): triangles and
// quads are split as by the fan (c0, c[k-1], c[k]); larger polygons into
// ears whose sizes halve level by level (obj.cpp), the same surface for a
// convex planar polygon but without the fan's slivers.
#pragma once

#include <array>
#include <iosfwd>
#include <string>
#include <vector>

#include "core/math.h"

namespace murk {

struct TriangleMesh {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;                  // as in the file (may be empty)
  std::vector<std::array<int, 3>> triangles;  // indices into positions
  // Indices into normals (-1 = none), one per triangle; empty when no face
  // of the file refers to a normal.
  std::vector<std::array<int, 3>> triNormals;
};

// Reads the OBJ file at `path`; `where` (scene file and JSON path) prefixes
// the messages that are not about a line of the file.
TriangleMesh loadObj(const std::string& path, const std::string& where);

// The same reader on a stream; `name` stands for the file in messages
// ("name:line: ..."). It streams: whatever the length of a line, it holds
// one token (at most kMaxObjToken characters) and the face's first and
// previous vertex, so its memory is the mesh it returns plus a constant.
TriangleMesh readObj(std::istream& in, const std::string& name, const std::string& where);

constexpr size_t kMaxObjToken = 256;

}  // namespace murk
