// Scenes and seed statistics shared by the emission and light-selection
// tests (test_emission_mis.cpp, test_medium_light.cpp,
// test_light_selection_images.cpp, test_emission_distance.cpp,
// test_emission_roulette.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>

#include "test_util.h"

namespace murk::test {

// A ball of radius 0.1 (voxel 0.025, value 1) centred at `centre`, as "density".
inline void writeEmitterBall(const std::string& path, const Vec3& centre) {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  auto xf = openvdb::math::Transform::createLinearTransform(0.025);
  xf->postTranslate(openvdb::Vec3d(centre.x, centre.y, centre.z));
  g->setTransform(xf);
  g->setName("density");
  for (int x = -4; x <= 4; ++x)
    for (int y = -4; y <= 4; ++y)
      for (int z = -4; z <= 4; ++z)
        if (x * x + y * y + z * z <= 16) g->tree().setValue(openvdb::Coord(x, y, z), 1.0f);
  writeGrids(path, {g});
}

// An emissive, scattering 6 x 5 x 4 box of varying values beside the
// origin; `lights` is the scene's "lights" entry (JSON, with its key and a
// trailing comma), if any.
inline std::unique_ptr<Scene> emitterScene(const std::string& dir, const std::string& lights = "") {
  initVdb();
  auto e = openvdb::FloatGrid::create(0.0f);
  e->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  e->setName("density");
  for (int x = 0; x < 6; ++x)
    for (int y = 0; y < 5; ++y)
      for (int z = 0; z < 4; ++z)
        e->tree().setValue(openvdb::Coord(x + 3, y - 2, z - 2), float(1 + (x * 7 + y * 3 + z) % 5));
  writeGrids(dir + "/e.vdb", {e});
  const std::string json = R"({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},
    )" + lights + R"(
    "media": [{"type": "vdb", "file": "e.vdb", "sigma_a": 2, "sigma_s": 1, "emission": {"grid": "density", "color": [1, 0.5, 0.2]}}]})";
  return buildScene(parseSceneText(json, "test.json", dir));
}

// The mean image mean over seeds and its standard error, per channel.
struct SeedMean {
  double mean[3] = {0, 0, 0}, se[3] = {0, 0, 0};
};
inline SeedMean meanOverSeeds(int seeds, const std::function<ImageStats(int k)>& render) {
  double s[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
  for (int k = 0; k < seeds; ++k) {
    const ImageStats st = render(k);
    for (int c = 0; c < 3; ++c) {
      s[c] += st.mean[c];
      s2[c] += st.mean[c] * st.mean[c];
    }
  }
  SeedMean m;
  for (int c = 0; c < 3; ++c) {
    m.mean[c] = s[c] / seeds;
    m.se[c] = std::sqrt(std::max(0.0, s2[c] / seeds - m.mean[c] * m.mean[c]) / (seeds - 1));
  }
  return m;
}

}  // namespace murk::test
