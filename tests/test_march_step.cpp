// The marcher's step model (integrators/march_step.h): the point drawn from
// the step's transmittance gives the step's integral for any source, and a
// dense homogeneous cube seen and lit face-on reads the closed form of its
// single scattering.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "integrators/march_step.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

// E_u[S(s) weight] over n stratified u, against a fine midpoint quadrature of
// int_0^h S(s) e^{-tau(s)} ds (channel 0).
void expectUnbiased(const MarchStep& st, const std::function<double(double)>& S, const char* what) {
  const int n = 200000;
  double est = 0;
  for (int i = 0; i < n; ++i) {
    RGB w;
    const double s = st.sample((i + 0.5) / n, &w);
    ASSERT_GE(s, 0.0);
    ASSERT_LE(s, st.h);
    est += S(s) * w[0] / n;
  }
  double ref = 0;
  const int m = 400000;
  for (int i = 0; i < m; ++i) {
    const double s = (i + 0.5) / m * st.h;
    ref += S(s) * std::exp(-st.tau(s)[0]) * st.h / m;
  }
  EXPECT_NEAR(est, ref, 1e-3 * std::abs(ref)) << what;
}

}  // namespace

TEST(MarchStep, TransmittanceOfThePiecewiseLinearModel) {
  MarchStep st{RGB(2.0), RGB(4.0), RGB(10.0), 0.5};
  // tau(h) = (s0 + 2 sm + s1) h / 4
  EXPECT_NEAR(st.transmittance()[0], std::exp(-(2 + 8 + 10) * 0.5 / 4), 1e-12);
  EXPECT_NEAR(st.tau(0.25)[1], (2 + 4) * 0.25 / 2, 1e-12);
}

TEST(MarchStep, PointDrawnFromTheTransmittanceIsUnbiased) {
  const auto quad = [](double s) { return 1 + 40 * s * s; };
  const auto steep = [](double s) { return std::exp(-30 * s); };  // a lit layer
  for (double sigma : {1e-9, 0.02, 1.0, 25.0, 200.0}) {
    const MarchStep st{RGB(sigma), RGB(sigma), RGB(sigma), 0.25};
    expectUnbiased(st, quad, "homogeneous, quadratic source");
    expectUnbiased(st, steep, "homogeneous, steep source");
  }
  // sigma rising from 0 (a ray entering a medium), falling to 0, and with a kink.
  expectUnbiased(MarchStep{RGB(0.0), RGB(50.0), RGB(100.0), 0.25}, quad, "rising");
  expectUnbiased(MarchStep{RGB(100.0), RGB(50.0), RGB(0.0), 0.25}, steep, "falling");
  expectUnbiased(MarchStep{RGB(0.0), RGB(80.0), RGB(10.0), 0.25}, quad, "kink");
  // Chromatic: each channel's own integral from the mean's draw.
  const MarchStep chroma{RGB(10.0, 30.0, 60.0), RGB(10.0, 30.0, 60.0), RGB(10.0, 30.0, 60.0), 0.2};
  const int n = 200000;
  RGB est(0.0);
  for (int i = 0; i < n; ++i) {
    RGB w;
    chroma.sample((i + 0.5) / n, &w);
    est += w / double(n);
  }
  for (int c = 0; c < 3; ++c) {
    const double sg = chroma.s0[c], ref = -std::expm1(-sg * chroma.h) / sg;
    EXPECT_NEAR(est[c], ref, 2e-3 * ref) << "channel " << c;
  }
}

// A cube of sigma_s 99, sigma_a 1 (optical depth 100 across), lit and seen
// along the face normal: single scattering leaves the face with
// L = albedo E p / 2 = 0.99 * 3 / (8 pi) (isotropic phase, mu = mu0 = 1),
// whatever the density. The old marcher read 0.0086 (its jittered start
// skipped the lit layer), then 0.0305 with the point drawn in the step but
// the start still skipped.
TEST(MarchStep, DenseCubeSingleScatteringMatchesTheClosedForm) {
  const std::string scene =
      "{\"camera\": {\"position\": [0, 0, 3], \"look_at\": [0, 0, 0], \"fov\": 8, \"resolution\": [8, 8]},"
      " \"lights\": [{\"type\": \"directional\", \"direction\": [0, 0, -1], \"irradiance\": 3}], \"shapes\": [],"
      " \"media\": [{\"type\": \"homogeneous\", \"min\": [-0.5, -0.5, -0.5], \"max\": [0.5, 0.5, 0.5],"
      " \"sigma_s\": 99, \"sigma_a\": 1}],"
      " \"render\": {\"integrator\": \"photon\", \"spp\": 16, \"max_depth\": 1, \"photons\": {\"volume\": 2000}}}";
  const RenderResult r = renderJson(scene, ".", 2);
  double sum = 0;
  int n = 0;
  for (int y = 2; y < 6; ++y)
    for (int x = 2; x < 6; ++x, ++n) sum += r.image.rgb[size_t(y * 8 + x) * 3 + 1];
  const double want = 0.99 * 3 / (8 * kPi);
  EXPECT_NEAR(sum / n, want, 0.02 * want);
}

// A VDB slab whose voxels are one mean free path each (sigma_t 10, voxels of
// 0.1, 4 voxels thick), seen and lit face-on: the trilinear ramp at its
// front face lies inside the default first step (4 voxels), and the step's
// sigma_t model missed it, so the point drawn from the model stood too deep
// in the light and single scattering read +22% (0.1309 against 0.1074).
// With sigma_s / sigma_t constant the closed form holds whatever the ramps:
// albedo E / (4 pi) (1 - e^{-2 tau}) / 2, tau = 4.
TEST(MarchStep, VoxelSlabFaceSingleScatteringMatchesTheClosedForm) {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(16, 16, 4, 1.0, 0.1, openvdb::Vec3d(-0.8, -0.8, -0.2))});
  const std::string scene =
      R"({"camera": {"position": [0, 0, 20], "look_at": [0, 0, 0], "fov": 2, "resolution": [8, 8]},
          "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": 3}],
          "media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 1, "sigma_s": 9}],
          "render": {"integrator": "photon", "spp": 16, "max_depth": 1}})";
  const RenderResult r = renderJson(scene, dir, 2);
  double sum = 0;
  for (float v : r.image.rgb) sum += v;
  const double mean = sum / double(r.image.rgb.size());
  const double want = 0.9 * 3 / (4 * kPi) * (1 - std::exp(-8.0)) / 2;
  EXPECT_NEAR(mean, want, 0.01 * want);
}
