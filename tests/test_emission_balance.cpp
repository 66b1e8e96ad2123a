// Emission seen through scattering, by energy balance (issue 13, item 6).
//
// Kirchhoff's furnace: inside a closed box of white (albedo 1) diffuse
// walls, an emitting and absorbing sphere with eps(x) = c sigma_a(x) (one
// grid for both, so the ratio is the same in its soft edge) is the only
// place where light is made or destroyed. In equilibrium every point and
// direction sees L0 = c: the uniform, isotropic field L0 solves the
// radiative transfer equation (in the sphere sigma_t L0 = eps + sigma_s L0
// when sigma_a L0 = eps; pure scatterers and white walls give back what
// they receive), and it is the only solution because the sphere absorbs
// from every path eventually. Power balance: the sphere emits
// 4 pi integral eps dV and absorbs 4 pi integral sigma_a L0 dV, the same.
// A camera anywhere in the box must see L0 in every pixel: whatever the
// walls' bounces and, with a white scattering medium filling the box,
// every order of scattering. Both integrators.
#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

// A ball of radius r (voxel h) of value 1 at the origin, as "density".
void writeBall(const std::string& path, double r, double h) {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  g->setTransform(openvdb::math::Transform::createLinearTransform(h));
  g->setName("density");
  const int n = int(std::ceil(r / h)) + 1;
  for (int x = -n; x <= n; ++x)
    for (int y = -n; y <= n; ++y)
      for (int z = -n; z <= n; ++z)
        if ((x * x + y * y + z * z) * h * h <= r * r) g->tree().setValue(openvdb::Coord(x, y, z), 1.0f);
  writeGrids(path, {g});
}

// Box [-1, 1]^3 of white walls, the ball inside; `fill` adds a white medium.
std::string furnace(const std::string& integrator, int spp, int seed, bool fill, const std::string& extraRender = "") {
  std::string media = R"({"type": "vdb", "file": "ball.vdb", "sigma_a": 3, "sigma_s": 1,
                          "emission": {"grid": "density", "scale": 2, "color": [1, 0.5, 0.25]}})";
  if (fill)
    media += R"(, {"type": "homogeneous", "min": [-1, -1, -1], "max": [1, 1, 1], "sigma_a": 0, "sigma_s": 0.8,
                   "phase": {"type": "hg", "g": 0.4}})";
  return std::string(R"({"camera": {"position": [0.55, 0.4, 0.7], "look_at": [-0.3, -0.25, -0.5], "fov": 70,
                          "resolution": [8, 8]},
      "materials": {"white": {"type": "diffuse", "albedo": 1}},
      "shapes": [{"type": "box", "min": [-1, -1, -1], "max": [1, 1, 1], "material": "white"}],
      "media": [)") +
         media + R"(],
      "render": {"integrator": ")" +
         integrator + R"(", "spp": )" + std::to_string(spp) + R"(, "seed": )" + std::to_string(seed) +
         R"(, "max_depth": 2000)" + extraRender + "}}";
}

const double kL0[3] = {2.0 / 3, 1.0 / 3, 0.5 / 3};  // scale * color / sigma_a

}  // namespace

// Path tracer: the pixels are independent estimates of L0, so their spread
// is the estimator's noise; 4 standard errors of the image mean.
TEST(EmissionBalance, KirchhoffFurnacePath) {
  const std::string dir = tempDir();
  writeBall(dir + "/ball.vdb", 0.35, 0.05);
  for (bool fill : {false, true}) {
    const RenderResult r = renderJson(furnace("path", 512, 0, fill), dir);
    const ImageStats s = imageStats(r.image);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(s.mean[c], kL0[c], 4 * s.stderr_[c]) << "fill " << fill << " channel " << c;
      EXPECT_LT(s.stderr_[c], 0.01 * kL0[c]) << "the test must resolve 4% errors";
    }
    std::printf("path furnace (fill %d): mean %.5f %.5f %.5f, expect %.5f %.5f %.5f, stderr %.5f\n", fill, s.mean[0],
                s.mean[1], s.mean[2], kL0[0], kL0[1], kL0[2], s.stderr_[0]);
  }
}

// Photon integrator: the pixels share the photon maps, so their spread
// understates the error; the noise is the spread of the image means over
// independent seeds (K = 6), and the tolerance 7 standard errors of their
// mean (Student's t with 5 degrees of freedom: two-sided p ~ 1e-3).
TEST(EmissionBalance, KirchhoffFurnacePhoton) {
  const std::string dir = tempDir();
  writeBall(dir + "/ball.vdb", 0.35, 0.05);
  for (bool fill : {false, true}) {
    const int K = 6;
    double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
    for (int k = 0; k < K; ++k) {
      const RenderResult r =
          renderJson(furnace("photon", 4, k + 1, fill, R"(, "photons": {"indirect": 40000, "volume": 40000})"), dir);
      const ImageStats s = imageStats(r.image);
      for (int c = 0; c < 3; ++c) sum[c] += s.mean[c], sum2[c] += s.mean[c] * s.mean[c];
    }
    for (int c = 0; c < 3; ++c) {
      const double mean = sum[c] / K, sd = std::sqrt(std::max(0.0, (sum2[c] - K * mean * mean) / (K - 1)));
      const double se = sd / std::sqrt(double(K));
      EXPECT_NEAR(mean, kL0[c], 7 * se) << "fill " << fill << " channel " << c;
      EXPECT_LT(se, 0.015 * kL0[c]) << "the test must resolve 10% errors";
      if (c == 0)
        std::printf("photon furnace (fill %d): mean %.5f expect %.5f, se over seeds %.5f\n", fill, mean, kL0[0], se);
    }
  }
}
