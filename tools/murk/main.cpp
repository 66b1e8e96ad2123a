// The murk command: a thin shell over the library.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/limits.h"
#include "core/rng.h"
#include "core/stats.h"
#include "core/text_file.h"
#include "display.h"
#include "image/heatmap.h"
#include "image/image.h"
#include "image/image_check.h"
#include "image/metrics.h"
#include "integrators/integrator.h"
#include "media/fireball.h"
#include "media/procedural.h"
#include "media/vdb_medium.h"
#include "render/metadata.h"
#include "render/reference.h"
#include "render/renderer.h"
#include "scene/frames.h"
#include "scene/scene_desc.h"
#include "world/scene.h"

using namespace murk;

namespace {

// Exit codes: 0 success, 1 bad input or failed work, 2 bad command line.
constexpr int kExitError = 1, kExitUsage = 2;

int verbosity = 1;  // 0 = -q, 1 = normal, 2 = -v

void logLine(const std::string& msg) {
  if (verbosity == 0) return;
  if (!isatty(STDERR_FILENO)) {
    char buf[32];
    const std::time_t t = std::time(nullptr);
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", std::localtime(&t));
    std::fprintf(stderr, "%s murk: %s\n", buf, msg.c_str());
  } else {
    std::fprintf(stderr, "%s\n", msg.c_str());
  }
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const char* kMainHelp =
    "murk: volumetric renderer for OpenVDB media\n"
    "\n"
    "usage: murk <command> [options]\n"
    "\n"
    "commands:\n"
    "  render SCENE.json -o OUT.exr   render a scene\n"
    "  info FILE.vdb                  list the grids of a VDB file\n"
    "  gen-cloud OUT.vdb              write the procedural test cloud\n"
    "  gen-fireball OUT.vdb           write the procedural fireball (density, temperature, flame, vel)\n"
    "  compare A.exr B.exr            error metrics of A against reference B\n"
    "  reference SCENE.json           converged path-traced reference with its noise, cached\n"
    "  sweep SCENE.json               error against time and memory over method settings, charts, report\n"
    "  stability [--fast]             scenes built to break methods: NaN/Inf, seed spread, trends, bounds\n"
    "  preview FILE.vdb [-o OUT.exr]  an image of any VDB cache with no scene (framed, lit, scaled)\n"
    "  convert SHOT.usda -o S.json    a USD stage to a murk scene (render takes USD stages too)\n"
    "\n"
    "options: --help (also after a command), --version\n"
    "exit codes: 0 success, 1 bad input or failed render, 2 bad command line\n";

const char* kRenderHelp =
    "usage: murk render SCENE.json -o OUT.exr [options]\n"
    "\n"
    "  -o, --output PATH     output image (.exr linear float RGBA, or .png sRGB)\n"
    "  --preview PATH.png    also write an sRGB PNG preview\n"
    "  --stats-json FILE     also write the render's statistics as JSON (atomically; the same\n"
    "                        numbers as the EXR header's murk:stats:* and the summary)\n"
    "  --spp N               samples per pixel (same as --set render.spp=N)\n"
    "  --seed S              random seed (same as --set render.seed=S)\n"
    "  --time SECONDS        wall-time budget for the whole render (same as --set\n"
    "                        render.time_limit=SECONDS): photon: more progressive passes, path:\n"
    "                        more rounds of render.spp samples; not with --spp\n"
    "  --checkpoint SECONDS  progressive renders: write the running image (the mean of the\n"
    "                        passes so far, pass count in the header) to -o every SECONDS,\n"
    "                        atomically, so a killed job leaves a valid image\n"
    "  --resume              continue from the image at -o (a checkpoint or a finished\n"
    "                        progressive render of the same scene, seed and spp) up to the\n"
    "                        scene's render.progressive.passes or time budget\n"
    "  --threads N           worker threads (default: all cores); the image does not depend on it\n"
    "  --set KEY=VALUE       override any scene setting by dotted path, e.g.\n"
    "                        --set render.integrator=path --set media.0.sigma_s=[1,2,3];\n"
    "                        VALUE is JSON, or a string where it is not valid JSON\n"
    "  --frames LIST         render a sequence: 150-159, 1-99:2 or 1,5,9; #### or %04d in -o,\n"
    "                        --preview and the scene's VDB/mesh paths become the frame number\n"
    "  --skip-existing       leave frames whose output exists (resume a sequence)\n"
    "  --scheduler ADDR      render on a Dask cluster (tcp://HOST:PORT): frames as tasks with\n"
    "                        --frames, else one frame split in tiles; runs python3 -m murk.cluster\n"
    "                        (MURK_PYTHON overrides the interpreter); paths must be shared\n"
    "  --memory-limit SIZE   refuse a render whose estimated memory passes SIZE (8G, 512MiB,\n"
    "                        bytes; same as --set render.memory_limit=SIZE; default 75% of RAM)\n"
    "  --passes              add layers to the EXR: emission, volume_direct, volume_indirect,\n"
    "                        surface_direct, surface_indirect, caustics (they sum to the beauty)\n"
    "                        and depth\n"
    "  --display HOST:PORT   stream the image to the tev viewer as tiles finish (tev's TCP\n"
    "                        protocol); a missing or vanished viewer only warns\n"
    "  -q, --quiet           no progress bar, no summary\n"
    "  -v, --verbose         more detail in the summary\n"
    "\n"
    "SCENE may be a USD stage (.usd, .usda, .usdc, .usdz; needs usd-core in the Python that\n"
    "murk finds): each frame is converted at its time code (--frames stage: the stage's time\n"
    "range; --camera PRIM picks the camera).\n"
    "\n"
    "The output is written to a temporary file and renamed, so a failed render\n"
    "never leaves a partial image or replaces a good one.\n";

const char* kInfoHelp =
    "usage: murk info FILE.vdb\n"
    "\n"
    "Lists each grid: name, value type, class, active voxels, index and world\n"
    "bounding boxes, voxel size, value range and memory.\n";

const char* kGenHelp =
    "usage: murk gen-cloud OUT.vdb [--resolution N] [--seed S]\n"
    "\n"
    "Writes a deterministic fBm cloud (float grid \"density\", values in [0,1],\n"
    "about 2 world units wide, centred on the origin). Default resolution 160\n"
    "gives about a million active voxels.\n";

std::string needValue(const std::vector<std::string>& a, size_t& i) {
  if (i + 1 >= a.size()) throw UsageError("option " + a[i] + " needs a value");
  return a[++i];
}

long long parseInt(const std::string& opt, const std::string& v) {
  try {
    size_t pos = 0;
    const long long x = std::stoll(v, &pos);
    if (pos != v.size()) throw std::invalid_argument(v);
    return x;
  } catch (const std::exception&) {
    throw UsageError("option " + opt + " expects an integer, got \"" + v + "\"");
  }
}

// 0 = all cores; TBB's task_arena crashes above 65536.
int parseThreads(const std::string& opt, const std::string& v) {
  const long long n = parseInt(opt, v);
  if (n < 0 || n > limits::kMaxThreads)
    throw UsageError(opt + " must be in [0, " + std::to_string(limits::kMaxThreads) + "], got " + v);
  return int(n);
}

std::string humanBytes(double b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (b >= 1024 && u < 4) {
    b /= 1024;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %s", b, units[u]);
  return buf;
}

struct RenderJob {
  std::string scenePath, output, preview, display;
  std::string statsJson;  // --stats-json FILE
  int threads = 0;
  bool passes = false;
  double checkpointSeconds = 0;  // 0 = none
  bool resume = false;
};

// Renders one frame of an already validated description and writes it.
// statsPath: where --stats-json writes the statistics ("" = nowhere).
void renderFrame(const SceneDesc& desc, const RenderJob& job, const std::string& output, const std::string& preview,
                 const std::string& statsPath) {
  const auto scene = buildScene(desc);
  auto integrator = makeIntegrator(*scene);
  if (verbosity > 0)
    logLine(strCat("rendering ", job.scenePath, " with ", integrator->name(), ", ", desc.camera.width, "x",
                   desc.camera.height, " at ", desc.render.spp, " spp -> ", output));
  RenderOptions opt;
  opt.threads = job.threads;
  opt.passes = job.passes;
  opt.progress = verbosity > 0 && isatty(STDERR_FILENO);
  std::unique_ptr<TevDisplay> display;
  if (!job.display.empty()) {
    display =
        std::make_unique<TevDisplay>(job.display, std::filesystem::path(output).filename().string(), desc.camera.width,
                                     desc.camera.height, [](const std::string& m) { logLine(m); });
    opt.onTile = [d = display.get()](const Image& img, int x0, int y0, int x1, int y1) {
      d->tile(img, x0, y0, x1, y1);
    };
  }
  Image resumed;
  if (job.resume) {
    if (job.passes) throw UsageError("--resume cannot be combined with --passes");
    if (desc.render.adaptive) throw UsageError("--resume needs a progressive render; the scene uses render.adaptive");
    std::map<std::string, std::string> rm;
    resumed = readImage(output, &rm);
    auto need = [&](const char* key, const std::string& want) {
      const auto it = rm.find(key);
      if (it == rm.end()) fail(output, ": cannot resume: no ", key, " in its header");
      if (it->second != want) fail(output, ": cannot resume: its ", key, " is ", it->second, ", the scene's ", want);
      return it->second;
    };
    need("murk:integrator", desc.render.integrator);
    need("murk:seed", std::to_string(desc.render.seed));
    need("murk:spp", std::to_string(desc.render.spp));
    const auto it = rm.find("murk:stats:passes");
    if (it == rm.end()) fail(output, ": cannot resume: no murk:stats:passes in its header");
    opt.resume = &resumed;
    opt.resumePasses = std::atoi(it->second.c_str());
  }
  if (job.checkpointSeconds > 0) {
    opt.checkpointSeconds = job.checkpointSeconds;
    opt.checkpoint = [&](const Image& img, int passes, double wallSeconds) {
      RenderResult part;
      part.stats.setInteger("passes", "passes", uint64_t(passes), "progressive passes completed");
      part.stats.setReal("wall_seconds", "s", wallSeconds, "load, preprocess and camera passes", false);
      part.stats.setInteger("threads", "threads", uint64_t(job.threads), "worker threads", false);
      part.settings = integrator->effectiveSettings();
      part.settings["progressive.passes"] = std::to_string(passes);
      if (desc.render.timeLimit) part.settings["time_limit"] = strCat(*desc.render.timeLimit);
      std::map<std::string, std::string> meta = renderMetadata(desc, part, job.scenePath);
      meta["murk:checkpoint"] = "1";
      writeImage(output, img, meta);
    };
  }
  opt.cancel = installInterruptHandlers();  // SIGINT/SIGTERM stop the render (core/interrupt.h)
  const RenderResult res = render(*scene, *integrator, opt);
  if (display) display->finish();

  const std::map<std::string, std::string> meta = renderMetadata(desc, res, job.scenePath);
  writeImage(output, res.image, meta);
  if (!preview.empty()) writeImage(preview, res.image);

  if (!statsPath.empty()) writeTextFileAtomic(statsPath, res.stats.json());

  if (verbosity > 0) {
    // The statistics as the EXR header and --stats-json hold them (core/stats.h);
    // zero ones only with -v.
    std::ostringstream o;
    o << "done: " << output << (preview.empty() ? "" : " and " + preview)
      << (statsPath.empty() ? "" : " and " + statsPath) << "\n";
    o << res.stats.summary(verbosity > 1);
    if (const uint64_t nan = res.stats.integer("nan_samples"))
      o << "  WARNING " << nan << " samples were NaN/Inf and were dropped\n";
    if (verbosity > 1) {
      for (const auto& [k, v] : res.settings) o << "  setting " << k << " = " << v << "\n";
      for (size_t i = 0; i < scene->media.size(); ++i)
        o << "  medium " << i << " " << scene->media.medium(i).describe() << "\n";
    }
    std::fputs(o.str().c_str(), stderr);
  }
}

// Commands implemented in Python (murk.cluster, murk.sweep, murk.stability,
// murk.flip) run in MURK_PYTHON, else the source tree's .venv when it exists,
// else python3. The package built next to this binary goes first on
// PYTHONPATH, so the Python side matches the binary (and the venv's .pth,
// which may point at another build, loses).
std::string pythonInterpreter() {
  if (const char* py = std::getenv("MURK_PYTHON"); py && *py) return py;
#ifdef MURK_SOURCE_DIR
  const std::string venv = std::string(MURK_SOURCE_DIR) + "/.venv/bin/python";
  if (access(venv.c_str(), X_OK) == 0) return venv;
#endif
  return "python3";
}

std::string selfPath() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.string();
}

// Puts this build's python/ folder on PYTHONPATH and this binary in MURK_BIN
// (the sweep and stability runs measure the renderer that was invoked).
void preparePythonEnv() {
  const std::string self = selfPath();
  if (self.empty()) return;
  setenv("MURK_BIN", self.c_str(), 1);
#ifdef MURK_SOURCE_DIR
  setenv("MURK_SOURCE_DIR", MURK_SOURCE_DIR, 0);  // where scenes/sweeps and scenes/stability live
#endif
  const auto pkg = std::filesystem::path(self).parent_path().parent_path() / "python";
  if (!std::filesystem::exists(pkg / "murk" / "__init__.py")) return;
  const char* old = std::getenv("PYTHONPATH");
  const std::string v = pkg.string() + (old && *old ? ":" + std::string(old) : "");
  setenv("PYTHONPATH", v.c_str(), 1);
}

// Replaces this process with `python -m MODULE ARGS...`.
int forwardToPython(const std::string& module, const std::vector<std::string>& args, const char* needs) {
  preparePythonEnv();
  std::vector<std::string> argv = {pythonInterpreter(), "-m", module};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargv;
  for (auto& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  execvp(cargv[0], cargv.data());
  std::fprintf(stderr,
               "murk: error: this command needs Python with the murk package%s; cannot run %s (%s); set MURK_PYTHON\n",
               needs, cargv[0], std::strerror(errno));
  return kExitError;
}

// `--scheduler ADDR` hands the whole command to the Python package, which
// drives the Dask cluster (python -m murk.cluster render ...).
int forwardToCluster(const std::vector<std::string>& args) {
  std::vector<std::string> a = {"render"};
  a.insert(a.end(), args.begin(), args.end());
  return forwardToPython("murk.cluster", a, " and dask.distributed");
}

// Runs argv with stdout captured and stderr discarded; returns the exit
// status, or -1 if it could not be started.
int runCapture(const std::vector<std::string>& argv, std::string* out) {
  int fds[2];
  if (pipe(fds) != 0) return -1;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  posix_spawn_file_actions_addclose(&fa, fds[1]);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  std::vector<std::string> copy = argv;
  std::vector<char*> cargv;
  for (auto& a : copy) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, cargv[0], &fa, nullptr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(fds[1]);
  if (rc != 0) {
    close(fds[0]);
    return -1;
  }
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) out->append(buf, size_t(n));
  close(fds[0]);
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// FLIP (NVIDIA's perceptual error, HDR mode) through `python -m murk.flip`,
// which needs the flip-evaluator package. Returns false with the reason when
// it cannot be computed.
bool computeFlip(const std::string& a, const std::string& b, double* flip, std::string* why) {
  preparePythonEnv();
  const std::string py = pythonInterpreter();
  std::string out;
  const int rc = runCapture({py, "-m", "murk.flip", a, b}, &out);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  if (rc == 0 && out.rfind("ok ", 0) == 0) {
    *flip = std::strtod(out.c_str() + 3, nullptr);
    return true;
  }
  if (out.rfind("unavailable ", 0) == 0)
    *why = out.substr(12);
  else if (rc < 0)
    *why = "cannot run " + py + "; set MURK_PYTHON (pip install flip-evaluator)";
  else
    *why = py + " cannot import murk.flip; set MURK_PYTHON (pip install flip-evaluator)";
  return false;
}

std::vector<std::string> withFirst(const std::string& first, const std::vector<std::string>& rest) {
  std::vector<std::string> a = {first};
  a.insert(a.end(), rest.begin(), rest.end());
  return a;
}

// `murk render SHOT.usd[a|c|z]`: the USD side (murk.usd, with Pixar's pxr)
// converts the stage per frame and runs this binary on the scenes it writes.
// Returns -1 when the scene is not a USD file.
int forwardUsdRender(const std::vector<std::string>& args) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-o" || a == "--output" || a == "--preview" || a == "--spp" || a == "--seed" || a == "--threads" ||
        a == "--set" || a == "--frames" || a == "--display" || a == "--time" || a == "--tile" || a == "--camera" ||
        a == "--memory-limit" || a == "--checkpoint" || a == "--stats-json") {
      ++i;
      continue;
    }
    if (a.empty() || a[0] == '-') continue;
    std::string ext = std::filesystem::path(a).extension().string();
    for (auto& c : ext) c = char(std::tolower(c));
    if (ext == ".usd" || ext == ".usda" || ext == ".usdc" || ext == ".usdz")
      return forwardToPython("murk.usd", withFirst("render", args), " and usd-core (pxr)");
    return -1;
  }
  return -1;
}

// --skip-existing: an output that exists and reads back whole is kept; an
// unreadable or truncated one (a killed writer, a full disk) is rendered
// again, and the log says so.
bool keepExisting(const std::string& out) {
  std::error_code ec;
  if (!std::filesystem::exists(out, ec)) return false;
  std::string why;
  if (imageFileComplete(out, &why)) return true;
  std::fprintf(stderr, "murk: %s exists but is not a complete image (%s); rendering it again\n", out.c_str(),
               why.c_str());
  return false;
}

// The render command's options, parsed and checked before any work.
struct RenderArgs {
  RenderJob job;
  std::vector<std::string> overrides;  // --set and the shorthands (--spp, --seed, --time, ...)
  std::string frameSpec;
  bool skipExisting = false;
};

// Returns false when --help was printed.
bool parseRenderArgs(const std::vector<std::string>& args, RenderArgs* r) {
  RenderJob& job = r->job;
  std::vector<std::string>& overrides = r->overrides;
  std::string& frameSpec = r->frameSpec;
  bool& skipExisting = r->skipExisting;
  bool sppGiven = false, timeGiven = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kRenderHelp, stdout);
      return false;
    } else if (a == "-o" || a == "--output")
      job.output = needValue(args, i);
    else if (a == "--preview")
      job.preview = needValue(args, i);
    else if (a == "--stats-json")
      job.statsJson = needValue(args, i);
    else if (a == "--display")
      job.display = needValue(args, i);
    else if (a == "--spp") {
      const auto v = needValue(args, i);
      parseInt(a, v);
      overrides.push_back("render.spp=" + v);
      sppGiven = true;
    } else if (a == "--seed") {
      const auto v = needValue(args, i);
      parseInt(a, v);
      overrides.push_back("render.seed=" + v);
    } else if (a == "--threads")
      job.threads = parseThreads(a, needValue(args, i));
    else if (a == "--set")
      overrides.push_back(needValue(args, i));
    else if (a == "--time") {
      const auto v = needValue(args, i);
      char* end = nullptr;
      const double t = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(t > 0) || !std::isfinite(t))
        throw UsageError("option --time expects a number of seconds > 0, got \"" + v + "\"");
      overrides.push_back("render.time_limit=" + v);
      timeGiven = true;
    } else if (a == "--checkpoint") {
      const auto v = needValue(args, i);
      char* end = nullptr;
      job.checkpointSeconds = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(job.checkpointSeconds > 0) || !std::isfinite(job.checkpointSeconds))
        throw UsageError("option --checkpoint expects a number of seconds > 0, got \"" + v + "\"");
    } else if (a == "--resume")
      job.resume = true;
    else if (a == "--memory-limit")
      overrides.push_back("render.memory_limit=" + needValue(args, i));
    else if (a == "--frames")
      frameSpec = needValue(args, i);
    else if (a == "--skip-existing")
      skipExisting = true;
    else if (a == "--passes")
      job.passes = true;
    else if (a == "-q" || a == "--quiet")
      verbosity = 0;
    else if (a == "-v" || a == "--verbose")
      verbosity = 2;
    else if (!a.empty() && a[0] == '-')
      throw UsageError("unknown option " + a + " (see murk render --help)");
    else if (job.scenePath.empty())
      job.scenePath = a;
    else
      throw UsageError("unexpected argument \"" + a + "\"");
  }
  if (sppGiven && timeGiven)
    throw UsageError(
        "murk render: --time and --spp are exclusive: drop --spp to render for a time budget "
        "(render.spp is then the samples of each pass), or drop --time for a fixed number of samples");
  if (job.scenePath.empty()) throw UsageError("murk render: no scene file given (see murk render --help)");
  if (job.output.empty()) throw UsageError("murk render: no output given; use -o OUT.exr");
  if (!job.statsJson.empty()) {  // before the work, not after it
    const std::filesystem::path dir = std::filesystem::path(job.statsJson).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      fail(job.statsJson, ": output folder \"", dir.string(), "\" does not exist");
  }

  return true;
}

// --frames: every frame rendered in turn; a bad frame is reported and the
// others still render.
int renderSequence(const SceneDesc& desc, const RenderJob& job, const std::string& frameSpec, bool skipExisting) {
  std::vector<int> frames;
  try {
    frames = parseFrameList(frameSpec);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  if (frames.size() > 1 && !hasFramePattern(job.output))
    throw UsageError("--frames with more than one frame needs a frame pattern (#### or %04d) in -o, got \"" +
                     job.output + "\"");
  if (frames.size() > 1 && !job.statsJson.empty() && !hasFramePattern(job.statsJson))
    throw UsageError("--frames with more than one frame needs a frame pattern (#### or %04d) in --stats-json, got \"" +
                     job.statsJson + "\"");
  std::vector<std::string> failed;
  int rendered = 0, skipped = 0;
  for (int f : frames) {
    const std::string out = substituteFrame(job.output, f);
    if (skipExisting && keepExisting(out)) {
      ++skipped;
      if (verbosity > 1) logLine(strCat("frame ", f, ": skipping ", out, ": it exists"));
      continue;
    }
    SceneDesc fd = desc;
    for (MediumDesc& m : fd.media) m.file = substituteFrame(m.file, f);
    for (ShapeDesc& sh : fd.shapes) sh.file = substituteFrame(sh.file, f);
    try {
      renderFrame(fd, job, out, job.preview.empty() ? "" : substituteFrame(job.preview, f),
                  job.statsJson.empty() ? "" : substituteFrame(job.statsJson, f));
      ++rendered;
    } catch (const Interrupted&) {
      throw;  // a signal stops the sequence
    } catch (const std::exception& e) {
      std::fprintf(stderr, "murk: error: frame %d: %s\n", f, e.what());
      failed.push_back(std::to_string(f));
    }
  }
  std::string list;
  for (const auto& f : failed) list += (list.empty() ? "" : ", ") + f;
  if (verbosity > 0 || !failed.empty())
    std::fprintf(stderr, "murk: %d frame%s rendered, %d skipped, %zu failed%s%s\n", rendered, rendered == 1 ? "" : "s",
                 skipped, failed.size(), failed.empty() ? "" : ": ", list.c_str());
  return failed.empty() ? 0 : kExitError;
}

int cmdRender(const std::vector<std::string>& args) {
  for (const auto& a : args)
    if (a == "--scheduler") return forwardToCluster(args);
  if (const int rc = forwardUsdRender(args); rc >= 0) return rc;
  RenderArgs r;
  if (!parseRenderArgs(args, &r)) return 0;
  const RenderJob& job = r.job;
  const SceneDesc desc = loadSceneFile(job.scenePath, r.overrides);
  if (!r.frameSpec.empty()) return renderSequence(desc, job, r.frameSpec, r.skipExisting);
  if (r.skipExisting && keepExisting(job.output)) {
    logLine(strCat("skipping ", job.output, ": it exists"));
    return 0;
  }
  renderFrame(desc, job, job.output, job.preview, job.statsJson);
  return 0;
}

int cmdInfo(const std::vector<std::string>& args) {
  std::string path;
  for (const auto& a : args) {
    if (a == "-h" || a == "--help") {
      std::fputs(kInfoHelp, stdout);
      return 0;
    }
    if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a);
    if (!path.empty()) throw UsageError("murk info takes one file");
    path = a;
  }
  if (path.empty()) throw UsageError("murk info: no file given");
  const auto grids = inspectVdbFile(path);
  std::printf("%s: %zu grid%s\n", path.c_str(), grids.size(), grids.size() == 1 ? "" : "s");
  for (const auto& g : grids) {
    std::printf("  %s\n", g.name.c_str());
    std::printf("    type          %s (%s)\n", g.type.c_str(), g.gridClass.c_str());
    std::printf("    active voxels %llu\n", (unsigned long long)g.activeVoxels);
    if (g.activeVoxels) {
      std::printf("    index bbox    [%lld, %lld, %lld] .. [%lld, %lld, %lld]\n", (long long)g.indexMin[0],
                  (long long)g.indexMin[1], (long long)g.indexMin[2], (long long)g.indexMax[0],
                  (long long)g.indexMax[1], (long long)g.indexMax[2]);
      std::printf("    world bbox    [%g, %g, %g] .. [%g, %g, %g]\n", g.worldMin.x, g.worldMin.y, g.worldMin.z,
                  g.worldMax.x, g.worldMax.y, g.worldMax.z);
    }
    std::printf("    voxel size    %g %g %g\n", g.voxelSize.x, g.voxelSize.y, g.voxelSize.z);
    if (g.hasRange) std::printf("    values        [%g, %g], background %g\n", g.minValue, g.maxValue, g.background);
    if (g.hasMagnitude)
      std::printf("    magnitude     [%g, %g], background |v| %g\n", g.minMagnitude, g.maxMagnitude, g.background);
    std::printf("    memory        %s\n", humanBytes(double(g.memoryBytes)).c_str());
  }
  return 0;
}

const char* kReferenceHelp =
    "usage: murk reference SCENE.json [-o OUT.exr] [--spp N] [--cache DIR] [--threads N] [--set K=V ...] [-q]\n"
    "\n"
    "Renders a converged image with the unbiased path tracer, as two independent\n"
    "halves (different seeds) averaged, and estimates its own noise from them:\n"
    "noise_rmse = RMS over pixels and channels of (A - B) / 2, the standard error\n"
    "of the average. The EXR keeps (A - B) / 2 per pixel as its \"noise\" layer,\n"
    "which `murk compare` subtracts (rmse/relmse_noise_corrected). Results are\n"
    "cached in DIR (default ~/.cache/murk/references), keyed by the effective\n"
    "scene, the spp and murk's version; a cached reference is reused (entries\n"
    "without the noise layer are rendered again). Prints the reference path and\n"
    "noise as JSON on stdout.\n";

int cmdReference(const std::vector<std::string>& args) {
  std::string scenePath, output, cacheDir;
  std::vector<std::string> overrides;
  int threads = 0;
  long long spp = 1024;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kReferenceHelp, stdout);
      return 0;
    } else if (a == "-o" || a == "--output")
      output = needValue(args, i);
    else if (a == "--spp") {
      spp = parseInt(a, needValue(args, i));
      if (spp < 2) throw UsageError("--spp must be >= 2");
    } else if (a == "--cache")
      cacheDir = needValue(args, i);
    else if (a == "--threads")
      threads = parseThreads(a, needValue(args, i));
    else if (a == "--set")
      overrides.push_back(needValue(args, i));
    else if (a == "-q" || a == "--quiet")
      verbosity = 0;
    else if (!a.empty() && a[0] == '-')
      throw UsageError("unknown option " + a + " (see murk reference --help)");
    else if (scenePath.empty())
      scenePath = a;
    else
      throw UsageError("unexpected argument \"" + a + "\"");
  }
  if (scenePath.empty()) throw UsageError("murk reference: no scene file given");
  ReferenceOptions opt;
  opt.spp = spp;
  opt.threads = threads;
  opt.cacheDir = cacheDir;
  opt.output = output;
  opt.progress = verbosity > 0 && isatty(STDERR_FILENO);
  const ReferenceResult r = renderReference(scenePath, overrides, opt);
  std::printf("{\"reference\": \"%s\", \"cached\": %s, \"spp\": %lld, \"noise_rmse\": %s}\n",
              jsonEscape(r.path).c_str(), r.hit ? "true" : "false", r.spp, r.noiseRmseText.c_str());
  return 0;
}

const char* kCompareHelp =
    "usage: murk compare A.exr B.exr [--json] [--heatmap OUT.png] [--no-flip]\n"
    "\n"
    "Error of image A against the reference B: RMSE, relative MSE (mean of\n"
    "(a-b)^2 / (b^2 + 0.01) over pixels and channels), mean absolute error, and\n"
    "SSIM of the luminance (clamped to [0,1]), and FLIP (HDR-FLIP, mean over pixels,\n"
    "0 = identical) where Python has the flip-evaluator package (through\n"
    "python -m murk.flip; MURK_PYTHON picks the interpreter; --no-flip skips it).\n"
    "When B is a `murk reference` (it has a \"noise\" layer), its own variance is\n"
    "also subtracted pixel by pixel: rmse_noise_corrected and\n"
    "relmse_noise_corrected estimate the error against the converged image (null\n"
    "otherwise; the corrected relMSE can be slightly negative by noise).\n"
    "--json prints one JSON object (\"flip\": null when FLIP is unavailable).\n"
    "--heatmap writes the per-pixel relative error |a-b|/(|b|+0.01) (viridis, 0 to\n"
    "its 99th percentile, which the colour bar is labelled with).\n";

int cmdCompare(const std::vector<std::string>& args) {
  std::vector<std::string> files;
  bool json = false, noFlip = false;
  std::string heatmap;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kCompareHelp, stdout);
      return 0;
    } else if (a == "--json")
      json = true;
    else if (a == "--heatmap")
      heatmap = needValue(args, i);
    else if (a == "--no-flip")
      noFlip = true;
    else if (!a.empty() && a[0] == '-')
      throw UsageError("unknown option " + a + " (see murk compare --help)");
    else
      files.push_back(a);
  }
  if (files.size() != 2) throw UsageError("murk compare needs two images: A.exr B.exr");
  const Image a = readImage(files[0]), b = readImage(files[1]);
  const ImageMetrics m = compareImages(a, b, files[0], files[1]);
  const double heatMax = heatmap.empty() ? 0 : writeErrorHeatmap(a, b, heatmap);
  // Sizes and channels were checked above, so FLIP only sees valid pairs.
  double flip = 0;
  std::string flipWhy = "skipped (--no-flip)";
  const bool hasFlip = !noFlip && computeFlip(files[0], files[1], &flip, &flipWhy);
  // B's per-pixel noise layer (murk reference) subtracted: null without one.
  char noiseJson[160] = "\"rmse_noise_corrected\": null, \"relmse_noise_corrected\": null";
  if (m.noiseCorrected)
    std::snprintf(noiseJson, sizeof noiseJson, "\"rmse_noise_corrected\": %.9g, \"relmse_noise_corrected\": %.9g",
                  m.rmseNoiseCorrected, m.relMSENoiseCorrected);
  if (json) {
    char flipNum[64];
    std::snprintf(flipNum, sizeof flipNum, "\"flip\": %.9g", flip);
    const std::string flipJson =
        hasFlip ? flipNum : "\"flip\": null, \"flip_unavailable\": \"" + jsonEscape(flipWhy) + "\"";
    std::printf(
        "{\"a\": \"%s\", \"b\": \"%s\", \"width\": %d, \"height\": %d, \"rmse\": %.9g, \"relmse\": %.9g, "
        "\"mae\": %.9g, \"ssim\": %.9g, %s, \"mean_a\": %.9g, \"mean_b\": %.9g, \"nonfinite_a\": %ld, "
        "\"nonfinite_b\": %ld, \"heatmap_max\": %.9g, %s}\n",
        jsonEscape(files[0]).c_str(), jsonEscape(files[1]).c_str(), a.width, a.height, m.rmse, m.relMSE, m.mae, m.ssim,
        flipJson.c_str(), m.meanA, m.meanB, m.nonFiniteA, m.nonFiniteB, heatMax, noiseJson);
  } else {
    std::printf("%s against %s (%dx%d)\n  rmse    %.6g\n  relmse  %.6g\n  mae     %.6g\n  ssim    %.6f\n",
                files[0].c_str(), files[1].c_str(), a.width, a.height, m.rmse, m.relMSE, m.mae, m.ssim);
    if (hasFlip)
      std::printf("  flip    %.6f\n", flip);
    else
      std::printf("  FLIP: unavailable: %s\n", flipWhy.c_str());
    if (m.noiseCorrected)
      std::printf("  B's noise subtracted: rmse %.6g, relmse %.6g\n", m.rmseNoiseCorrected, m.relMSENoiseCorrected);
    std::printf("  means   %.6g vs %.6g\n", m.meanA, m.meanB);
    if (m.nonFiniteA || m.nonFiniteB)
      std::printf("  non-finite values: %ld in A, %ld in B\n", m.nonFiniteA, m.nonFiniteB);
    if (!heatmap.empty()) std::printf("  heatmap %s (scale 0 .. %.3g)\n", heatmap.c_str(), heatMax);
  }
  return 0;
}

// gen-fireball and gen-cloud: OUT.vdb [--resolution N] [--seed S], a grid
// 2 units wide. Returns false when --help was printed.
template <class Params>
bool parseGenArgs(const std::vector<std::string>& args, const char* command, const char* help, int maxResolution,
                  std::string* path, Params* p) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(help, stdout);
      return false;
    } else if (a == "--resolution") {
      p->resolution = int(parseInt(a, needValue(args, i)));
      if (p->resolution < 4 || p->resolution > maxResolution)
        throw UsageError(strCat("--resolution must be in [4, ", maxResolution, "]"));
      p->voxelSize = 2.0 / p->resolution;
    } else if (a == "--seed")
      p->seed = uint64_t(parseInt(a, needValue(args, i)));
    else if (!a.empty() && a[0] == '-')
      throw UsageError("unknown option " + a);
    else
      *path = a;
  }
  if (path->empty()) throw UsageError(strCat("murk ", command, ": no output file given"));
  return true;
}

constexpr const char* kGenFireballHelp =
    "usage: murk gen-fireball OUT.vdb [--resolution N] [--seed S]\n\nWrites a deterministic fireball "
    "about 2 wide at the origin: float grids density, temperature (0..1), flame (0..1) and a vec3 grid "
    "vel (units/s). Default resolution 96.\n";

int cmdGenFireball(const std::vector<std::string>& args) {
  std::string path;
  FireballParams p;
  if (!parseGenArgs(args, "gen-fireball", kGenFireballHelp, 1024, &path, &p)) return 0;
  const uint64_t active = writeFireballVdb(path, p);
  logLine(strCat("wrote ", path, ": ", active, " active density voxels"));
  return 0;
}

int cmdGenCloud(const std::vector<std::string>& args) {
  std::string path;
  CloudParams p;
  if (!parseGenArgs(args, "gen-cloud", kGenHelp, 2048, &path, &p)) return 0;
  const uint64_t active = writeCloudVdb(path, p);
  logLine(strCat("wrote ", path, ": ", active, " active voxels"));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.empty() || args[0] == "-h" || args[0] == "--help" || args[0] == "help") {
      std::fputs(kMainHelp, args.empty() ? stderr : stdout);
      return args.empty() ? kExitUsage : 0;
    }
    if (args[0] == "--version") {
      std::printf("murk %s\n", MURK_VERSION);
      return 0;
    }
    const std::string cmd = args[0];
    const std::vector<std::string> rest(args.begin() + 1, args.end());
    if (cmd == "render") return cmdRender(rest);
    if (cmd == "info") return cmdInfo(rest);
    if (cmd == "gen-cloud") return cmdGenCloud(rest);
    if (cmd == "gen-fireball") return cmdGenFireball(rest);
    if (cmd == "compare") return cmdCompare(rest);
    if (cmd == "reference") return cmdReference(rest);
    if (cmd == "sweep") return forwardToPython("murk.sweep", rest, " and matplotlib");
    if (cmd == "stability") return forwardToPython("murk.stability", rest, " and matplotlib");
    if (cmd == "preview") return forwardToPython("murk.preview", rest, " and numpy");
    if (cmd == "convert") return forwardToPython("murk.usd", withFirst("convert", rest), " and usd-core (pxr)");
    throw UsageError("unknown command \"" + cmd + "\" (see murk --help)");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "murk: %s\n", e.what());
    return kExitUsage;
  } catch (const Interrupted& e) {
    const int sig = interruptSignal();
    std::fprintf(stderr, "murk: interrupted by %s; the output was not written\n",
                 sig == SIGTERM ? "SIGTERM" : "SIGINT");
    return 128 + (sig ? sig : SIGINT);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "murk: error: %s\n", e.what());
    return kExitError;
  }
}
