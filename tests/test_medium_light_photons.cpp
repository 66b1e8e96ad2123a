// Photon emission of the emissive media's volume light (world/medium_light.h,
// Light::emit) and of the lights together (Lights::emitPhoton), against
// known answers on the emissive box of tests/seed_scenes.h (colour
// emission, values varying over the voxels) under a quad light:
//   - the volume light's share of the photons is its power share, and the
//     mean flux per channel of its photons (over all emissions) is the
//     emitted power 4 pi integral eps dV by quadrature; the quad's is its
//     power;
//   - for a colour emission the sampler's pdf is proportional to eps, so
//     every volume photon carries the same flux, power / sel times
//     colour / max colour;
//   - positions are distributed as eps / integral eps over world-space
//     bins (chi-square, with a negative control), directions uniformly
//     over the sphere (chi-square);
//   - in the photon tracer, a scene lit by a quad light and an emitting
//     slab renders in `photon` as in `path`.
#include <gtest/gtest.h>

#include <cmath>

#include "chi2.h"
#include "core/rng.h"
#include "seed_scenes.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

std::unique_ptr<Scene> emitterWithQuadLight(const std::string& dir) {
  return emitterScene(
      dir,
      R"("lights": [{"type": "quad", "corner": [-0.5, 2.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 8}],)");
}

// Integral of eps over the box lo + [0, n) * h per cell of size h, by the
// midpoint rule on m^3 sub-cells per cell. With h = 0.1 (the voxel) and
// lo on a multiple of h / 2, every sub-cell of edge h / m (m = 8) lies in
// one cell of the trilinear interpolation (whether its kinks are at voxel
// centres or corners), where eps is multilinear and the rule is exact.
std::vector<RGB> binIntegrals(const Scene& scene, const Vec3& lo, double h, const int n[3], int m) {
  auto ctx = scene.media.makeContext();
  std::vector<RGB> out(size_t(n[0] * n[1] * n[2]), RGB(0.0));
  const double s = h / m, dv = s * s * s;
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        RGB sum(0.0);
        for (int a = 0; a < m; ++a)
          for (int b = 0; b < m; ++b)
            for (int c = 0; c < m; ++c)
              sum += scene.media.emission(
                  lo + Vec3((i + (a + 0.5) / m) * h, (j + (b + 0.5) / m) * h, (k + (c + 0.5) / m) * h), *ctx);
        out[size_t((i * n[1] + j) * n[2] + k)] = sum * dv;
      }
  return out;
}

// The bins: voxel-sized cells around the emitting voxels (index x 3..8,
// y -2..2, z -2..1 at h = 0.1), one voxel of margin on every side for the
// tents, cells centred on voxel centres.
const double kH = 0.1;
const Vec3 kLo(1.5 * kH, -3.5 * kH, -3.5 * kH);
const int kN[3] = {9, 7, 7};

int binOf(const Vec3& x) {
  const Vec3 q = (x - kLo) / kH;
  const int i = int(std::floor(q.x)), j = int(std::floor(q.y)), k = int(std::floor(q.z));
  if (i < 0 || j < 0 || k < 0 || i >= kN[0] || j >= kN[1] || k >= kN[2]) return -1;
  return (i * kN[1] + j) * kN[2] + k;
}

}  // namespace

TEST(MediumLightPhotons, EmittedFluxIsThePowerOfEachLight) {
  const std::string dir = tempDir();
  auto scene = emitterWithQuadLight(dir);
  const Lights& lights = *scene->lights;
  ASSERT_EQ(lights.volumeLightIndex(), 1);
  const std::vector<RGB> bins = binIntegrals(*scene, kLo, kH, kN, 8);
  RGB eps(0.0);
  for (const RGB& b : bins) eps += b;
  const RGB expectVolume = eps * (4 * kPi);
  const RGB expectQuad = lights.light(0).power(lights.sceneSphere());
  const double sel = lights.emissionProbability(1);
  ASSERT_GT(sel, 0.05);
  ASSERT_LT(sel, 0.95);
  const RGB colour(1, 0.5, 0.2);  // the box's emission colour
  auto ctx = scene->media.makeContext();
  RNG rng(11);
  const int n = 200000;
  RGB sumV(0.0), sumQ(0.0), sumQ2(0.0);
  int nV = 0;
  double maxDev = 0;
  for (int i = 0; i < n; ++i) {
    PhotonRay pr;
    const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform(), u4 = rng.uniform();
    ASSERT_TRUE(lights.emitPhoton(u0, u1, u2, u3, u4, rng, *ctx, &pr));
    if (pr.light == 1) {
      ++nV;
      sumV += pr.flux;
      // Colour emission: eps / pdf is the same everywhere.
      const RGB want = colour * (scene->media.emissionPower() / sel);
      for (int c = 0; c < 3; ++c) maxDev = std::max(maxDev, std::abs(pr.flux[c] / want[c] - 1));
      ASSERT_GT(scene->media.emission(pr.ray.o, *ctx).maxComponent(), 0.0) << "a photon from where nothing emits";
    } else {
      ASSERT_EQ(pr.light, 0);
      sumQ += pr.flux;
      sumQ2 += pr.flux * pr.flux;
    }
  }
  std::printf("max relative deviation of a volume photon flux from power / sel: %.3g\n", maxDev);
  EXPECT_LT(maxDev, 1e-5) << "the sampler's voxel weights are floats";
  // The volume light's share: binomial.
  EXPECT_NEAR(double(nV) / n, sel, 4 * std::sqrt(sel * (1 - sel) / n));
  for (int c = 0; c < 3; ++c) {
    // Flux per emission: (power / sel) * [chosen]; its standard error is the
    // binomial one times power / sel.
    const double se = expectVolume[c] / sel * std::sqrt(sel * (1 - sel) / n);
    EXPECT_NEAR(sumV[c] / n, expectVolume[c], 4 * se + 1e-9 * expectVolume[c]) << "volume, channel " << c;
    const double mq = sumQ[c] / n, seq = std::sqrt(std::max(0.0, sumQ2[c] / n - mq * mq) / n);
    EXPECT_NEAR(mq, expectQuad[c], 4 * seq + 1e-9 * expectQuad[c]) << "quad, channel " << c;
  }
  // The sampler's bound is the power of the brightest channel here (the
  // colour's maximum is 1), the same as the quadrature's.
  EXPECT_NEAR(scene->media.emissionPower() / expectVolume[0], 1.0, 1e-9);
}

// Positions of the volume light's photons over voxel-sized bins against
// n integral_bin eps / integral eps (one more bin for anything outside the
// bins, expected empty); directions over the sphere against the uniform
// pdf. Negative control: the position counts against expectations made 10%
// wrong on every other bin must fail.
TEST(MediumLightPhotons, PositionsFollowEpsAndDirectionsAreUniform) {
  const std::string dir = tempDir();
  auto scene = emitterWithQuadLight(dir);
  const Light& ml = scene->lights->light(size_t(scene->lights->volumeLightIndex()));
  ASSERT_TRUE(ml.canAim());  // towards specular shapes (the caustic pass)
  ASSERT_TRUE(ml.photonsScatteredOnly());
  const std::vector<RGB> bins = binIntegrals(*scene, kLo, kH, kN, 8);
  double total = 0;
  for (const RGB& b : bins) total += b[0];
  auto ctx = scene->media.makeContext();
  const int n = 200000;
  std::vector<double> counts(bins.size() + 1, 0.0), expect(bins.size() + 1, 0.0);
  for (size_t i = 0; i < bins.size(); ++i) expect[i] = n * bins[i][0] / total;
  RNG rng(23);
  for (int i = 0; i < n; ++i) {
    PhotonRay pr;
    const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
    ASSERT_TRUE(ml.emit(u0, u1, u2, u3, rng, *ctx, scene->lights->sceneSphere(), 1.0, &pr));
    const int b = binOf(pr.ray.o);
    counts[b < 0 ? bins.size() : size_t(b)] += 1;
  }
  EXPECT_EQ(counts[bins.size()], 0) << "photons outside the emitting voxels' tents";
  const Chi2Result r = chi2Test(counts, expect);
  std::printf("positions: chi-square p %.3g (dof %d)\n", r.pValue, r.dof);
  EXPECT_TRUE(r.passes(1e-3)) << "p " << r.pValue << " dof " << r.dof << " " << r.message;
  std::vector<double> wrong = expect;
  for (size_t i = 0; i < bins.size(); i += 2) wrong[i] *= 1.1;
  EXPECT_LT(chi2Test(counts, wrong).pValue, 1e-6) << "negative control";

  SphereTestOptions opt;
  opt.samples = 100000;
  opt.cosBins = 16;
  opt.phiBins = 16;
  RNG drng(5);
  const Chi2Result d = chi2TestSphere(
      [&](RNG&) {
        PhotonRay pr;
        const double u0 = drng.uniform(), u1 = drng.uniform(), u2 = drng.uniform(), u3 = drng.uniform();
        return ml.emit(u0, u1, u2, u3, drng, *ctx, scene->lights->sceneSphere(), 1.0, &pr) ? pr.ray.d : Vec3(0.0);
      },
      [](const Vec3&) { return kInv4Pi; }, opt);
  EXPECT_TRUE(d.passes(1e-3)) << "directions: p " << d.pValue << " " << d.message;
}

namespace {

// A floor under a 2 x 0.2 x 2 emitting slab, a scattering smoke box beside
// it, and (or not) a quad light above the smoke: the camera sees floor,
// smoke and slab. With both, the photon tracer splits its emissions between
// the quad and the slab's volume light by power, so a wrong flux for
// either (the selection not divided out, the volume light's photons stored
// as direct light) moves the photon image away from the path tracer's.
std::string slabSmokeQuadScene(const std::string& integrator, bool quad, int spp) {
  std::string json = R"({"camera": {"position": [0, 0.5, 2.5], "look_at": [0, 0, 0], "fov": 40, "resolution": [16, 12]},
    "materials": {"floor": {"type": "diffuse", "albedo": 0.8}},
    "shapes": [{"type": "quad", "corner": [-5, 0, 5], "u": [10, 0, 0], "v": [0, 0, -10], "material": "floor"}],)";
  if (quad)
    json +=
        R"("lights": [{"type": "quad", "corner": [0.9, 2.5, -0.6], "u": [1.2, 0, 0], "v": [0, 0, 1.2], "radiance": 4}],)";
  json += R"("media": [{"type": "vdb", "file": "slab.vdb", "sigma_a": 0, "sigma_s": 0,
                 "emission": {"grid": "density", "scale": 3, "color": [1, 0.5, 0.25]}},
                {"type": "vdb", "file": "smoke.vdb", "sigma_a": 0.5, "sigma_s": 4}],
    "render": {"integrator": ")" +
          integrator + R"(", "spp": )" + std::to_string(spp) +
          R"(, "max_depth": 4, "march": {"mode": "fixed", "step": 0.01}}})";
  return json;
}

}  // namespace

// Measured: without the quad the path image mean is 0.1164, with it 0.1794
// (the slab 65%, the quad 35%); photon 0.1788 (-0.3%). Without the volume
// light's 1 / sel (its share is ~0.6) the photon mean is 0.139 (-22%),
// with its photons stored as direct light (not photonsScatteredOnly) 0.076.
TEST(MediumLightPhotons, QuadAndEmittingSlabPhotonMatchesPath) {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(40, 4, 40, 1.0, 0.05, openvdb::Vec3d(-0.975, 1.0, -0.975))});
  writeGrids(dir + "/smoke.vdb", {makeBoxGrid(12, 16, 12, 1.0, 0.05, openvdb::Vec3d(1.2, 0.1, -0.3))});
  const ImageStats p = imageStats(renderJson(slabSmokeQuadScene("path", true, 256), dir).image);
  const ImageStats q = imageStats(renderJson(slabSmokeQuadScene("photon", true, 4), dir).image);
  for (int c = 0; c < 3; ++c)
    // Fixed, as EmissionPhotons.SlabAndSmokePhotonMatchesPath: the images'
    // stderr is mostly the variation over pixels, not noise.
    EXPECT_NEAR(q.mean[c] / p.mean[c], 1.0, 0.04) << "channel " << c;
  std::printf("slab + smoke + quad: path mean %.5f (stderr %.5f), photon mean %.5f\n", p.mean[0], p.stderr_[0],
              q.mean[0]);
}
