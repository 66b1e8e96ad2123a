// Photon mapping: emitted power, resampling, the volume radiance estimate
// against a closed form, the adaptive marcher, and convergence of the photon
// integrator to the path-traced reference.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>

#include "integrators/photon.h"
#include "lights/lights.h"
#include "photons/irradiance_cache.h"
#include "photons/radiance_cache.h"
#include "seed_scenes.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

std::unique_ptr<Scene> sceneFromJson(const std::string& json, const std::string& dir) {
  return buildScene(parseSceneText(json, "test.json", dir));
}

}  // namespace

// The mean flux of emitted photons equals the total power of the lights.
TEST(PhotonEmission, EmittedPowerEqualsLightPower) {
  std::vector<LightDesc> lights(4);
  lights[0].type = LightDesc::Type::Point;
  lights[0].position = Vec3(0, 1, 0);
  lights[0].intensity = RGB(2, 3, 4);
  lights[1].type = LightDesc::Type::Quad;
  lights[1].corner = Vec3(-1, 2, -1);
  lights[1].u = Vec3(2, 0, 0);
  lights[1].v = Vec3(0, 0, 1);
  lights[1].radiance = RGB(5);
  lights[2].type = LightDesc::Type::Directional;
  lights[2].direction = normalize(Vec3(1, -1, 0));
  lights[2].irradiance = RGB(1.5);
  lights[3].type = LightDesc::Type::Environment;
  lights[3].radiance = RGB(0.2, 0.1, 0.05);
  BBox b;
  b.expand(Vec3(-2, -2, -2));
  b.expand(Vec3(2, 2, 2));
  const Lights L(lights, b);
  MediaSystem noMedia;  // the lights here read no media
  auto mctx = noMedia.makeContext();
  const double R = L.sceneRadius();
  const RGB expect = RGB(2, 3, 4) * (4 * kPi) + RGB(5) * (kPi * 2) + RGB(1.5) * (kPi * R * R) +
                     RGB(0.2, 0.1, 0.05) * (4 * kPi * kPi * R * R);
  RNG rng(1);
  const int n = 400000;
  RGB sum(0.0);
  int quadFront = 0, quadTotal = 0;
  for (int i = 0; i < n; ++i) {
    PhotonRay pr;
    ASSERT_TRUE(
        L.emitPhoton(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng, *mctx, &pr));
    sum += pr.flux;
    if (L.desc(pr.light).type == LightDesc::Type::Quad) {
      ++quadTotal;
      quadFront += dot(pr.ray.d, cross(lights[1].u, lights[1].v)) > 0;
    }
  }
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c] / n / expect[c], 1.0, 0.01) << "channel " << c;
  EXPECT_NEAR(L.totalPower().r / expect.r, 1.0, 1e-12);
  EXPECT_GT(quadTotal, 1000);
  EXPECT_EQ(quadFront, quadTotal);  // quad lights emit from their front only
}

// Resampling removes dim photons but keeps the total power in expectation.
TEST(PhotonResample, KeepsPowerInExpectation) {
  RNG rng(2);
  std::vector<Photon> ph(200000);
  double before = 0;
  for (auto& p : ph) {
    const float v = float(rng.uniform() * rng.uniform() * 2);
    for (int c = 0; c < 3; ++c) {
      p.p[c] = 0;
      p.power[c] = v * (1 + 0.1f * c);
      p.dir[c] = 0;
    }
    before += p.flux().luminance();
  }
  std::vector<Photon> copy = ph;
  const size_t removed = resamplePhotons(copy, 9);
  double after = 0;
  for (const auto& p : copy) after += p.flux().luminance();
  EXPECT_GT(removed, ph.size() / 5);
  EXPECT_NEAR(after / before, 1.0, 0.01);
}

// Infinite homogeneous medium, isotropic point light of power Phi, single
// scattering only (max_depth 1): photons stored at first collisions have
// density sigma_s * phi_0(r), phi_0 = Phi e^{-sigma_t r} / (4 pi r^2), so the
// volume estimate must approach sigma_s Phi e^{-sigma_t r} / (16 pi^2 r^2).
TEST(PhotonVolumeEstimate, ConvergesToClosedFormInInfiniteMedium) {
  const std::string dir = tempDir();
  const double I = 10, sigmaS = 0.4, sigmaT = 0.5;  // sigma_a = 0.1
  auto json = [&](int64_t n) {
    return std::string(
               "{\"camera\": {\"position\": [0, 0, 5], \"look_at\": [0, 0, 0], \"resolution\": [4, 4]},"
               "\"lights\": [{\"type\": \"point\", \"position\": [0, 0, 0], \"intensity\": 10}],"
               "\"media\": [{\"type\": \"homogeneous\", \"sigma_a\": 0.1, \"sigma_s\": 0.4}],"
               "\"render\": {\"integrator\": \"photon\", \"max_depth\": 1, \"volume_direct\": \"photons\","
               "\"photons\": {\"volume\": ") +
           std::to_string(n) + "}, \"gather\": {\"k\": 200, \"max_radius\": 0.5}}}";
  };
  const double Phi = 4 * kPi * I;
  const double radii[] = {0.5, 1.0, 2.0};
  double err[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    auto scene = sceneFromJson(json(run == 0 ? 20000 : 80000), dir);
    PhotonIntegrator pi(*scene);
    pi.preprocess(2, false);
    ThreadState ts;
    ts.media = scene->media.makeContext();
    RNG rng(3);
    double e2 = 0;
    int n = 0;
    for (double r : radii) {
      for (int q = 0; q < 40; ++q) {  // average over directions on the sphere of radius r
        const Vec3 x = sampleUniformSphere(rng.uniform(), rng.uniform()) * r;
        const RGB est = pi.volumeEstimate(kVolume, x, Vec3(0, 0, 1), PhaseFunction::isotropic(), RGB(sigmaS), ts);
        const double expect = sigmaS * Phi * std::exp(-sigmaT * r) / (16 * kPi * kPi * r * r);
        e2 += sqr(est.r / expect - 1);
        ++n;
      }
    }
    err[run] = std::sqrt(e2 / n);
  }
  EXPECT_LT(err[1], 0.25) << "relative RMS error at 80k photons";
  EXPECT_LT(err[1], err[0] * 0.8) << "error must fall with 4x photons: " << err[0] << " -> " << err[1];
}

// The photon integrator approaches the path-traced reference as photons grow,
// on a small cloud-and-floor scene; all options give finite images.
TEST(PhotonIntegrator, ApproachesPathReferenceAndOptionsRun) {
  const std::string dir = tempDir();
  writeGrids(dir + "/ball.vdb", {[] {
               initVdb();
               auto g = openvdb::FloatGrid::create(0.0f);
               auto acc = g->getAccessor();
               for (int x = -10; x <= 10; ++x)
                 for (int y = -10; y <= 10; ++y)
                   for (int z = -10; z <= 10; ++z) {
                     const double r = std::sqrt(double(x * x + y * y + z * z)) / 10;
                     if (r < 1) acc.setValue(openvdb::Coord(x, y, z), float(1 - r * r));
                   }
               g->setTransform(openvdb::math::Transform::createLinearTransform(0.05));
               g->setName("density");
               return g;
             }()});
  auto json = [&](const std::string& render) {
    return std::string(
               "{\"camera\": {\"position\": [0, 0.3, 2.2], \"look_at\": [0, 0, 0], \"fov\": 40, \"resolution\": [24, "
               "18]},"
               "\"lights\": [{\"type\": \"point\", \"position\": [1, 1.5, 1], \"intensity\": 3}],"
               "\"shapes\": [{\"type\": \"quad\", \"corner\": [-3, -0.6, 3], \"u\": [6, 0, 0], \"v\": [0, 0, -6]}],"
               "\"media\": [{\"type\": \"vdb\", \"file\": \"ball.vdb\", \"sigma_s\": 8, \"sigma_a\": 1}],"
               "\"render\": {") +
           render + "}}";
  };
  // All in-scattering from photons, so the photon maps' error is what is measured.
  const RenderResult ref = renderJson(json("\"integrator\": \"path\", \"spp\": 1024"), dir);
  const RenderResult lo = renderJson(json("\"integrator\": \"photon\", \"spp\": 16, \"volume_direct\": \"photons\", "
                                          "\"photons\": {\"volume\": 2500, \"indirect\": 2500}"),
                                     dir);
  const RenderResult hi = renderJson(json("\"integrator\": \"photon\", \"spp\": 16, \"volume_direct\": \"photons\", "
                                          "\"photons\": {\"volume\": 80000, \"indirect\": 80000}"),
                                     dir);
  const double eLo = rmse(lo.image, ref.image), eHi = rmse(hi.image, ref.image);
  EXPECT_LT(eHi, eLo * 0.85) << "photon error must fall with 32x photons: " << eLo << " -> " << eHi;
  const ImageStats sr = imageStats(ref.image), sh = imageStats(hi.image);
  EXPECT_NEAR(sh.mean[0] / sr.mean[0], 1.0, 0.1) << "photon image mean vs path reference";

  for (const char* opt :
       {"\"final_gather\": {\"rays\": 4}", "\"resample\": true", "\"march\": {\"mode\": \"fixed\", \"step\": 0.05}",
        "\"volume_direct\": \"photons\"", "\"photons\": {\"volume\": 10, \"indirect\": 10}",
        "\"gather\": {\"k\": 1, \"max_radius\": 0.01}"}) {
    std::string render = std::string("\"integrator\": \"photon\", \"spp\": 2, ") + opt;
    if (std::string(opt).find("photons") == std::string::npos)
      render += ", \"photons\": {\"volume\": 4000, \"indirect\": 4000, \"direct\": 2000}";
    const RenderResult r = renderJson(json(render), dir);
    for (float v : r.image.rgb) ASSERT_TRUE(std::isfinite(v)) << opt;
    EXPECT_EQ(r.stats.integer("nan_samples"), 0u) << opt;
  }
}

// The adaptive marcher spends fewer steps than a fixed step of the same
// smallest size, at a comparable error; on a pathological grid it never
// exceeds the bound length / min_step (+ one per segment).
TEST(RayMarcher, AdaptiveSavesStepsAndStaysBounded) {
  const std::string dir = tempDir();
  initVdb();
  // A smooth slab with one sharp feature, and a noise grid.
  auto smooth = openvdb::FloatGrid::create(0.0f);
  auto noisy = openvdb::FloatGrid::create(0.0f);
  RNG rng(4);
  {
    auto a = smooth->getAccessor();
    auto b = noisy->getAccessor();
    for (int x = 0; x < 64; ++x)
      for (int y = -8; y < 8; ++y)
        for (int z = -8; z < 8; ++z) {
          a.setValue(openvdb::Coord(x, y, z), float(x > 40 && x < 44 ? 4.0 : 0.5 + 0.3 * std::sin(x * 0.1)));
          b.setValue(openvdb::Coord(x, y, z), float(rng.uniform() * 2));
        }
  }
  for (auto g : {smooth, noisy}) g->setTransform(openvdb::math::Transform::createLinearTransform(0.05));
  smooth->setName("density");
  noisy->setName("density");
  writeGrids(dir + "/smooth.vdb", {smooth});
  writeGrids(dir + "/noisy.vdb", {noisy});
  auto json = [&](const char* file, const std::string& march) {
    return std::string(
               "{\"camera\": {\"position\": [-1, 0, 0], \"look_at\": [1, 0, 0], \"fov\": 2, \"resolution\": [4, 4]},"
               "\"lights\": [{\"type\": \"directional\", \"direction\": [0, -1, 0], \"irradiance\": 2}],"
               "\"media\": [{\"type\": \"vdb\", \"file\": \"") +
           file +
           "\", \"sigma_s\": 2, \"sigma_a\": 0.2}],"
           "\"render\": {\"integrator\": \"photon\", \"spp\": 16, \"max_depth\": 4, \"photons\": {\"volume\": 20000},"
           "\"march\": " +
           march + "}}";
  };
  const RenderResult fine = renderJson(json("smooth.vdb", "{\"mode\": \"fixed\", \"step\": 0.005}"), dir);
  const RenderResult fixed = renderJson(json("smooth.vdb", "{\"mode\": \"fixed\", \"step\": 0.0125}"), dir);
  const RenderResult adapt = renderJson(
      json("smooth.vdb",
           "{\"mode\": \"adaptive\", \"step\": 0.05, \"min_step\": 0.0125, \"max_step\": 0.2, \"tolerance\": 0.1}"),
      dir);
  EXPECT_LT(adapt.stats.at("march_steps").sum, fixed.stats.at("march_steps").sum * 0.8);
  const double eFixed = rmse(fixed.image, fine.image), eAdapt = rmse(adapt.image, fine.image);
  const double scale = imageStats(fine.image).mean[0];
  EXPECT_LT(eAdapt, std::max(2.0 * eFixed, 0.05 * scale)) << eFixed << " vs " << eAdapt;

  const RenderResult patho = renderJson(
      json("noisy.vdb",
           "{\"mode\": \"adaptive\", \"step\": 0.05, \"min_step\": 0.01, \"max_step\": 0.4, \"tolerance\": 0.0001}"),
      dir);
  // The grid spans 3.2 + 2 voxels of ramp along the ray: at most 330 steps at min_step, plus segment ends.
  const uint64_t bound = uint64_t((64 + 2) * 0.05 / 0.01) + 20;
  EXPECT_LE(patho.stats.at("march_steps").max, bound);
  for (float v : patho.image.rgb) ASSERT_TRUE(std::isfinite(v));
}

// Caustic photons are shot at specular shapes and their flux divided by that
// pdf: a mirror throwing a quad light onto the floor must give the same
// caustic as the path tracer (which finds it by BSDF sampling).
TEST(PhotonCaustics, TargetedCausticMatchesPathTracer) {
  const std::string dir = tempDir();
  const std::string base =
      "{\"camera\": {\"position\": [0, 3, 3], \"look_at\": [0, 0, 0], \"fov\": 50, \"resolution\": [24, 24]},"
      "\"lights\": [{\"type\": \"quad\", \"corner\": [1.4, 1.2, -0.2], \"u\": [0, 0, 0.4], \"v\": [0, 0.4, 0], "
      "\"radiance\": 60}],"
      "\"materials\": {\"m\": {\"type\": \"mirror\"}, \"floor\": {\"type\": \"diffuse\", \"albedo\": 0.8}},"
      "\"shapes\": [{\"type\": \"quad\", \"corner\": [-3, 0, 3], \"u\": [6, 0, 0], \"v\": [0, 0, -6], \"material\": "
      "\"floor\"},"
      "             {\"type\": \"quad\", \"corner\": [-0.6, 0.4, -0.5], \"u\": [0, 0, 1], \"v\": [0.5, 0.8, 0], "
      "\"material\": \"m\"}],"
      "\"render\": {";
  const RenderResult ref = renderJson(base + "\"integrator\": \"path\", \"spp\": 4096}}", dir);
  const RenderResult ph = renderJson(base +
                                         "\"integrator\": \"photon\", \"spp\": 32,"
                                         " \"photons\": {\"caustic\": 100000, \"indirect\": 50000}}}",
                                     dir);
  const RenderResult none = renderJson(base +
                                           "\"integrator\": \"photon\", \"spp\": 32,"
                                           " \"photons\": {\"caustic\": 0, \"indirect\": 50000}}}",
                                       dir);
  // Mean over lit floor pixels only: the light itself (radiance 60) is in
  // view, and its anti-aliased edge would dominate any image mean.
  auto floorMean = [&](const Image& img) {
    const Image& R = ref.image;
    double sum = 0;
    int n = 0;
    for (int y = 0; y < R.height; ++y)
      for (int x = 0; x < R.width; ++x) {
        bool nearLight = false;  // any pixel in the 3x3 neighbourhood shows the light
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = std::min(R.width - 1, std::max(0, x + dx)), yy = std::min(R.height - 1, std::max(0, y + dy));
            nearLight |= R.pixel(xx, yy)[0] > 1;
          }
        if (!nearLight) {
          sum += img.pixel(x, y)[0];
          ++n;
        }
      }
    return sum / n;
  };
  const double a = floorMean(ref.image), b = floorMean(ph.image), c = floorMean(none.image);
  EXPECT_NEAR(b / a, 1.0, 0.03) << a << " vs " << b;
  // Resolving power: without the caustic map the floor is clearly darker.
  EXPECT_LT(c, a - 0.5 * (b - c)) << "path " << a << ", photon " << b << ", photon without caustics " << c;
  EXPECT_GT(b - c, 0.02 * a);
}

// A tiny camera and one light of each type, for the emission-power tests.
constexpr const char* kAllLightTypes =
    "{\"camera\": {\"position\": [0, 3, 3], \"look_at\": [0, 0, 0], \"resolution\": [8, 8]},"
    "\"lights\": [{\"type\": \"point\", \"position\": [0.5, 2, 0], \"intensity\": 5},"
    "  {\"type\": \"quad\", \"corner\": [-1, 2.5, -1], \"u\": [0.5, 0, 0], \"v\": [0, 0, 0.5], \"radiance\": 10},"
    "  {\"type\": \"directional\", \"direction\": [0.2, -1, 0.1], \"irradiance\": 1},"
    "  {\"type\": \"environment\", \"radiance\": 0.1}],";

namespace {

// Each map's total flux, emission count and photon count, traced with
// caustic photons found by chance ([0], at most `untargetedCap` emissions)
// and shot at the specular shapes ([1]).
struct CausticTotals {
  std::array<double, kNumMaps> flux[2]{};
  std::array<int64_t, kNumMaps> emitted[2]{};
  std::array<size_t, kNumMaps> stored[2]{};
};
CausticTotals causticTotals(const Scene& scene, PhotonTraceSettings s, int64_t untargetedCap) {
  CausticTotals t;
  for (int targeted = 0; targeted < 2; ++targeted) {
    s.targetCaustics = targeted == 1;
    s.maxEmitted = targeted ? 0 : untargetedCap;
    const PhotonTraceResult r = tracePhotons(scene, s, 2);
    for (int k = 0; k < kNumMaps; ++k) {
      for (const Photon& p : r.photons[k]) t.flux[targeted][k] += p.flux().average();
      t.emitted[targeted][k] = r.emitted[k];
      t.stored[targeted][k] = r.photons[k].size();
    }
  }
  return t;
}

}  // namespace

// The caustic map's total flux is the same whether caustic photons are shot
// at the specular shapes or found by chance (point, quad, directional and
// environment lights; a glass sphere and a mirror box).
TEST(PhotonCaustics, TargetingKeepsCausticPower) {
  const std::string dir = tempDir();
  const std::string json =
      std::string(kAllLightTypes) +
      "\"materials\": {\"g\": {\"type\": \"glass\"}, \"m\": {\"type\": \"mirror\"}},"
      "\"shapes\": [{\"type\": \"quad\", \"corner\": [-3, 0, 3], \"u\": [6, 0, 0], \"v\": [0, 0, -6]},"
      "  {\"type\": \"sphere\", \"center\": [0, 0.6, 0], \"radius\": 0.4, \"material\": \"g\"},"
      "  {\"type\": \"box\", \"min\": [0.8, 0, -0.3], \"max\": [1.2, 0.5, 0.3], \"material\": \"m\"}],"
      "\"render\": {\"integrator\": \"photon\"}}";
  auto scene = buildScene(parseSceneText(json, "test.json", dir));
  PhotonTraceSettings s;
  s.budget[kCaustic] = 200000;
  s.maxDepth = 8;
  const CausticTotals t = causticTotals(*scene, s, 4000000);
  const double untargeted = t.flux[0][kCaustic], targeted = t.flux[1][kCaustic];
  EXPECT_NEAR(targeted / untargeted, 1.0, 0.03) << "untargeted " << untargeted << ", targeted " << targeted;
  EXPECT_LT(t.emitted[1][kCaustic] * 4, t.emitted[0][kCaustic]) << "targeting must need far fewer emissions";
}

// With an emissive medium above a glass sphere over a fog box, with final
// gathering (a direct map): the fire's light through the glass into the fog
// (L S+ V) reaches the volume caustic map, which the caustic pass owns, so
// the caustic pass aims the volume light too (Lights::Aimed::kAllLights);
// its light through the glass onto surfaces (L S+ D) goes to the direct map,
// never to the caustic map (the gather rays see it through the glass).
// Before, the caustic pass left the fire out whenever another light aimed,
// and the volume caustic map lost the fire's share.
TEST(PhotonCaustics, TargetingKeepsTheVolumeCausticPowerOfEmissiveMedia) {
  for (const bool withQuad : {false, true}) {
    const std::string dir = tempDir();
    test::emitterScene(dir);  // writes e.vdb: the emitting box, x in [0.3, 0.9]
    const std::string json =
        std::string(R"({"camera": {"position": [0, 0, 5], "look_at": [0, 0, 0]},)") +
        (withQuad
             ? R"("lights": [{"type": "quad", "corner": [0.1, 1.5, -0.5], "u": [1, 0, 0], "v": [0, 0, 1], "radiance": 0.5}],)"
             : "") +
        R"("materials": {"g": {"type": "glass"}, "d": {"type": "diffuse", "albedo": 0.5}},
           "shapes": [{"type": "sphere", "center": [0.6, -0.6, 0], "radius": 0.25, "material": "g"},
                      {"type": "quad", "corner": [-3, -1.5, 3], "u": [6, 0, 0], "v": [0, 0, -6], "material": "d"}],
           "media": [{"type": "vdb", "file": "e.vdb", "sigma_a": 2, "sigma_s": 0.2,
                      "emission": {"grid": "density", "color": [1, 0.5, 0.2]}},
                     {"type": "homogeneous", "min": [0.1, -1.4, -0.5], "max": [1.1, -0.9, 0.5],
                      "sigma_a": 0.2, "sigma_s": 1.5}]})";
    auto scene = buildScene(parseSceneText(json, "test.json", dir));
    ASSERT_FALSE(scene->specularShapeBounds().empty());
    PhotonTraceSettings s;
    s.budget[kVolumeCaustic] = 50000;
    s.budget[kCaustic] = 20000;
    s.budget[kDirect] = 1000;
    s.maxDepth = 8;
    const CausticTotals t = causticTotals(*scene, s, 8000000);
    const double vc[2] = {t.flux[0][kVolumeCaustic], t.flux[1][kVolumeCaustic]};
    const int64_t emitted[2] = {t.emitted[0][kVolumeCaustic], t.emitted[1][kVolumeCaustic]};
    const double fireCaustic = withQuad ? 0.0 : double(t.stored[0][kCaustic] + t.stored[1][kCaustic]);
    const char* what = withQuad ? "fire and quad" : "fire alone";
    EXPECT_GT(vc[0], 0) << what;
    EXPECT_NEAR(vc[1] / vc[0], 1.0, 0.04) << what << ": untargeted " << vc[0] << ", targeted " << vc[1];
    EXPECT_LT(emitted[1] * 4, emitted[0]) << what << ": targeting must need far fewer emissions";
    EXPECT_EQ(fireCaustic, 0) << "the fire's surface caustics belong in the direct map";
    std::printf("%s: volume caustic flux targeted / untargeted %.4f, emissions %lld / %lld\n", what, vc[1] / vc[0],
                (long long)emitted[1], (long long)emitted[0]);
  }
}

// Aiming a pass at the media's bounding spheres splits emission into two
// strata; the maps' total flux is the same as with untargeted tracing, for
// every light type, in the volume map and in the surface map that both
// passes feed.
TEST(PhotonMediaPass, TargetingKeepsPower) {
  const std::string dir = tempDir();
  const std::string json = std::string(kAllLightTypes) +
                           "\"materials\": {\"d\": {\"type\": \"diffuse\", \"albedo\": 0.7}},"
                           "\"shapes\": [{\"type\": \"quad\", \"corner\": [-3, 0, 3], \"u\": [6, 0, 0], \"v\": [0, 0, "
                           "-6], \"material\": \"d\"}],"
                           "\"media\": [{\"type\": \"homogeneous\", \"min\": [-0.4, 0.3, -0.4], \"max\": [0.4, 1.0, "
                           "0.3], \"sigma_s\": 3, \"sigma_a\": 0.5}],"
                           "\"render\": {\"integrator\": \"photon\"}}";
  auto scene = buildScene(parseSceneText(json, "test.json", dir));
  PhotonTraceSettings s;
  s.budget[kVolume] = 200000;
  s.budget[kIndirect] = 200000;
  s.maxDepth = 16;
  double vol[2], ind[2];
  int64_t emitted[2];
  for (int targeted = 0; targeted < 2; ++targeted) {
    s.targetMedia = targeted == 1;
    s.maxEmitted = targeted ? 0 : 6000000;
    const PhotonTraceResult r = tracePhotons(*scene, s, 2);
    double v = 0, i = 0;
    for (const Photon& p : r.photons[kVolume]) v += p.flux().average();
    for (const Photon& p : r.photons[kIndirect]) i += p.flux().average();
    vol[targeted] = v;
    ind[targeted] = i;
    emitted[targeted] = r.emitted[kVolume];
    if (targeted) {
      EXPECT_GT(r.mediaEmitted, 0);
      EXPECT_GT(r.mainEmitted, 0);
    }
  }
  EXPECT_NEAR(vol[1] / vol[0], 1.0, 0.02) << "untargeted " << vol[0] << ", targeted " << vol[1];
  EXPECT_NEAR(ind[1] / ind[0], 1.0, 0.02) << "untargeted " << ind[0] << ", targeted " << ind[1];
  EXPECT_LT(emitted[1] * 2, emitted[0]) << "targeting must need fewer emissions for the volume map";
}

// The radiance cache at its own lattice points is the k-NN estimate (bands
// 0 and 1 of the photon directions, weighted by 3 g for the linear band);
// between them it interpolates; where a kernel is finer than the lattice it
// declines and the caller gathers exactly.
TEST(RadianceCache, LatticePointsEqualTheEstimateAndFineKernelsDecline) {
  RNG rng(11);
  std::vector<Photon> photons;
  for (int i = 0; i < 60000; ++i) {
    Photon p;
    const Vec3 x(rng.uniform() * 4 - 2, rng.uniform() * 4 - 2, rng.uniform() * 4 - 2);
    const Vec3 d = normalize(Vec3(0.3, 0.2, 1) + sampleUniformSphere(rng.uniform(), rng.uniform()) * 0.8);
    for (int a = 0; a < 3; ++a) p.p[a] = float(x[a]), p.dir[a] = float(d[a]);
    p.power[0] = float(0.5 + rng.uniform()), p.power[1] = 1, p.power[2] = float(rng.uniform());
    photons.push_back(p);
  }
  for (int i = 0; i < 3000; ++i) {  // a dense knot at (1, 1, 1)
    Photon p = photons[size_t(i)];
    for (int a = 0; a < 3; ++a) p.p[a] = float(1 + 0.01 * (rng.uniform() - 0.5));
    photons.push_back(p);
  }
  PhotonMap map;
  map.build(photons, 0.3);
  const int k = 50;
  const double maxR = 0.6;
  const double h = VolumeRadianceCache::suggestSpacing(map, k, maxR);
  EXPECT_GT(h, 0.1);
  EXPECT_LT(h, 0.6);
  VolumeRadianceCache cache;
  cache.build(map, k, maxR, h, nullptr);
  ASSERT_FALSE(cache.empty());
  const Vec3 wo = normalize(Vec3(-0.2, 0.5, 0.7));
  Neighbors nb;
  for (int q = 0; q < 200; ++q) {
    const Vec3 x(std::round((rng.uniform() * 3 - 1.5) / h) * h, std::round((rng.uniform() * 3 - 1.5) / h) * h,
                 std::round((rng.uniform() * 3 - 1.5) / h) * h);
    if (length(x - Vec3(1, 1, 1)) < 1.5 * h) continue;
    map.knn(x, k, maxR, &nb);
    ASSERT_EQ(int(nb.size()), k);
    const double r2 = nb.dist2.back(), V = 4.0 / 3.0 * kPi * r2 * std::sqrt(r2);
    for (double g : {0.0, 0.4}) {
      RGB expect(0.0);
      for (size_t i = 0; i < nb.size(); ++i)
        expect += map[nb.index[i]].flux() * (1 + 3 * g * dot(map[nb.index[i]].direction(), wo));
      expect *= (k - 1.0) / k / V * kInv4Pi;
      RGB got;
      ASSERT_TRUE(cache.eval(x, wo, g == 0 ? PhaseFunction::isotropic() : PhaseFunction::hg(g), &got));
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(got[c], expect[c], 1e-4 * expect[c]) << "x " << x.x << " " << x.y << " " << x.z;
    }
  }
  // Midway between lattice points: within the interpolated range.
  RGB mid, a, b;
  const Vec3 x0(0, 0, 0), x1(h, 0, 0);
  const PhaseFunction iso = PhaseFunction::isotropic();
  ASSERT_TRUE(cache.eval(x0, wo, iso, &a) && cache.eval(x1, wo, iso, &b) && cache.eval((x0 + x1) * 0.5, wo, iso, &mid));
  EXPECT_NEAR(mid.g, 0.5 * (a.g + b.g), 1e-9 * a.g);
  RGB knot;
  EXPECT_FALSE(cache.eval(Vec3(1, 1, 1), wo, iso, &knot)) << "the dense knot's kernels are finer than the lattice";
  RGB far;
  EXPECT_TRUE(cache.eval(Vec3(50, 50, 50), wo, iso, &far));
  EXPECT_EQ(far.g, 0.0);
}

// Single scattering from a few importance-placed shadow rays per camera ray
// estimates the same sum as one shadow ray per step (near a quad light and a
// point light in fog, where the light varies as 1/r^2 along the rays), with
// far fewer rays.
TEST(RayMarcher, PlacedShadowRaysMatchOnePerStep) {
  const std::string dir = tempDir();
  auto json = [&](int m) {
    return "{\"camera\": {\"position\": [0, 0.5, 3], \"look_at\": [0, 0.5, 0], \"fov\": 50, \"resolution\": [12, 12]},"
           "\"lights\": [{\"type\": \"quad\", \"corner\": [-0.3, 1.2, -0.3], \"u\": [0.6, 0, 0], \"v\": [0, 0, 0.6], "
           "\"radiance\": 20},"
           "  {\"type\": \"point\", \"position\": [0.5, 0.3, 0.2], \"intensity\": 0.5}],"
           "\"shapes\": [{\"type\": \"quad\", \"corner\": [-2, -0.2, 2], \"u\": [4, 0, 0], \"v\": [0, 0, -4]}],"
           "\"media\": [{\"type\": \"homogeneous\", \"min\": [-1, -0.2, -1], \"max\": [1, 1.3, 1], \"sigma_s\": 0.6, "
           "\"sigma_a\": 0.1}],"
           "\"render\": {\"integrator\": \"photon\", \"spp\": 256, \"photons\": {\"volume\": 20000, \"indirect\": "
           "20000},"
           "\"march\": {\"shadow_rays\": " +
           std::to_string(m) + "}}}";
  };
  const RenderResult all = renderJson(json(0), dir), placed = renderJson(json(2), dir);
  const ImageStats a = imageStats(all.image), b = imageStats(placed.image);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(b.mean[c], a.mean[c], 4 * std::hypot(a.stderr_[c], b.stderr_[c]) + 0.005 * a.mean[c])
        << "channel " << c;
  EXPECT_LT(placed.stats.integer("rays") * 2, all.stats.integer("rays"))
      << "placed shadow rays must trace far fewer rays";
  for (float v : placed.image.rgb) ASSERT_TRUE(std::isfinite(v));
}

// The weight cap touches only photons far thinner than their kernel's median.
TEST(RadianceCache, WeightCapsOnlyTheThinTail) {
  std::vector<Photon> photons(9);
  for (size_t i = 0; i < photons.size(); ++i) {
    photons[i].p[0] = float(i) * 0.01f;
    photons[i].sigma = 2.0f;
  }
  photons[3].sigma = 2.0f / float(kVolumeWeightRatio * 4);  // 4x below the floor
  photons[5].sigma = 2.0f / float(kVolumeWeightRatio / 2);  // above the floor
  PhotonMap map;
  map.build(photons, 1.0);
  Neighbors nb;
  map.radius(Vec3(0.04, 0, 0), 1.0, &nb);
  ASSERT_EQ(nb.size(), 9u);
  std::vector<float> scratch, caps;
  volumeWeightCaps(map, nb, scratch, &caps);
  int capped = 0;
  for (size_t i = 0; i < nb.size(); ++i) {
    const float s = map[nb.index[i]].sigma;
    if (s < 2.0f / float(kVolumeWeightRatio)) {  // under the floor, median / ratio
      EXPECT_NEAR(caps[i], 0.25, 1e-6);
      ++capped;
    } else {
      EXPECT_EQ(caps[i], 1.0f);
    }
  }
  EXPECT_EQ(capped, 1);
  for (Photon& p : photons) p.sigma = 1e-4f;  // a uniformly thin region: nothing capped
  map.build(photons, 1.0);
  map.radius(Vec3(0.04, 0, 0), 1.0, &nb);
  volumeWeightCaps(map, nb, scratch, &caps);
  for (float c : caps) EXPECT_EQ(c, 1.0f);
}

// The camera pass reads the cache by default and gathers at every step
// without it; both images agree (isotropic medium: the cache is exact at its
// lattice points and interpolates between them).
TEST(RadianceCache, UsedByDefaultAndMatchesExactGathers) {
  const std::string dir = tempDir();
  auto json = [&](const char* cache) {
    return std::string(
               "{\"camera\": {\"position\": [0, 0.3, 3], \"look_at\": [0, 0.3, 0], \"fov\": 45, \"resolution\": [16, "
               "16]},"
               "\"lights\": [{\"type\": \"directional\", \"direction\": [0.3, -1, -0.2], \"irradiance\": 2}],"
               "\"media\": [{\"type\": \"homogeneous\", \"min\": [-0.6, 0, -0.6], \"max\": [0.6, 0.8, 0.6], "
               "\"sigma_s\": 4, \"sigma_a\": 0.2}],"
               "\"render\": {\"integrator\": \"photon\", \"spp\": 16, \"photons\": {\"volume\": 40000},"
               "\"gather\": {\"cache\": ") +
           cache + "}}}";
  };
  const RenderResult on = renderJson(json("true"), dir), off = renderJson(json("false"), dir);
  EXPECT_GT(on.stats.integer("cache_lookups"), 0u);
  EXPECT_EQ(off.stats.integer("cache_lookups"), 0u);
  EXPECT_GT(off.stats.at("photons_per_lookup").count, on.stats.at("photons_per_lookup").count * 10);
  const ImageStats a = imageStats(on.image), b = imageStats(off.image);
  EXPECT_NEAR(a.mean[1], b.mean[1], 0.03 * b.mean[1]);
  EXPECT_LT(rmse(on.image, off.image), 0.1 * b.mean[1]);
}

// A map of parallel photons (a beam): the beam-mode cache equals the exact
// phase-weighted sum at lattice points for any view angle, where two SH
// bands are far off at 90 degrees.
TEST(RadianceCache, BeamModeIsExactForABeam) {
  RNG rng(11);
  std::vector<Photon> photons;
  const Vec3 d0 = normalize(Vec3(0.2, -1, 0.1));
  for (int i = 0; i < 40000; ++i) {
    Photon p;
    for (int a = 0; a < 3; ++a) p.p[a] = float(rng.uniform() * 2 - 1), p.dir[a] = float(d0[a]);
    p.power[0] = 1, p.power[1] = 0.5f, p.power[2] = 0.25f;
    photons.push_back(p);
  }
  PhotonMap map;
  map.build(photons, 0.2);
  const int k = 40;
  const double maxR = 0.5, h = VolumeRadianceCache::suggestSpacing(map, k, maxR);
  VolumeRadianceCache beams, bands;
  beams.build(map, k, maxR, h, nullptr, true);
  bands.build(map, k, maxR, h, nullptr, false);
  const PhaseFunction ph = PhaseFunction::hg(0.6);
  const Vec3 side = normalize(cross(d0, Vec3(1, 0, 0)));
  Neighbors nb;
  for (const Vec3& wo : {d0, side, -d0}) {
    const Vec3 x(std::round(0.3 / h) * h, 0, std::round(-0.2 / h) * h);
    map.knn(x, k, maxR, &nb);
    ASSERT_EQ(int(nb.size()), k);
    const double r2 = nb.dist2.back(), V = 4.0 / 3.0 * kPi * r2 * std::sqrt(r2);
    RGB expect(0.0);
    for (size_t i = 0; i < nb.size(); ++i)
      expect += map[nb.index[i]].flux() * ph.eval(dot(map[nb.index[i]].direction(), wo));
    expect *= (k - 1.0) / k / V;
    RGB a, b;
    ASSERT_TRUE(beams.eval(x, wo, ph, &a));
    ASSERT_TRUE(bands.eval(x, wo, ph, &b));
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], expect[c], 1e-4 * expect[c]) << "wo . d0 = " << dot(wo, d0);
    if (dot(wo, side) > 0.99) {
      EXPECT_GT(b.r, 1.5 * expect.r) << "two bands overestimate a beam seen from the side";
    }
  }
}

TEST(Octahedral, RoundTripsUnitVectors) {
  RNG rng(3);
  std::vector<Vec3> dirs = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  for (int i = 0; i < 20000; ++i) dirs.push_back(sampleUniformSphere(rng.uniform(), rng.uniform()));
  double worst = 0;
  for (const Vec3& d : dirs) worst = std::max(worst, length(decodeOctahedral(encodeOctahedral(d)) - d));
  EXPECT_LT(worst, 1e-4);
}

// Precomputed irradiance (Christensen 1999) on a plane lit from both sides
// with different power: lookups return the side the normal faces, agree with
// the exact estimate, and decline for a normal no point shares.
TEST(IrradianceCache, KeepsSidesApartAndMatchesTheExactEstimate) {
  RNG rng(5);
  std::vector<Photon> photons;
  const int n = 60000;
  const double area = 4.0;  // [-1, 1]^2 in the plane z = 0
  for (int i = 0; i < n; ++i) {
    const bool top = i % 3 != 0;  // 2/3 of the photons from above, at power 1; 1/3 from below, at power 0.5
    Photon p;
    p.p[0] = float(rng.uniform() * 2 - 1), p.p[1] = float(rng.uniform() * 2 - 1), p.p[2] = 0;
    const Vec3 d = normalize(Vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, top ? -1 : 1));
    for (int a = 0; a < 3; ++a) p.dir[a] = float(d[a]), p.power[a] = top ? 1.0f : 0.5f;
    p.normal = encodeOctahedral(Vec3(0, 0, 1));
    photons.push_back(p);
  }
  const double Etop = (2.0 / 3.0) * n * 1.0 / area, Ebottom = (1.0 / 3.0) * n * 0.5 / area;
  PhotonMap map;
  map.build(photons, 0.05);
  SurfaceIrradianceCache cache;
  cache.build(map, 64, 0.3);
  EXPECT_NEAR(double(cache.points()), n / 4.0, 4 * std::sqrt(n * 3.0 / 16));  // a thinning of 1 in 4
  RGB E;
  double sumTop = 0, sumBottom = 0;
  int top = 0, bottom = 0;
  const int queries = 400;
  for (int q = 0; q < queries; ++q) {
    const Vec3 x(rng.uniform() * 1.2 - 0.6, rng.uniform() * 1.2 - 0.6, 0);
    // A lookup interpolates the points within kSupport r of x, r the 16th
    // nearest point's distance (k / 4, both sides, as the exact gather's
    // radius spans both sides' photons), and only those facing its side: none
    // faces up with probability ~(1 - 0.36 * 2/3)^15 = 1.6%, none down
    // ~(1 - 0.36 / 3)^15 = 15% (the caller then gathers exactly).
    if (cache.eval(x, Vec3(0, 0, 1), &E)) sumTop += E.g, ++top;
    if (cache.eval(x, Vec3(0, 0, -1), &E)) {
      EXPECT_LT(E.g, 0.5 * Etop) << "a lookup from below must not see the top";
      sumBottom += E.g, ++bottom;
    }
  }
  EXPECT_GT(top, queries * 95 / 100);
  EXPECT_GT(bottom, queries * 3 / 4);
  // Each estimate has ~1/sqrt(64) noise; the mean over 400 lookups is tight.
  EXPECT_NEAR(sumTop / top, Etop, 0.03 * Etop);
  EXPECT_NEAR(sumBottom / bottom, Ebottom, 0.03 * Ebottom);
  EXPECT_FALSE(cache.eval(Vec3(0, 0, 0), Vec3(1, 0, 0), &E)) << "no point faces +x";
  EXPECT_FALSE(cache.eval(Vec3(5, 5, 0), Vec3(0, 0, 1), &E)) << "no point within the gather radius";
}

// In a closed room with smoke the surface cache changes the image by less
// than its own noise and replaces most exact surface gathers.
TEST(IrradianceCache, RoomImageMatchesExactGathers) {
  const std::string dir = tempDir();
  auto json = [&](const char* cache) {
    return std::string(
               "{\"camera\": {\"position\": [0, 1, 3.4], \"look_at\": [0, 1, 0], \"fov\": 40, \"resolution\": [24, "
               "24]},"
               "\"lights\": [{\"type\": \"quad\", \"corner\": [-0.3, 1.99, -0.3], \"u\": [0.6, 0, 0], \"v\": [0, 0, "
               "0.6], \"radiance\": 12}],"
               "\"materials\": {\"white\": {\"type\": \"diffuse\", \"albedo\": 0.7}, \"red\": {\"type\": \"diffuse\", "
               "\"albedo\": [0.6, 0.1, 0.1]}},"
               "\"shapes\": [{\"type\": \"quad\", \"corner\": [-1, 0, 1], \"u\": [2, 0, 0], \"v\": [0, 0, -2], "
               "\"material\": \"white\"},"
               "  {\"type\": \"quad\", \"corner\": [-1, 2, -1], \"u\": [2, 0, 0], \"v\": [0, 0, 2], \"material\": "
               "\"white\"},"
               "  {\"type\": \"quad\", \"corner\": [-1, 0, -1], \"u\": [2, 0, 0], \"v\": [0, 2, 0], \"material\": "
               "\"white\"},"
               "  {\"type\": \"quad\", \"corner\": [-1, 0, 1], \"u\": [0, 0, -2], \"v\": [0, 2, 0], \"material\": "
               "\"red\"},"
               "  {\"type\": \"quad\", \"corner\": [1, 0, -1], \"u\": [0, 0, 2], \"v\": [0, 2, 0], \"material\": "
               "\"white\"}],"
               "\"render\": {\"integrator\": \"photon\", \"spp\": 16, \"photons\": {\"indirect\": 40000},"
               "\"gather\": {\"cache\": ") +
           cache + "}}}";
  };
  const RenderResult on = renderJson(json("true"), dir), off = renderJson(json("false"), dir);
  EXPECT_GT(on.stats.integer("cache_lookups"), 0u);
  EXPECT_GT(off.stats.at("photons_per_lookup").count, 5 * on.stats.at("photons_per_lookup").count);
  const ImageStats a = imageStats(on.image), b = imageStats(off.image);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(a.mean[c], b.mean[c], 0.02 * b.mean[c]) << "channel " << c;
  EXPECT_LT(rmse(on.image, off.image), 0.05 * b.mean[1]);
}
