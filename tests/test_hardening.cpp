// Hardening (issue 14): the strict JSON reader, range limits on parsed
// scenes, the ray guard in front of Embree, and the OBJ token checks.
// The CLI side (exit codes, untouched outputs) is tests/python/test_hardening.py.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "core/error.h"
#include "core/limits.h"
#include "geometry/geometry.h"
#include "render/resources.h"
#include "scene/json_reader.h"
#include "scene/obj.h"
#include "scene/scene_desc.h"

namespace murk {
namespace {

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(StrictJson, KeepsKeyOrderAndRefusesDuplicates) {
  const auto j = readStrictJson(R"({"b": 1, "a": [true, null, {"z": 2, "y": 3}]})", "s.json");
  EXPECT_EQ(j.dump(), R"({"b":1,"a":[true,null,{"z":2,"y":3}]})");
  EXPECT_EQ(messageOf([] { readStrictJson(R"({"a": [0, {"k": 1, "k": 2}]})", "s.json"); }),
            "s.json: a[1]: duplicate key \"k\"");
  EXPECT_EQ(messageOf([] { readStrictJson(R"({"k": 1, "k": 2})", "s.json"); }),
            "s.json: duplicate top-level key \"k\"");
}

TEST(StrictJson, NulBytesAndSyntaxErrorsGiveLineAndColumn) {
  const std::string withNul = std::string("{\"a\": 1}\n\0garbage", 17);
  EXPECT_EQ(messageOf([&] { readStrictJson(withNul, "s.json"); }),
            "s.json: invalid JSON at line 2, column 1 (byte offset 9): unexpected NUL byte (is this a binary file?)");
  const std::string m = messageOf([] { readStrictJson("{\"a\": 1,\n  x}", "s.json"); });
  EXPECT_EQ(m.rfind("s.json: invalid JSON at line 2, column 3", 0), 0u) << m;
}

TEST(StrictJson, DepthIsBoundedWithoutRecursion) {
  const int n = limits::kMaxJsonDepth;
  const std::string ok = std::string(size_t(n), '[') + std::string(size_t(n), ']');
  EXPECT_EQ(jsonDepth(readStrictJson(ok, "s.json")), n);
  const std::string deep = "{\"a\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  const std::string m = messageOf([&] { readStrictJson(deep, "s.json"); });
  EXPECT_NE(m.find("s.json: a"), std::string::npos) << m.substr(0, 200);
  EXPECT_NE(m.find("nesting deeper than 256"), std::string::npos) << m.substr(0, 200);
  EXPECT_LT(m.size(), 2000u);
}

TEST(StrictJson, ManyKeysParseInLinearTime) {
  // 200,000 keys: quadratic insertion (ordered_map::emplace) would be ~2e10
  // string compares; this would time out rather than pass if it came back.
  std::string text = "{";
  for (int i = 0; i < 200000; ++i) text += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":" + std::to_string(i);
  text += "}";
  const auto j = readStrictJson(text, "s.json");
  ASSERT_EQ(j.size(), 200000u);
  EXPECT_EQ(j.begin().key(), "k0");
  EXPECT_EQ(j.find("k199999")->get<int>(), 199999);
}

TEST(Messages, ShortenKeepsOneLine) {
  EXPECT_EQ(shortenForMessage("abc", 10), "abc");
  EXPECT_EQ(shortenForMessage(std::string(100, 'x'), 10), std::string(10, 'x') + "...");
  EXPECT_EQ(shortenForMessage(std::string("a\0b\x01", 4), 10), "a?b?");
  EXPECT_EQ(shortenForMessage("\xc3\xa9\xc3\xa9", 3), "\xc3\xa9...");  // never half a UTF-8 character
  EXPECT_LE(quoteKey(std::string(100000, 'k')).size(), 70u);
}

const char* kCamera = R"("camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]})";

std::string parseError(const std::string& extra, const std::vector<std::string>& overrides = {}) {
  return messageOf([&] { parseSceneText("{" + std::string(kCamera) + ", " + extra + "}", "s.json", "/", overrides); });
}

TEST(SceneLimits, EachLimitNamesItsPath) {
  EXPECT_EQ(parseError(R"("shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 1e18}])"),
            "s.json: shapes[0].radius: expected a radius of magnitude <= 1e+12, got 1e+18");
  EXPECT_EQ(parseError(R"("lights": [{"type": "environment", "radiance": 3.5e38}])"),
            "s.json: lights[0].radiance: expected components <= 1e+20 (larger values overflow the float image), "
            "got 3.5e+38");
  EXPECT_EQ(parseError(R"("render": {"spp": 2147483647})"),
            "s.json: render.spp: expected at most 1048576 (samples per pixel), got 2147483647");
  EXPECT_EQ(parseError(R"("media": [{"type": "homogeneous", "sigma_s": [1, 1e17, 1]}])"),
            "s.json: media[0].sigma_s: expected components <= 1e+12 per unit length, got 1e+17");
  EXPECT_EQ(
      parseError(R"("shapes": [{"type": "mesh", "file": "a.obj", "transform": {"scale": 1e308}}])"),
      "s.json: shapes[0].transform: expected transform entries of magnitude <= 1e+12, got 1e+308 (row 0, column 0)");
  EXPECT_NE(parseError(R"("render": {"spp": 1})", {"camera.position=[0,0,1e19]"}).find("camera.position[2]"),
            std::string::npos);
}

TEST(SceneLimits, ValuesAtTheLimitsPass) {
  EXPECT_EQ(parseError(R"("shapes": [{"type": "sphere", "center": [1e12, 0, 0], "radius": 1e12}],
                          "render": {"spp": 1048576, "photons": {"volume": 5000000000}})"),
            "(no error)");
}

// A scene with one unit quad at z = 0 facing +z.
SceneDesc quadScene() {
  SceneDesc d;
  d.sourceName = "s.json";
  ShapeDesc q;
  q.type = ShapeDesc::Type::Quad;
  q.corner = Vec3(-1, -1, 0);
  q.u = Vec3(2, 0, 0);
  q.v = Vec3(0, 2, 0);
  q.jsonPath = "shapes[0]";
  d.shapes.push_back(q);
  return d;
}

TEST(RayGuard, NonFiniteOrHugeRaysAreNotTraced) {
  const Geometry g(quadScene());
  SurfaceHit hit;
  ASSERT_TRUE(g.intersect({Vec3(0, 0, 1), Vec3(0, 0, -1)}, kInfinity, &hit));
  EXPECT_NEAR(hit.t, 1.0, 1e-6);
  const uint64_t before = Geometry::untraceableRays();
  const double nan = std::nan("");
  // Each of these aborted Embree (Assertion ray.valid()) in a debug build,
  // or was undefined behaviour in a release build.
  EXPECT_FALSE(g.intersect({Vec3(nan, 0, 1), Vec3(0, 0, -1)}, kInfinity, &hit));
  EXPECT_FALSE(g.intersect({Vec3(0, 0, 1), Vec3(0, nan, -1)}, kInfinity, &hit));
  EXPECT_FALSE(g.intersect({Vec3(0, 0, 1e19), Vec3(0, 0, -1)}, kInfinity, &hit));
  EXPECT_FALSE(g.occluded({Vec3(0, 0, 1), Vec3(0, 0, -kInfinity)}, kInfinity));
  EXPECT_FALSE(g.occluded({Vec3(0, 0, 1), Vec3(0, 0, -1)}, nan));
  EXPECT_EQ(Geometry::untraceableRays() - before, 5u);
  EXPECT_TRUE(g.occluded({Vec3(0, 0, 1), Vec3(0, 0, -1)}, 2.0));
}

std::string objError(const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / "murk_hardening_test.obj";
  { std::ofstream(path) << text; }
  const std::string m = messageOf([&] { loadObj(path.string(), "s.json: shapes[0]"); });
  std::filesystem::remove(path);
  const size_t colon = m.find(".obj:");
  return colon == std::string::npos ? m : m.substr(colon + 1);
}

TEST(ObjReaderTokens, IndicesAreWholeIntegersAndCoordinatesFitFloat) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  EXPECT_EQ(objError(tri + "f 1 2 3\n"), "(no error)");
  EXPECT_EQ(objError(tri + "vn 0 0 1\nf 1//1 2//1 3//1\nf -1 -2 -3\nf 1/1/1 2/2/1 3/3/1\nf 1/1 2/2 3/3\n"),
            "(no error)");
  EXPECT_EQ(objError(tri + "f 1.5 2 3\n"), "obj:4: malformed face element \"1.5\"");
  EXPECT_EQ(objError(tri + "f 1 2a 3\n"), "obj:4: malformed face element \"2a\"");
  EXPECT_EQ(objError(tri + "f 1 2 3//x\n"), "obj:4: malformed face element \"3//x\"");
  EXPECT_EQ(objError(tri + "f 1 2 3//\n"), "obj:4: malformed face element \"3//\"");
  EXPECT_EQ(objError(tri + "f 1 2 4294967299\n"), "obj:4: malformed face element \"4294967299\"");
  EXPECT_EQ(objError("v 0 0 0\nv 3.4028236e38 0 0\nv 0 1 0\nf 1 2 3\n"),
            "obj:2: vertex coordinate out of float range or not finite");
  EXPECT_EQ(objError("v 0 0 0\nv 3.4028234e38 0 0\nv 0 1 0\nf 1 2 3\n"), "(no error)");
}

}  // namespace
}  // namespace murk

namespace murk {
namespace {

TEST(Resources, ByteSizes) {
  double b = 0;
  EXPECT_TRUE(parseByteSize("8G", &b));
  EXPECT_EQ(b, 8.0 * (1 << 30));
  EXPECT_TRUE(parseByteSize("512 MiB", &b));
  EXPECT_EQ(b, 512.0 * (1 << 20));
  EXPECT_TRUE(parseByteSize("1.5gb", &b));
  EXPECT_EQ(b, 1.5 * (1 << 30));
  EXPECT_TRUE(parseByteSize("1000", &b));
  EXPECT_EQ(b, 1000.0);
  for (const char* s : {"", "G", "12X", "-1G", "0", "nan", "inf", "1e400"}) EXPECT_FALSE(parseByteSize(s, &b)) << s;
  EXPECT_EQ(formatBytes(1536), "1.5 KiB");
  EXPECT_GT(physicalMemoryBytes(), 0.0);
}

}  // namespace
}  // namespace murk
