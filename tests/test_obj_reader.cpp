// The OBJ reader (scene/obj.h): streaming, so its memory is the mesh it
// returns plus a constant however long a line is (issue 14: one 10 MB face
// line peaked at 1.5 GB). Memory is measured with a counting operator new
// in this executable (no timing).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>
#include <string>

#include "core/error.h"
#include "scene/obj.h"

#include "alloc_counter.h"

namespace murk {
namespace {

using test::peakOf;

std::filesystem::path writeFile(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

template <class T>
size_t capacityBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

size_t meshBytes(const TriangleMesh& m) {
  return capacityBytes(m.positions) + capacityBytes(m.normals) + capacityBytes(m.triangles) +
         capacityBytes(m.triNormals);
}

std::string messageOf(const std::string& text) {
  std::istringstream in(text);
  try {
    readObj(in, "m.obj", "s.json: shapes[0]");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const std::string kTri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

TEST(ObjReader, TrianglesAndQuadsAsTheFanLargerPolygonsByEars) {
  std::istringstream in(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 1 0\n"
      "f -5 -4 -3\nf 1 2 3 4\nf 1 2 3 4 5\n");
  const TriangleMesh m = readObj(in, "m.obj", "s.json: shapes[0]");
  using T = std::array<int, 3>;
  const std::vector<T> want = {{0, 1, 2},                         // triangle
                               {0, 1, 2}, {0, 2, 3},              // quad: the fan
                               {0, 1, 2}, {2, 3, 4}, {0, 2, 4}};  // pentagon: two ears, then the rest
  EXPECT_EQ(m.triangles, want);
  EXPECT_TRUE(m.triNormals.empty());  // no face refers to a normal
}

// A convex polygon with n corners on the outline of the unit square (the
// top of the glass cube that took minutes under the photon integrator):
// n - 2 triangles, all facing +z, covering the square exactly once (their
// areas sum to 1), and no point of it inside the bounding boxes of more
// than O(log n) triangles. The fan gave slivers from corner 0 with ~n/4 of
// them over most points; ray traversal costs that many triangle tests.
TEST(ObjReader, LargePolygonHasNoSlivers) {
  const int perEdge = 25000, n = 4 * perEdge;
  std::string text;
  const double cx[4] = {0, 1, 1, 0}, cy[4] = {0, 0, 1, 1};
  for (int e = 0; e < 4; ++e)
    for (int i = 0; i < perEdge; ++i) {
      const double t = double(i) / perEdge;
      const double x = cx[e] + (cx[(e + 1) % 4] - cx[e]) * t, y = cy[e] + (cy[(e + 1) % 4] - cy[e]) * t;
      text += "v " + std::to_string(x) + " " + std::to_string(y) + " 0\n";
    }
  text += "f";
  for (int i = 1; i <= n; ++i) text += " " + std::to_string(i);
  std::istringstream in(text + "\n");
  const TriangleMesh m = readObj(in, "square.obj", "s.json: shapes[0]");
  ASSERT_EQ(m.triangles.size(), size_t(n - 2));
  double area = 0;
  for (const auto& t : m.triangles) {
    const Vec3 a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
    const double z = cross(b - a, c - a).z;
    EXPECT_GE(z, 0.0);
    area += 0.5 * z;
  }
  EXPECT_NEAR(area, 1.0, 1e-9);
  // Boxes over a grid of points inside the square.
  const int g = 16;
  std::vector<int> over(g * g, 0);
  for (const auto& t : m.triangles) {
    double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 2; ++a) {
        lo[a] = std::min(lo[a], m.positions[t[k]][a]);
        hi[a] = std::max(hi[a], m.positions[t[k]][a]);
      }
    for (int j = 0; j < g; ++j)
      for (int i = 0; i < g; ++i) {
        const double x = (i + 0.5) / g, y = (j + 0.5) / g;
        if (x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1]) ++over[j * g + i];
      }
  }
  const int worst = *std::max_element(over.begin(), over.end());
  EXPECT_LE(worst, 2 * 17) << "a point lies in " << worst << " triangle boxes (log2 n = 16.6)";
}

TEST(ObjReader, NormalsFromTheFirstFaceThatHasThem) {
  std::istringstream in(kTri + "vn 0 0 1\nf 1 2 3\nf 1//1 2 3//1\nf 3 2 1\n");
  const TriangleMesh m = readObj(in, "m.obj", "s.json: shapes[0]");
  ASSERT_EQ(m.triNormals.size(), 3u);
  EXPECT_EQ(m.triNormals[0], (std::array<int, 3>{-1, -1, -1}));
  EXPECT_EQ(m.triNormals[1], (std::array<int, 3>{0, -1, 0}));
  EXPECT_EQ(m.triNormals[2], (std::array<int, 3>{-1, -1, -1}));
}

TEST(ObjReader, LineEndingsCommentsAndMessages) {
  EXPECT_EQ(messageOf(kTri + "f 1 2 3"), "(no error)");  // no final newline
  EXPECT_EQ(messageOf("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\n# c\r\n\r\nf 1 2 3\r\n"), "(no error)");
  EXPECT_EQ(messageOf("\tv 0 0 0 1\nv 1 0 0\nv  0 1 0\nvt 0 0\nusemtl x\nf 1/1 2/1 3/1\n"), "(no error)");
  EXPECT_EQ(messageOf(kTri + "\nf 1 2\n"), "m.obj:5: face with fewer than 3 vertices");
  EXPECT_EQ(messageOf(kTri + "f 1 2 4\n"), "m.obj:4: index 4 out of range (3 defined)");
  EXPECT_EQ(messageOf("v 0 0\nf 1 2 3\n"), "m.obj:1: malformed vertex");
  EXPECT_EQ(messageOf("v 0 0 0x\n"), "m.obj:1: malformed vertex");
  EXPECT_EQ(messageOf("v 0 0 nan\n"), "m.obj:1: vertex coordinate out of float range or not finite");
  EXPECT_EQ(messageOf("v 0 0 1e999\n"), "m.obj:1: vertex coordinate out of float range or not finite");
  EXPECT_EQ(messageOf(kTri + "vn 0 0\n"), "m.obj:4: malformed normal");
  EXPECT_EQ(messageOf(kTri + "f 1 2 " + std::string(1000, '3') + "\n"),
            "m.obj:4: malformed face element \"" + std::string(37, '3') + "...\"");
  EXPECT_EQ(messageOf(kTri), "s.json: shapes[0]: mesh file \"m.obj\" has no faces");
  EXPECT_EQ(messageOf(""), "s.json: shapes[0]: mesh file \"m.obj\" has no faces");
}

TEST(ObjReader, FileAndStreamReadTheSame) {
  const std::string text = kTri + "vn 0 0 1\nf 1//1 2//1 3//1\nf 3 2 1\n";
  const auto path = writeFile("murk_obj_reader_same.obj", text);
  const TriangleMesh a = loadObj(path.string(), "s.json: shapes[0]");
  std::istringstream in(text);
  const TriangleMesh b = readObj(in, path.string(), "s.json: shapes[0]");
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.triNormals, b.triNormals);
  EXPECT_EQ(a.positions.size(), b.positions.size());
  std::filesystem::remove(path);
}

// A 10 MB face line: the reader's peak is the mesh it returns (with the
// vectors' growth, at most 1.5x their final capacity) plus a constant; it
// used to hold the line, a copy of it and every index before the triangles.
TEST(ObjReader, LongFaceLinePeakIsTheMeshPlusAConstant) {
  std::string text;
  const int n = 1000;
  for (int i = 0; i < n; ++i) text += "v " + std::to_string(i) + " 0 " + std::to_string(i % 7) + "\n";
  std::string face = "f";
  size_t elements = 0;
  while (face.size() < (10u << 20)) {
    face += " " + std::to_string(1 + elements % n);
    ++elements;
  }
  const auto path = writeFile("murk_obj_reader_long_face.obj", text + face + "\n");
  face.clear();
  face.shrink_to_fit();
  text.clear();
  text.shrink_to_fit();
  TriangleMesh m;
  const size_t peak = peakOf([&] { m = loadObj(path.string(), "s.json: shapes[0]"); });
  std::filesystem::remove(path);
  EXPECT_EQ(m.triangles.size(), elements - 2);
  EXPECT_TRUE(m.triNormals.empty());
  const size_t bound = meshBytes(m) * 3 / 2 + (256u << 10);
  EXPECT_LE(peak, bound) << "peak " << peak << " B for a mesh of " << meshBytes(m) << " B";
}

// Lines that are not kept cost nothing however long they are: a 10 MB
// comment, texture coordinate line or (refused) face token.
TEST(ObjReader, LongIgnoredOrMalformedLinesUseConstantMemory) {
  const std::string big(10u << 20, '7');
  for (const std::string& line : {"# " + big, "vt " + big, "f 1 2 " + big, "v 1 2 " + big}) {
    const auto path = writeFile("murk_obj_reader_long_line.obj", kTri + line + "\nf 1 2 3\n");
    std::string msg = "(no error)";
    const size_t peak = peakOf([&] {
      try {
        loadObj(path.string(), "s.json: shapes[0]");
      } catch (const Error& e) {
        msg = e.what();
      }
    });
    std::filesystem::remove(path);
    EXPECT_LE(peak, size_t(64) << 10) << line.substr(0, 4) << ": " << msg;
    EXPECT_LT(msg.size(), 200u);
  }
}

}  // namespace
}  // namespace murk
