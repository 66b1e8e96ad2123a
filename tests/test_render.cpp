// Known-answer renders with the path integrator: furnaces, slabs, closed-form
// surface shading, and thread-count determinism. Grids are built in code.
#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "test_util.h"

using namespace murk;
using namespace murk::test;

namespace {

// Writes a ball of density 1 (radius r voxels, centred) with voxel size h.
std::string writeBall(const std::string& dir, int r, double h) {
  initVdb();
  auto g = openvdb::FloatGrid::create(0.0f);
  auto acc = g->getAccessor();
  for (int x = -r; x <= r; ++x)
    for (int y = -r; y <= r; ++y)
      for (int z = -r; z <= r; ++z)
        if (x * x + y * y + z * z <= r * r) acc.setValue(openvdb::Coord(x, y, z), 1.0f);
  g->setTransform(openvdb::math::Transform::createLinearTransform(h));
  g->setName("density");
  writeGrids(dir + "/ball.vdb", {g});
  return dir + "/ball.vdb";
}

std::string camera(const char* pos, const char* at, int w, int h, double fov = 40) {
  return std::string("\"camera\": {\"position\": ") + pos + ", \"look_at\": " + at +
         ", \"fov\": " + std::to_string(fov) + ", \"resolution\": [" + std::to_string(w) + ", " + std::to_string(h) +
         "]}";
}

}  // namespace

// White furnace: a scattering-only cloud (albedo 1) in a constant environment
// of radiance 1 must look exactly like the environment, whatever its density
// or colour of extinction.
TEST(Furnace, WhiteFurnaceGreyAndChromatic) {
  const std::string dir = tempDir();
  writeBall(dir, 12, 0.05);
  for (const char* sigmaS : {"6", "[2, 8, 20]"}) {
    const std::string json = std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 16, 16, 20) +
                             ", \"lights\": [{\"type\": \"environment\", \"radiance\": 1}]"
                             ", \"media\": [{\"type\": \"vdb\", \"file\": \"ball.vdb\", \"sigma_s\": " +
                             sigmaS +
                             ", \"phase\": {\"type\": \"hg\", \"g\": 0.5}}]"
                             ", \"render\": {\"integrator\": \"path\", \"spp\": 192, \"max_depth\": 100000}}";
    const RenderResult r = renderJson(json, dir);
    const ImageStats s = imageStats(r.image);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(s.mean[c], 1.0, 4 * s.stderr_[c] + 1e-3) << "sigma_s " << sigmaS << " channel " << c;
      EXPECT_LT(s.stderr_[c], 0.01) << "no resolving power, sigma_s " << sigmaS << " channel " << c;
    }
    EXPECT_EQ(r.stats.integer("nan_samples"), 0u);
    EXPECT_GT(r.stats.integer("scatter_events"), 1000u);  // the cloud really scattered
  }
}

// Purely absorbing slab in front of an environment of radiance 1:
// L = exp(-tau), alpha = 1 - exp(-tau).
TEST(Slab, AbsorbingSlabTransmittanceAndAlpha) {
  const std::string dir = tempDir();
  writeGrids(dir + "/slab.vdb", {makeBoxGrid(200, 200, 10, 1.0, 0.05, openvdb::Vec3d(-5, -5, 0))});
  const std::string json =
      std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 8, 8, 5) +
      ", \"lights\": [{\"type\": \"environment\", \"radiance\": 1}]"
      ", \"media\": [{\"type\": \"vdb\", \"file\": \"slab.vdb\", \"sigma_a\": [1, 2, 3], \"sigma_s\": 0}]"
      ", \"render\": {\"integrator\": \"path\", \"spp\": 256}}";
  const RenderResult r = renderJson(json, dir);
  const ImageStats s = imageStats(r.image);
  const double depth = 10 * 0.05;  // ten voxels including the half-voxel ramps
  for (int c = 0; c < 3; ++c) {
    // Rays within 2.5 degrees of the axis: path length varies by < 0.1%.
    const double expect = std::exp(-(c + 1) * depth);
    EXPECT_NEAR(s.mean[c] / expect, 1.0, 0.01 + 4 * s.stderr_[c] / expect) << "channel " << c;
  }
  const double greyT = (std::exp(-depth) + std::exp(-2 * depth) + std::exp(-3 * depth)) / 3;
  EXPECT_NEAR(s.alphaMean, 1 - greyT, 0.01);
}

// Single scattering from a sun in a thin homogeneous slab, max_depth 1:
// L = sigma_s p(cos t) E exp(-sigma_t h) (1 - exp(-sigma_t L (1 - mu))) / (sigma_t (1 - mu)),
// for a camera looking up at cosine mu through the slab [0, h] and a sun
// shining straight down. Checks isotropic, HG and Schlick, and albedo < 1.
TEST(Slab, SingleScatteringClosedForm) {
  const std::string dir = tempDir();
  const double h = 0.5, sigmaA = 0.3, sigmaS = 0.9, sigmaT = sigmaA + sigmaS, E = 2.0;
  const Vec3 d = normalize(Vec3(0, 0.6, 0.8));  // camera ray direction, going up
  const double mu = d.z;
  struct Case {
    const char* phase;
    PhaseFunction pf;
  };
  const Case cases[] = {{"{\"type\": \"isotropic\"}", PhaseFunction::isotropic()},
                        {"{\"type\": \"hg\", \"g\": 0.6}", PhaseFunction::hg(0.6)},
                        {"{\"type\": \"schlick\", \"k\": -0.7}", PhaseFunction::schlick(-0.7)}};
  for (const Case& cs : cases) {
    const std::string json =
        std::string("{") + camera("[0, -6, -8]", "[0, 0, 0]", 4, 4, 0.5) +
        ", \"lights\": [{\"type\": \"directional\", \"direction\": [0, 0, -1], \"irradiance\": 2}]"
        ", \"media\": [{\"type\": \"homogeneous\", \"min\": [-100, -100, 0], \"max\": [100, 100, 0.5],"
        " \"sigma_a\": 0.3, \"sigma_s\": 0.9, \"phase\": " +
        cs.phase +
        "}]"
        ", \"render\": {\"integrator\": \"path\", \"spp\": 4096, \"max_depth\": 1}}";
    const RenderResult r = renderJson(json, dir);
    const ImageStats s = imageStats(r.image);
    // Light travels (0,0,-1) then towards the camera, -d.
    const double p = cs.pf.eval(dot(Vec3(0, 0, -1), -d));
    const double len = h / mu;
    const double expect =
        sigmaS * p * E * std::exp(-sigmaT * h) * (1 - std::exp(-sigmaT * len * (1 - mu))) / (sigmaT * (1 - mu));
    EXPECT_NEAR(s.mean[0], expect, 4 * s.stderr_[0] + 0.005 * expect) << cs.phase;
    EXPECT_LT(s.stderr_[0], 0.01 * expect) << "test lacks resolving power for " << cs.phase;
  }
}

// A diffuse plane under a directional light: L = albedo / pi * E * cos(theta).
// Under a point light: L = albedo / pi * I cos(theta) / r^2. Under a
// constant environment: L = albedo * L_env (upper hemisphere only).
TEST(Surfaces, DiffusePlaneClosedForms) {
  const std::string dir = tempDir();
  const std::string base = std::string("{") + camera("[0, 1, 0.001]", "[0, 0, 0]", 4, 4, 1) +
                           ", \"materials\": {\"white\": {\"type\": \"diffuse\", \"albedo\": [0.8, 0.5, 0.2]}}"
                           ", \"shapes\": [{\"type\": \"quad\", \"corner\": [-50, 0, 50], \"u\": [100, 0, 0], \"v\": "
                           "[0, 0, -100], \"material\": \"white\"}]"
                           ", \"render\": {\"integrator\": \"path\", \"spp\": 64}, ";
  {
    const Vec3 dir3 = normalize(Vec3(0.3, -1, 0.2));
    const std::string json =
        base + "\"lights\": [{\"type\": \"directional\", \"direction\": [0.3, -1, 0.2], \"irradiance\": 3}]}";
    const ImageStats s = imageStats(renderJson(json, dir).image);
    const double cosT = -dir3.y;
    EXPECT_NEAR(s.mean[0], 0.8 / kPi * 3 * cosT, 1e-4);
    EXPECT_NEAR(s.mean[2], 0.2 / kPi * 3 * cosT, 1e-4);
  }
  {
    const std::string json =
        base + "\"lights\": [{\"type\": \"point\", \"position\": [0.5, 2, 0], \"intensity\": 10}]}";
    const ImageStats s = imageStats(renderJson(json, dir).image);
    const Vec3 l(0.5, 2, 0);  // the camera sees the origin's neighbourhood (< 1e-2 wide)
    const double r2 = length2(l), cosT = l.y / std::sqrt(r2);
    EXPECT_NEAR(s.mean[1] / (0.5 / kPi * 10 * cosT / r2), 1.0, 2e-3);
  }
  {
    const std::string json = base + "\"lights\": [{\"type\": \"environment\", \"radiance\": 1.5}]}";
    const ImageStats s = imageStats(renderJson(json, dir).image);
    EXPECT_NEAR(s.mean[0], 0.8 * 1.5, 4 * s.stderr_[0] + 2e-3);
  }
}

// A diffuse point under a square area light, irradiance from Lambert's
// polygon formula E = L/2 sum_i gamma_i (n . unit(r_i x r_i+1)). Light and
// BSDF sampling are combined with MIS, so both strategies are exercised.
TEST(Surfaces, DiffusePlaneUnderQuadLightMatchesLambert) {
  const std::string dir = tempDir();
  const double Le = 4;
  const Vec3 corner(-0.5, 1, -0.5), u(1, 0, 0), v(0, 0, 1);  // cross(u, v) = (0,-1,0): faces down
  const std::string json = std::string("{") + camera("[0, 0.5, 0.0001]", "[0, 0, 0]", 4, 4, 0.5) +
                           ", \"materials\": {\"m\": {\"type\": \"diffuse\", \"albedo\": 0.7}}"
                           ", \"shapes\": [{\"type\": \"quad\", \"corner\": [-50, 0, 50], \"u\": [100, 0, 0], \"v\": "
                           "[0, 0, -100], \"material\": \"m\"}]"
                           ", \"lights\": [{\"type\": \"quad\", \"corner\": [-0.5, 1, -0.5], \"u\": [1, 0, 0], \"v\": "
                           "[0, 0, 1], \"radiance\": 4}]"
                           ", \"render\": {\"integrator\": \"path\", \"spp\": 2048, \"max_depth\": 1}}";
  const ImageStats s = imageStats(renderJson(json, dir).image);
  const Vec3 verts[4] = {corner, corner + u, corner + u + v, corner + v};
  double E = 0;
  for (int i = 0; i < 4; ++i) {
    const Vec3 a = normalize(verts[i]), b = normalize(verts[(i + 1) % 4]);
    const double gamma = std::acos(clamp(dot(a, b), -1.0, 1.0));
    E += gamma * normalize(cross(a, b)).y;
  }
  E = std::abs(E) * Le / 2;
  const double expect = 0.7 / kPi * E;
  EXPECT_NEAR(s.mean[0], expect, 4 * s.stderr_[0] + 0.003 * expect);
}

// Quad lights are seen by the camera from their front only; a mirror shows
// them times its reflectance; a glass slab at normal incidence transmits
// (1 - F) / (1 + F) of them (all internal reflections summed).
TEST(Surfaces, QuadLightMirrorAndGlass) {
  const std::string dir = tempDir();
  auto lightJson = [](const char* corner, const char* u, const char* v) {
    return std::string("{\"type\": \"quad\", \"corner\": ") + corner + ", \"u\": " + u + ", \"v\": " + v +
           ", \"radiance\": 5}";
  };
  {  // front: cross(u, v) = +z towards the camera at z = 3
    const std::string json = std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 4, 4, 5) + ", \"lights\": [" +
                             lightJson("[-1, -1, 0]", "[2, 0, 0]", "[0, 2, 0]") +
                             "], \"render\": {\"integrator\": \"path\", \"spp\": 4}}";
    const RenderResult r = renderJson(json, dir);
    EXPECT_NEAR(imageStats(r.image).mean[0], 5.0, 1e-6);
    EXPECT_NEAR(imageStats(r.image).alphaMean, 1.0, 1e-6);
  }
  {  // back side is black
    const std::string json = std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 4, 4, 5) + ", \"lights\": [" +
                             lightJson("[-1, -1, 0]", "[0, 2, 0]", "[2, 0, 0]") +
                             "], \"render\": {\"integrator\": \"path\", \"spp\": 4}}";
    EXPECT_EQ(imageStats(renderJson(json, dir).image).mean[0], 0.0);
  }
  {  // mirror at 45 degrees reflects the light
    const std::string json = std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 4, 4, 2) +
                             ", \"materials\": {\"m\": {\"type\": \"mirror\", \"reflectance\": [0.9, 0.5, 0.1]}}"
                             ", \"shapes\": [{\"type\": \"quad\", \"corner\": [-1, -1, 1], \"u\": [2, 0, 0], \"v\": "
                             "[0, 2, -2], \"material\": \"m\"}]"
                             ", \"lights\": [" +
                             lightJson("[-1, 5, -1]", "[2, 0, 0]", "[0, 0, 2]") +
                             "], \"render\": {\"integrator\": \"path\", \"spp\": 4}}";
    const ImageStats s = imageStats(renderJson(json, dir).image);
    EXPECT_NEAR(s.mean[0], 4.5, 1e-6);
    EXPECT_NEAR(s.mean[2], 0.5, 1e-6);
  }
  {  // glass box between camera and light
    const std::string json =
        std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 4, 4, 1) +
        ", \"materials\": {\"g\": {\"type\": \"glass\", \"ior\": 1.5}}"
        ", \"shapes\": [{\"type\": \"box\", \"min\": [-2, -2, -0.5], \"max\": [2, 2, 0.5], \"material\": \"g\"}]"
        ", \"lights\": [" +
        lightJson("[-3, -3, -2]", "[6, 0, 0]", "[0, 6, 0]") +
        "], \"render\": {\"integrator\": \"path\", \"spp\": 4096}}";
    const ImageStats s = imageStats(renderJson(json, dir).image);
    const double F = 0.04;
    EXPECT_NEAR(s.mean[0], 5 * (1 - F) / (1 + F), 4 * s.stderr_[0] + 2e-3);
  }
}

// The image is a function of the scene and seed only.
TEST(Determinism, OneAndTwoThreadsGiveIdenticalImages) {
  const std::string dir = tempDir();
  writeBall(dir, 10, 0.06);
  const std::string json =
      std::string("{") + camera("[0.3, 0.5, 2.5]", "[0, 0, 0]", 40, 30) +
      ", \"lights\": [{\"type\": \"point\", \"position\": [1, 2, 1], \"intensity\": 5},"
      " {\"type\": \"environment\", \"radiance\": [0.1, 0.2, 0.3]}]"
      ", \"materials\": {\"g\": {\"type\": \"glass\"}}"
      ", \"shapes\": [{\"type\": \"sphere\", \"center\": [0.4, 0, 0.3], \"radius\": 0.2, \"material\": \"g\"},"
      " {\"type\": \"quad\", \"corner\": [-3, -0.7, 3], \"u\": [6, 0, 0], \"v\": [0, 0, -6]}]"
      ", \"media\": [{\"type\": \"vdb\", \"file\": \"ball.vdb\", \"sigma_s\": [3, 4, 5], \"sigma_a\": 0.5}]"
      ", \"render\": {\"integrator\": \"path\", \"spp\": 4, \"seed\": 7}}";
  const RenderResult a = renderJson(json, dir, 1);
  const RenderResult b = renderJson(json, dir, 2);
  ASSERT_EQ(a.image.rgb.size(), b.image.rgb.size());
  EXPECT_TRUE(a.image.rgb == b.image.rgb);
  EXPECT_TRUE(a.image.alpha == b.image.alpha);
  // And the seed matters.
  const RenderResult c = renderJson(json.substr(0, json.size() - 3) + "8}}", dir, 2);
  EXPECT_FALSE(a.image.rgb == c.image.rgb);
}

// An OBJ mesh (one square as a quad face, fanned into two triangles) with a
// transform shades like the analytic plane; face winding sets the outside.
TEST(Surfaces, ObjMeshWithTransformShadesLikeAPlane) {
  const std::string dir = tempDir();
  {
    std::ofstream obj(dir + "/square.obj");
    obj << "# unit square in the xz plane, counter-clockwise seen from +y\n"
           "v -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\nvn 0 1 0\n"
           "f 1//1 2//1 3//1 4//1\n";
  }
  for (const char* smooth : {"false", "true"}) {
    const std::string json = std::string("{") + camera("[0, 3, 0.001]", "[0, 1, 0]", 4, 4, 1) +
                             ", \"materials\": {\"m\": {\"type\": \"diffuse\", \"albedo\": 0.6}}"
                             ", \"shapes\": [{\"type\": \"mesh\", \"file\": \"square.obj\", \"smooth\": " +
                             smooth +
                             ", \"material\": \"m\", \"transform\": {\"scale\": 5, \"translate\": [0, 1, 0]}}]"
                             ", \"lights\": [{\"type\": \"directional\", \"direction\": [0, -1, 0], \"irradiance\": 2}]"
                             ", \"render\": {\"integrator\": \"path\", \"spp\": 4}}";
    const ImageStats s = imageStats(renderJson(json, dir).image);
    EXPECT_NEAR(s.mean[0], 0.6 / kPi * 2, 1e-5) << "smooth " << smooth;
  }
  // A mesh missing its file names the file and the shape.
  const std::string bad = std::string("{") + camera("[0, 3, 0.001]", "[0, 1, 0]", 4, 4, 1) +
                          ", \"shapes\": [{\"type\": \"mesh\", \"file\": \"nope.obj\", \"transform\": {}}]}";
  try {
    renderJson(bad, dir);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.obj"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("shapes[0]"), std::string::npos) << e.what();
  }
}

// Albedo-a furnace: with sigma_t fixed and sigma_s = a sigma_t, a render of
// depth m is the polynomial sum_{n<=m} a^n X_n, where X_n is the n-th
// scattering order at albedo 1 and sum_n X_n = 1 (the white furnace). At
// max_depth 1 this gives L(a) = X_0 + a (L(1) - X_0), with X_0 = L(0).
TEST(Furnace, AlbedoScalesEachScatteringOrder) {
  const std::string dir = tempDir();
  writeBall(dir, 12, 0.05);
  auto render = [&](double a, int depth) {
    const double sigmaT = 5;
    const std::string json = std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 16, 16, 20) +
                             ", \"lights\": [{\"type\": \"environment\", \"radiance\": 1}]"
                             ", \"media\": [{\"type\": \"vdb\", \"file\": \"ball.vdb\", \"sigma_s\": " +
                             std::to_string(a * sigmaT) + ", \"sigma_a\": " + std::to_string((1 - a) * sigmaT) +
                             "}]"
                             ", \"render\": {\"integrator\": \"path\", \"spp\": 256, \"max_depth\": " +
                             std::to_string(depth) + "}}";
    return imageStats(renderJson(json, dir).image);
  };
  const ImageStats x0 = render(0.0, 1), one = render(1.0, 1), half = render(0.5, 1);
  // Spatial variation cancels in the identity; per-pixel noise is what is left.
  // Seeds are shared, so use a conservative bound from each image's noise.
  const double expect = x0.mean[0] + 0.5 * (one.mean[0] - x0.mean[0]);
  EXPECT_NEAR(half.mean[0], expect, 0.01 * expect);
  EXPECT_GT(one.mean[0] - x0.mean[0], 0.1);  // single scattering is really there
  // Full depth at albedo 0.5 lies between single scattering and the white furnace.
  const ImageStats full = render(0.5, 1000);
  EXPECT_GT(full.mean[0], half.mean[0]);
  EXPECT_LT(full.mean[0], 1.0);
}

// The passes add up to the beauty, for both integrators, and each is where
// it should be; the layers survive an EXR round trip.
TEST(Passes, AddUpToBeautyAndRoundTrip) {
  const std::string dir = tempDir();
  writeBall(dir, 8, 0.06);
  const std::string scene =
      std::string("{") + camera("[0, 0.4, 2.5]", "[0, 0, 0]", 24, 18) +
      ", \"lights\": [{\"type\": \"point\", \"position\": [0.3, 1.5, 0.5], \"intensity\": 4},"
      " {\"type\": \"environment\", \"radiance\": 0.2}]"
      ", \"materials\": {\"g\": {\"type\": \"glass\"}}"
      ", \"shapes\": [{\"type\": \"sphere\", \"center\": [0.55, 0.1, 0.2], \"radius\": 0.2, \"material\": \"g\"},"
      " {\"type\": \"quad\", \"corner\": [-3, -0.5, 3], \"u\": [6, 0, 0], \"v\": [0, 0, -6]}]"
      ", \"media\": [{\"type\": \"vdb\", \"file\": \"ball.vdb\", \"sigma_s\": 6, \"sigma_a\": 0.5}]"
      ", \"render\": {";
  for (const char* render : {"\"integrator\": \"path\", \"spp\": 16}}",
                             "\"integrator\": \"photon\", \"spp\": 4, \"photons\": {\"volume\": 20000, \"indirect\": "
                             "20000, \"caustic\": 20000, \"volume_caustic\": 5000}}}"}) {
    const SceneDesc desc = parseSceneText(scene + render, "test.json", dir);
    auto sc = buildScene(desc);
    auto integrator = makeIntegrator(*sc);
    RenderOptions opt;
    opt.threads = 2;
    opt.passes = true;
    const RenderResult r = murk::render(*sc, *integrator, opt);
    ASSERT_EQ(r.image.layers.size(), size_t(kPassCount + 1));
    double total[kPassCount] = {};
    for (size_t i = 0; i < r.image.rgb.size(); ++i) {
      double sum = 0;
      for (int p = 0; p < kPassCount; ++p) {
        sum += r.image.layers[p].data[i];
        total[p] += r.image.layers[p].data[i];
      }
      ASSERT_NEAR(sum, r.image.rgb[i], 1e-5 * (1 + std::abs(r.image.rgb[i]))) << render << " at " << i;
    }
    // Every pass is used in this scene (the sky is seen directly, the cloud
    // scatters the point light once and many times, the floor is lit
    // directly and by the cloud, the sphere focuses light).
    for (int p = 0; p < kPassCount; ++p) EXPECT_GT(total[p], 0.0) << passName(p) << " / " << render;
    const std::vector<float>& depth = r.image.layers[kPassCount].data;
    EXPECT_GT(*std::max_element(depth.begin(), depth.end()), 1.0f);
    // Round trip through EXR.
    writeImage(dir + "/passes.exr", r.image);
    const Image back = readImage(dir + "/passes.exr");
    ASSERT_EQ(back.layers.size(), r.image.layers.size());
    EXPECT_TRUE(back.rgb == r.image.rgb);
    for (const ImageLayer& l : r.image.layers) {  // EXR stores channels sorted by name
      auto it =
          std::find_if(back.layers.begin(), back.layers.end(), [&](const ImageLayer& b) { return b.name == l.name; });
      ASSERT_NE(it, back.layers.end()) << l.name;
      EXPECT_TRUE(it->data == l.data) << l.name;
    }
  }
}

// Adaptive sampling (render.adaptive): a small bright light seen directly
// takes extra samples at its edge and nowhere else; the image keeps the
// expected value, converges faster at the edge, and stays a function of the
// scene and seed (threads, crops).
TEST(Adaptive, EdgePixelsGetTheSamplesAndTheImageStaysDeterministic) {
  const std::string dir = tempDir();
  auto json = [](int spp, const std::string& extra) {
    return std::string("{") + camera("[0, 0, 3]", "[0, 0, 0]", 24, 24, 30) +
           ", \"lights\": [{\"type\": \"quad\", \"corner\": [-0.13, -0.11, 0], \"u\": [0.27, 0, 0], \"v\": [0, 0.23, "
           "0],"
           " \"radiance\": 50}, {\"type\": \"environment\", \"radiance\": 0.2}]"
           ", \"render\": {\"integrator\": \"path\", \"spp\": " +
           std::to_string(spp) + extra + "}}";
  };
  const std::string adaptive = ", \"adaptive\": {\"max_spp\": 256, \"threshold\": 0.02}";
  const RenderResult plain = renderJson(json(8, ""), dir);
  const RenderResult ad = renderJson(json(8, adaptive), dir);
  const RenderResult ref = renderJson(json(1024, ""), dir);
  const size_t pixels = 24 * 24;
  EXPECT_EQ(plain.stats.integer("samples"), pixels * 8);
  EXPECT_EQ(plain.stats.integer("pixel_samples_max"), 8u);
  EXPECT_EQ(ad.stats.integer("pixel_samples_max"), 256u) << "edge pixels go to max_spp";
  EXPECT_LT(ad.stats.integer("samples"), pixels * 256 / 4) << "flat pixels (sky, the light's inside) stop at spp";
  EXPECT_EQ(ad.settings.at("adaptive.max_spp"), "256");
  EXPECT_LT(rmse(ad.image, ref.image), 0.5 * rmse(plain.image, ref.image));
  const ImageStats a = imageStats(ad.image), r = imageStats(ref.image);
  EXPECT_NEAR(a.mean[0], r.mean[0], 0.01 * r.mean[0]);
  const RenderResult one = renderJson(json(8, adaptive), dir, 1);
  EXPECT_TRUE(one.image.rgb == ad.image.rgb) << "adaptive decisions depend on the pixel only";
  // A crop through the light's edge renders its pixels exactly as the whole image.
  const int crop[4] = {5, 7, 13, 19};
  const RenderResult part = renderJson(json(8, adaptive), dir, 2, crop);
  EXPECT_GE(part.stats.integer("samples"), uint64_t(8 * 8 * 12)) << "the crop's own samples";
  EXPECT_LT(part.stats.integer("samples"), ad.stats.integer("samples")) << "the margin's samples are not counted";
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x) {
      const bool inside = x >= crop[0] && x < crop[2] && y >= crop[1] && y < crop[3];
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(part.image.pixel(x, y)[c], inside ? ad.image.pixel(x, y)[c] : 0.0f) << x << " " << y;
    }
}
