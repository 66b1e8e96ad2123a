// Minimal Wavefront OBJ reader: v, vn, f (polygons fanned into triangles,
// negative indices); everything else is ignored.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/math.h"

namespace murk {

struct TriangleMesh {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;                  // as in the file (may be empty)
  std::vector<std::array<int, 3>> triangles;  // indices into positions
  std::vector<std::array<int, 3>> triNormals; // indices into normals, -1 = none
};

TriangleMesh loadObj(const std::string& path, const std::string& where);

}  // namespace murk
