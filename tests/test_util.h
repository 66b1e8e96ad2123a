// Helpers shared by the C++ tests: unique temp folders (safe under ctest -j),
// VDB grids built in code, and one-call renders of JSON scenes.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <openvdb/openvdb.h>

#include "integrators/integrator.h"
#include "media/vdb_medium.h"
#include "render/renderer.h"
#include "scene/scene_desc.h"
#include "world/scene.h"

namespace murk::test {

// A fresh folder per test (name includes the test and the process id).
inline std::string tempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "_" + info->name();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  const auto dir = std::filesystem::temp_directory_path() / ("murk_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir.string();
}

// An n^3 grid of constant value v (voxels 0..n-1) with the given voxel size
// and origin of voxel (0,0,0). GridT is FloatGrid or DoubleGrid.
template <typename GridT = openvdb::FloatGrid>
typename GridT::Ptr makeBoxGrid(int nx, int ny, int nz, double v, double voxel, const openvdb::Vec3d& origin) {
  initVdb();
  auto g = GridT::create(0);
  g->tree().denseFill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(nx - 1, ny - 1, nz - 1)),
                      typename GridT::ValueType(v), true);
  auto xf = openvdb::math::Transform::createLinearTransform(voxel);
  xf->postTranslate(origin);
  g->setTransform(xf);
  g->setName("density");
  g->setGridClass(openvdb::GRID_FOG_VOLUME);
  return g;
}

inline void writeGrids(const std::string& path, const openvdb::GridPtrVec& grids) {
  openvdb::io::File f(path);
  f.write(grids);
  f.close();
}

inline RenderResult renderJson(const std::string& json, const std::string& baseDir, int threads = 2,
                               const int* crop = nullptr) {
  const SceneDesc desc = parseSceneText(json, "test.json", baseDir);
  auto scene = buildScene(desc);
  auto integrator = makeIntegrator(*scene);
  RenderOptions opt;
  opt.threads = threads;
  if (crop)
    for (int i = 0; i < 4; ++i) opt.crop[i] = crop[i];
  return render(*scene, *integrator, opt);
}

// Mean and standard error of one channel over all pixels.
struct ImageStats {
  double mean[3] = {0, 0, 0};
  double stderr_[3] = {0, 0, 0};
  double alphaMean = 0;
};
inline double rmse(const Image& a, const Image& b) {
  double s = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) s += sqr(double(a.rgb[i]) - b.rgb[i]);
  return std::sqrt(s / a.rgb.size());
}

inline ImageStats imageStats(const Image& img) {
  ImageStats s;
  const size_t n = size_t(img.width) * img.height;
  for (int c = 0; c < 3; ++c) {
    double sum = 0, sum2 = 0;
    for (size_t i = 0; i < n; ++i) {
      const double v = img.rgb[i * 3 + c];
      sum += v;
      sum2 += v * v;
    }
    s.mean[c] = sum / n;
    const double var = std::max(0.0, sum2 / n - s.mean[c] * s.mean[c]);
    s.stderr_[c] = std::sqrt(var / n);
  }
  for (float a : img.alpha) s.alphaMean += a;
  s.alphaMean /= double(std::max<size_t>(1, img.alpha.size()));
  return s;
}

// A ball of radius 8 voxels (voxel 0.0625) with density 1 - r^2, as
// "density" in dir/name (no active voxels when empty); returns name.
inline std::string writeBallCloud(const std::string& dir, const char* name, bool empty = false) {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  if (!empty) {
    auto acc = g->getAccessor();
    for (int x = -8; x <= 8; ++x)
      for (int y = -8; y <= 8; ++y)
        for (int z = -8; z <= 8; ++z) {
          const double r = std::sqrt(double(x * x + y * y + z * z)) / 8;
          if (r < 1) acc.setValue(openvdb::Coord(x, y, z), float(1 - r * r));
        }
  }
  g->setTransform(openvdb::math::Transform::createLinearTransform(0.0625));
  g->setName("density");
  writeGrids(dir + "/" + name, {g});
  return name;
}

// Irradiance at the origin from volume emission (red channel) under a slab
// of the emission tests (support x, z in [-1.05, 1.05], y in [0.95, 1.2];
// voxel 0.05, 4 quadrature points per voxel edge): the quadrature of
// eps(x) cos(theta) / r^2 over the slab.
inline double slabFloorIrradiance(const Scene& scene) {
  auto ctx = scene.media.makeContext();
  const double h = 0.0125;
  double E = 0;
  for (double x = -1.05 + 0.5 * h; x < 1.05; x += h)
    for (double z = -1.05 + 0.5 * h; z < 1.05; z += h)
      for (double y = 0.95 + 0.5 * h; y < 1.2; y += h) {
        const double eps = scene.media.emission(Vec3(x, y, z), *ctx).r;
        if (eps <= 0) continue;
        const double r2 = x * x + y * y + z * z;
        E += eps * (y / std::sqrt(r2)) / r2 * h * h * h;
      }
  return E;
}

// The floor (albedo 0.8) under that slab, whose emission has colour
// (1, 0.5, 0.25): each channel's pixel mean equals 0.8 / pi E colour within
// tol + 4 standard errors (the pixels are independent estimates of one point).
inline void expectFloorUnderSlab(const ImageStats& s, double E, double tol, const char* what) {
  const RGB color(1, 0.5, 0.25);
  for (int c = 0; c < 3; ++c) {
    const double expect = 0.8 / kPi * E * color[c];
    EXPECT_NEAR(s.mean[c] / expect, 1.0, tol + 4 * s.stderr_[c] / expect) << what << ", channel " << c;
  }
  std::printf("%s: mean %.5f expect %.5f (stderr %.5f)\n", what, s.mean[0], 0.8 / kPi * E, s.stderr_[0]);
}

}  // namespace murk::test
