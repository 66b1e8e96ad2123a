// The scene as the file describes it, after validation: plain data with
// defaults filled in, world-space values, resolved file paths. Nothing here
// knows Embree or OpenVDB; building the renderable Scene happens elsewhere.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"

namespace murk {

struct CameraDesc {
  Vec3 position, lookAt, up{0, 1, 0};
  double fov = 40;  // vertical, degrees
  int width = 640, height = 480;
  double shutterOpen = 0, shutterClose = 0;  // format 1.1: camera.shutter, seconds
};

struct LightDesc {
  enum class Type { Point, Quad, Directional, Environment };
  Type type = Type::Point;
  Vec3 position;         // point
  Vec3 corner, u, v;     // quad
  Vec3 direction;        // directional: travel direction, unit length
  RGB intensity;         // point, W/sr
  RGB radiance;          // quad, environment
  RGB irradiance;        // directional, W/m^2
  std::string jsonPath;  // "lights[2]"
};

struct MaterialDesc {
  enum class Type { Diffuse, Mirror, Glass };
  Type type = Type::Diffuse;
  std::string name;
  RGB albedo{0.5};
  RGB reflectance{1.0};
  double ior = 1.5;
};

struct ShapeDesc {
  enum class Type { Mesh, Sphere, Quad, Box };
  Type type = Type::Sphere;
  int material = -1;    // index into SceneDesc::materials; -1 = diffuse 0.5
  std::string file;     // mesh: absolute or scene-relative resolved path
  Affine transform;     // mesh only
  bool smooth = false;  // mesh only
  Vec3 center;
  double radius = 1;     // sphere
  Vec3 corner, u, v;     // quad
  Vec3 min, max;         // box
  std::string jsonPath;  // "shapes[3]"
};

struct PhaseDesc {
  enum class Type { Isotropic, HenyeyGreenstein, Schlick };
  Type type = Type::Isotropic;
  double param = 0;  // g for hg, k for schlick
};

// Format 1.1: "emission" of a vdb medium. eps(x) = G(x) * scale * color, or
// G(x) * scale * b(T(x) * temperatureScale + temperatureOffset).
struct EmissionDesc {
  bool enabled = false;
  std::string grid;  // G
  double scale = 1;
  RGB color{1.0};
  bool blackbody = false;
  std::string temperatureGrid;  // T
  double temperatureScale = 1, temperatureOffset = 0;
  bool physical = false;
};

// Format 1.1: "velocity" of a vdb medium (a vec3 grid, file units per second).
struct VelocityDesc {
  bool enabled = false;
  std::string grid;
  double scale = 1;
};

struct MediumDesc {
  enum class Type { Vdb, Homogeneous };
  Type type = Type::Vdb;
  std::string file;  // vdb: resolved path
  std::string grid = "density";
  RGB sigmaA{0.0}, sigmaS{1.0};
  double densityScale = 1;
  PhaseDesc phase;
  Affine transform;       // vdb: applied after the grid's index-to-world
  bool bounded = false;   // homogeneous: min/max given
  Vec3 min, max;          // homogeneous box
  EmissionDesc emission;  // vdb only
  VelocityDesc velocity;  // vdb only
  std::string jsonPath;   // "media[0]"
};

struct RenderDesc {
  std::string integrator = "photon";  // "photon" | "path"
  int spp = 16;
  int maxDepth = 64;
  uint64_t seed = 0;
  // Photons to store per map; absent = chosen from the scene.
  std::optional<int64_t> photonsDirect, photonsIndirect, photonsCaustic, photonsVolume, photonsVolumeCaustic;
  int gatherK = 64;
  std::optional<double> gatherMaxRadius;
  bool gatherCache = true;  // extension: render.gather.cache
  int finalGatherRays = 0;
  bool resample = false;
  std::string marchMode = "adaptive";  // "adaptive" | "fixed"
  std::string marchRule = "key";       // "key" | "radiance" (the seed's rule)
  std::optional<double> marchStep, marchMinStep, marchMaxStep, marchTolerance;
  std::optional<int> marchShadowRays;     // extension: render.march.shadow_rays
  std::string volumeDirect = "explicit";  // "explicit" | "photons"
  // Extension: render.emission_distance (path): "mis" adds equiangular
  // distances towards emissive media (integrators/emission_distance.h).
  std::string emissionDistance = "mis";  // "mis" | "free_flight"
  // Extension: render.emission_guiding (path): the probability that a
  // medium or diffuse vertex continues towards a point of the emission
  // (a one-sample mixture with phase / BSDF sampling); 0 turns it off.
  double emissionGuiding = 0.25;
  // Extension: render.roulette_weight (path): the throughput that Russian
  // roulette raises its survivors to (paths above it are not rouletted);
  // unset: 1, or kEmissiveRouletteWeight when media emit (PathIntegrator).
  std::optional<double> rouletteWeight;
  // Extension: render.emission_sampler: "emission" weights the
  // emissive-voxel sampler by emission alone, "escape" by emission times
  // each voxel's escape visibility through the medium (media/vdb_medium.cpp).
  std::string emissionSampler = "emission";  // "emission" | "escape"
  // Extension: render.adaptive. Pixels whose mean is still uncertain get
  // more samples, in doubling rounds from spp up to adaptiveMaxSpp.
  bool adaptive = false;
  std::optional<int> adaptiveMaxSpp;  // default 16 x spp
  double adaptiveThreshold = 0.05;
  // Version 1.1: render.progressive (Knaus & Zwicker 2011 passes; docs/methods.md)
  // and render.time_limit (seconds of wall time for the whole render).
  int progressivePasses = 1;
  double progressiveAlpha = 2.0 / 3.0;
  std::optional<double> timeLimit;
  // Extension: render.memory_limit (bytes; --memory-limit). Absent = a
  // fraction of physical memory (render/resources.h).
  std::optional<double> memoryLimit;
};

struct SceneDesc {
  std::string sourceName;  // the scene file as named by the user (for errors)
  std::string baseDir;     // folder that relative paths resolve against
  CameraDesc camera;
  std::vector<LightDesc> lights;
  std::vector<MaterialDesc> materials;
  std::vector<ShapeDesc> shapes;
  std::vector<MediumDesc> media;
  RenderDesc render;
  std::string effectiveJson;  // the scene JSON after overrides, compact
};

// Reads, applies overrides ("render.spp=64": dotted key, value parsed as JSON
// or else taken as a string) and validates. Throws murk::Error naming the
// file and JSON path on any problem; nothing is loaded from disk beyond the
// scene file itself (VDB and OBJ files are opened later).
SceneDesc loadSceneFile(const std::string& path, const std::vector<std::string>& overrides = {});

// Same, from JSON text already in memory. sourceName is used in messages;
// baseDir resolves relative paths.
SceneDesc parseSceneText(const std::string& jsonText, const std::string& sourceName, const std::string& baseDir,
                         const std::vector<std::string>& overrides = {});

}  // namespace murk
