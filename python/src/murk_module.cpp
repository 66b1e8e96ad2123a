// murk._murk: the Python binding of murk_lib (pybind11). One export function
// per subsystem: errors, scene, render, image, vdb. numpy in and out.
//
// The Python package python/murk/__init__.py re-exports everything here and
// adds murk.Medium (pure Python, on top of write_vdb).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "image/image.h"
#include "image/image_check.h"
#include "image/metrics.h"
#include "integrators/integrator.h"
#include "media/vdb_medium.h"
#include "render/metadata.h"
#include "render/reference.h"
#include "render/renderer.h"
#include "scene/scene_desc.h"
#include "world/scene.h"

namespace py = pybind11;
using namespace murk;

namespace {

// ---------------------------------------------------------------------------
// Errors

// Thrown by the binding where a murk::Error comes from scene parsing or
// validation; becomes murk.SceneError (a murk.Error and a ValueError).
struct SceneErrorCpp : std::runtime_error {
  using std::runtime_error::runtime_error;
};

PyObject* gMurkError = nullptr;   // murk.Error(RuntimeError)
PyObject* gSceneError = nullptr;  // murk.SceneError(murk.Error, ValueError)

void exportErrors(py::module_& m) {
  gMurkError =
      PyErr_NewExceptionWithDoc("murk.Error",
                                "Any error reported by murk's C++ library (bad input file, failed render, I/O). "
                                "The message is the library's, naming the file, JSON path, grid or voxel.",
                                PyExc_RuntimeError, nullptr);
  py::tuple bases = py::make_tuple(py::handle(gMurkError), py::handle(PyExc_ValueError));
  gSceneError =
      PyErr_NewExceptionWithDoc("murk.SceneError",
                                "An invalid scene: bad JSON, an unknown key, a wrong value. The message names the "
                                "source and the JSON path (e.g. 'render.spp'). Subclass of murk.Error and ValueError.",
                                bases.ptr(), nullptr);
  m.attr("Error") = py::handle(gMurkError);
  m.attr("SceneError") = py::handle(gSceneError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const SceneErrorCpp& e) {
      PyErr_SetString(gSceneError, e.what());
    } catch (const murk::Error& e) {
      PyErr_SetString(gMurkError, e.what());
    }
  });
}

// Runs f, turning murk::Error into SceneErrorCpp (scene parsing/validation).
template <typename F>
auto sceneCall(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const murk::Error& e) {
    throw SceneErrorCpp(e.what());
  }
}

// json.dumps(value) with numpy scalars/arrays (.tolist()) and os.PathLike accepted.
std::string toJson(const py::handle& value) {
  py::module_ json = py::module_::import("json");
  py::cpp_function fallback([](py::object o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();
    if (py::hasattr(o, "__fspath__")) return o.attr("__fspath__")();
    throw py::type_error("murk: value of type " + std::string(py::str(o.get_type().attr("__name__"))) +
                         " is not JSON-serialisable");
  });
  return py::cast<std::string>(json.attr("dumps")(value, py::arg("default") = fallback, py::arg("allow_nan") = false));
}

py::object fromJson(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

std::string fsPath(const py::handle& p) { return py::cast<std::string>(py::module_::import("os").attr("fspath")(p)); }

// ---------------------------------------------------------------------------
// Scene

struct PyScene {
  SceneDesc desc;

  static PyScene load(const py::object& path, const py::object& overrides) {
    std::vector<std::string> ov;
    if (!overrides.is_none()) {
      if (py::isinstance<py::dict>(overrides)) {
        for (auto kv : py::cast<py::dict>(overrides))
          ov.push_back(py::cast<std::string>(py::str(kv.first)) + "=" + toJson(kv.second));
      } else if (py::isinstance<py::str>(overrides)) {
        throw py::type_error("overrides must be a list of \"dotted.key=JSONVALUE\" strings or a dict");
      } else {
        for (auto o : overrides) ov.push_back(py::cast<std::string>(o));
      }
    }
    const std::string p = fsPath(path);
    return PyScene{sceneCall([&] { return loadSceneFile(p, ov); })};
  }

  static PyScene fromDict(const py::object& d, const py::object& baseDir, const std::string& name) {
    if (!py::isinstance<py::dict>(d)) throw py::type_error("Scene.from_dict expects a dict");
    const std::string text = toJson(d);
    std::error_code ec;
    std::string base = std::filesystem::absolute(fsPath(baseDir), ec).lexically_normal().string();
    if (base.size() > 1 && base.back() == '/') base.pop_back();
    return PyScene{sceneCall([&] { return parseSceneText(text, name, base); })};
  }

  void set(const std::string& key, const py::object& value) {
    if (key.empty() || key.find('=') != std::string::npos)
      throw SceneErrorCpp("Scene.set: expected a dotted key such as \"render.spp\", got \"" + key + "\"");
    const std::string ov = key + "=" + toJson(value);
    desc = sceneCall([&] { return parseSceneText(desc.effectiveJson, desc.sourceName, desc.baseDir, {ov}); });
  }
};

void exportScene(py::module_& m) {
  py::class_<PyScene>(m, "Scene", R"doc(
A validated scene description (the JSON scene format of docs/scene-format.md).

Create one with Scene.load(path) or Scene.from_dict(d); change it with
scene.set("dotted.key", value). Every change is re-validated: an invalid
scene raises murk.SceneError naming the JSON path, and leaves the scene
unchanged. Files (VDB, OBJ) are opened only when rendering.
)doc")
      .def_static("load", &PyScene::load, py::arg("path"), py::arg("overrides") = py::none(),
                  R"doc(
Load and validate a scene file.

overrides: like the CLI's --set; either a list of "dotted.key=VALUE" strings
(VALUE parsed as JSON, else taken as a string) or a dict {dotted.key: value}
whose values are any JSON-serialisable Python objects. Relative paths in the
scene resolve against the file's folder. Raises murk.SceneError.
)doc")
      .def_static("from_dict", &PyScene::fromDict, py::arg("d"), py::arg("base_dir") = ".", py::arg("name") = "<dict>",
                  R"doc(
Build a scene from a dict with the scene file's structure (serialised with
json, then validated exactly like a file). Relative paths resolve against
base_dir; name is used in error messages. Raises murk.SceneError.
)doc")
      .def("set", &PyScene::set, py::arg("key"), py::arg("value"), R"doc(
Set one setting by dotted path, e.g. scene.set("render.spp", 64) or
scene.set("media.0.sigma_s", [1, 2, 3]) (array indices as numbers). value is
any JSON-serialisable object (numpy scalars and arrays are accepted). The
scene is re-validated; on error murk.SceneError (a ValueError) names the JSON
path and the scene is left unchanged.
)doc")
      .def(
          "to_dict", [](const PyScene& s) { return fromJson(s.desc.effectiveJson); },
          "The effective scene (after overrides and set()) as a dict; Scene.from_dict(s.to_dict(), s.base_dir) "
          "gives the same scene.")
      .def(
          "to_json", [](const PyScene& s) { return s.desc.effectiveJson; },
          "The effective scene as compact JSON text (what the EXR header stores as murk:scene).")
      .def(
          "copy", [](const PyScene& s) { return PyScene(s); }, "An independent copy.")
      .def("__copy__", [](const PyScene& s) { return PyScene(s); })
      .def(
          "__deepcopy__", [](const PyScene& s, py::object) { return PyScene(s); }, py::arg("memo"))
      .def_property(
          "resolution", [](const PyScene& s) { return py::make_tuple(s.desc.camera.width, s.desc.camera.height); },
          [](PyScene& s, const py::object& wh) { s.set("camera.resolution", wh); },
          "(width, height) in pixels; setting it sets camera.resolution.")
      .def_property(
          "spp", [](const PyScene& s) { return s.desc.render.spp; },
          [](PyScene& s, const py::object& v) { s.set("render.spp", v); }, "Samples per pixel (render.spp).")
      .def_property(
          "integrator", [](const PyScene& s) { return s.desc.render.integrator; },
          [](PyScene& s, const py::object& v) { s.set("render.integrator", v); },
          "\"path\" or \"photon\" (render.integrator).")
      .def_property(
          "seed", [](const PyScene& s) { return s.desc.render.seed; },
          [](PyScene& s, const py::object& v) { s.set("render.seed", v); }, "Random seed (render.seed).")
      .def_property_readonly(
          "source", [](const PyScene& s) { return s.desc.sourceName; },
          "The file name (or '<dict>') used in error messages.")
      .def_property_readonly(
          "base_dir", [](const PyScene& s) { return s.desc.baseDir; },
          "Folder that relative file paths resolve against.")
      .def("__repr__", [](const PyScene& s) {
        return strCat("<murk.Scene ", s.desc.sourceName, " ", s.desc.camera.width, "x", s.desc.camera.height, " ",
                      s.desc.render.integrator, " ", s.desc.render.spp, " spp, seed ", s.desc.render.seed, ">");
      });
}

// ---------------------------------------------------------------------------
// Image helpers

py::array_t<float> rgbArray(const Image& img) {
  py::array_t<float> a({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(3)});
  std::memcpy(a.mutable_data(), img.rgb.data(), img.rgb.size() * sizeof(float));
  return a;
}

py::object alphaArray(const Image& img) {
  if (img.alpha.empty()) return py::none();
  py::array_t<float> a({py::ssize_t(img.height), py::ssize_t(img.width)});
  std::memcpy(a.mutable_data(), img.alpha.data(), img.alpha.size() * sizeof(float));
  return std::move(a);
}

// ---------------------------------------------------------------------------
// Render

struct PyRenderResult {
  py::object beauty, alpha, passes, stats, settings, metadata;
  std::string statsJson;
};

// The statistics as the EXR header's murk:stats:* attributes hold them
// (Statistics::flat(): the same keys and the same text), as Python numbers.
py::dict statsDict(const Statistics& stats) {
  py::dict d;
  for (const Statistics::Entry& e : stats.flat()) {
    if (e.integer)
      d[py::str(e.key)] = py::int_(static_cast<unsigned long long>(std::stoull(e.text)));
    else
      d[py::str(e.key)] = py::float_(std::stod(e.text));
  }
  return d;
}

// Runs job() (which renders with `cancel` as RenderOptions::cancel) on a
// worker thread with the GIL released, so this thread can watch for Ctrl-C:
// a Python signal handler that raises sets cancel, and the error
// (KeyboardInterrupt) is raised once the worker stopped. murk::Interrupted
// from the job becomes KeyboardInterrupt; other errors are rethrown.
template <typename Job>
void runInterruptible(std::atomic<bool>& cancel, const Job& job) {
  std::exception_ptr error;
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  bool interrupted = false;  // a Python signal handler raised (Ctrl-C)
  {
    py::gil_scoped_release release;
    std::thread worker([&] {
      try {
        job();
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mu);
      done = true;
      cv.notify_all();
    });
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mu);
        if (cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) break;
      }
      if (!interrupted) {
        py::gil_scoped_acquire acquire;
        if (PyErr_CheckSignals() != 0) {
          // The error (KeyboardInterrupt) stays set on this thread state;
          // it is raised after the worker stopped.
          interrupted = true;
          cancel = true;
        }
      }
    }
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  if (error) {
    try {
      std::rethrow_exception(error);
    } catch (const Interrupted&) {
      PyErr_SetNone(PyExc_KeyboardInterrupt);
      throw py::error_already_set();
    }
  }
}

// result.passes: beauty, alpha and the image's layers (passes=True).
py::dict passArrays(const Image& image, const py::object& beauty, const py::object& alpha) {
  py::dict passDict;
  passDict["beauty"] = beauty;
  passDict["alpha"] = alpha;
  for (const ImageLayer& l : image.layers) {
    std::vector<py::ssize_t> shape = {image.height, image.width};
    if (l.channels > 1) shape.push_back(l.channels);
    py::array_t<float> a(shape);
    std::memcpy(a.mutable_data(), l.data.data(), l.data.size() * sizeof(float));
    passDict[py::str(l.name)] = a;
  }
  return passDict;
}

// result.settings from the header's murk:settings JSON. The integrator
// reports its settings as text; numbers and booleans become Python numbers
// and bools (other values stay strings).
py::dict settingsDict(const std::string& settingsJson) {
  py::dict settingsDict = fromJson(settingsJson);
  py::module_ json = py::module_::import("json");
  for (auto kv : settingsDict) {
    if (!py::isinstance<py::str>(kv.second)) continue;
    const std::string v = py::cast<std::string>(kv.second);
    if (v.empty()) continue;
    try {
      py::object parsed = json.attr("loads")(v);
      if (py::isinstance<py::bool_>(parsed) || py::isinstance<py::int_>(parsed) || py::isinstance<py::float_>(parsed))
        settingsDict[kv.first] = parsed;
    } catch (const py::error_already_set&) {}
  }
  return settingsDict;
}

PyRenderResult doRender(const PyScene& scene, int threads, bool progress, bool passes, py::object crop) {
  if (threads < 0) throw py::value_error("threads must be >= 0 (0 = all cores)");
  const SceneDesc desc = scene.desc;
  int cropBox[4] = {0, 0, -1, -1};
  if (!crop.is_none()) {
    const auto c = crop.cast<std::vector<int>>();
    if (c.size() != 4) throw py::value_error("crop must be (x0, y0, x1, y1)");
    for (int i = 0; i < 4; ++i) cropBox[i] = c[size_t(i)];
  }
  std::atomic<bool> cancel{false};
  RenderResult res;
  // The whole job (opening files, photon maps, camera pass) runs on the worker.
  runInterruptible(cancel, [&] {
    const auto scn = buildScene(desc);
    auto integrator = makeIntegrator(*scn);
    RenderOptions opt;
    opt.threads = threads;
    opt.progress = progress;
    opt.cancel = &cancel;
    opt.passes = passes;
    for (int i = 0; i < 4; ++i) opt.crop[i] = cropBox[i];
    res = render(*scn, *integrator, opt);
  });

  PyRenderResult r;
  r.beauty = rgbArray(res.image);
  r.alpha = alphaArray(res.image);
  r.passes = passArrays(res.image, r.beauty, r.alpha);
  r.stats = statsDict(res.stats);
  r.statsJson = res.stats.json();
  const auto meta = renderMetadata(desc, res, desc.sourceName);
  r.settings = settingsDict(meta.at("murk:settings"));
  py::dict md;
  for (const auto& [k, v] : meta) md[py::str(k)] = v;
  r.metadata = md;
  return r;
}

void writeExr(const py::object& path, const py::object& rgb, const py::object& alpha, const py::object& metadata);

void exportRender(py::module_& m) {
  py::class_<PyRenderResult>(m, "RenderResult", R"doc(
The outcome of murk.render().

beauty:   float32 array (H, W, 3), linear RGB, row 0 at the top.
alpha:    float32 array (H, W): 1 on surfaces, else 1 - transmittance.
passes:   dict of named arrays: "beauty", "alpha", and with render(passes=True)
          the six radiance passes and "depth".
stats:    dict of every statistic (samples, rays, render_seconds, photons.emitted,
          ...): the EXR header's murk:stats:* attributes as numbers (a
          distribution such as march_steps gives march_steps_count, _mean,
          _min, _max, _sum). docs/statistics.md lists them.
stats_json: the same statistics with kind, unit and description, as the
          JSON text `murk render --stats-json` writes.
settings: dict of every setting that shaped the image (integrator, spp,
          max_depth, seed, resolution and the integrator's effective settings).
metadata: dict of str, the EXR header the murk CLI writes for this render.
)doc")
      .def_readonly("beauty", &PyRenderResult::beauty, "float32 (H, W, 3) linear RGB, row 0 at the top.")
      .def_readonly("alpha", &PyRenderResult::alpha, "float32 (H, W).")
      .def_readonly("passes", &PyRenderResult::passes,
                    "dict name -> array: 'beauty', 'alpha' (+ passes and 'depth' with passes=True).")
      .def_readonly("stats", &PyRenderResult::stats,
                    "Render statistics (dict name -> number; the EXR header's murk:stats:*).")
      .def_readonly("stats_json", &PyRenderResult::statsJson,
                    "The statistics with kind, unit and description: the text murk render --stats-json writes.")
      .def_readonly("settings", &PyRenderResult::settings, "Effective settings (dict).")
      .def_readonly("metadata", &PyRenderResult::metadata,
                    "The murk:* EXR header attributes the CLI writes (dict of str).")
      .def(
          "write_exr",
          [](const PyRenderResult& r, const py::object& path) { writeExr(path, r.beauty, r.alpha, r.metadata); },
          py::arg("path"),
          "Write beauty + alpha with the CLI's metadata as a linear float RGBA EXR (atomically); "
          "same as murk.write_exr(path, r.beauty, r.alpha, r.metadata).")
      .def("__repr__", [](const PyRenderResult& r) {
        const auto shape = py::cast<py::array>(r.beauty).request().shape;
        return strCat("<murk.RenderResult ", shape[1], "x", shape[0], ">");
      });

  m.def("render", &doRender, py::arg("scene"), py::arg("threads") = 0, py::arg("progress") = false,
        py::arg("passes") = false, py::arg("crop") = py::none(),
        R"doc(
Render a scene; returns a murk.RenderResult.

threads: worker threads (0 = all cores); the image does not depend on it.
progress: draw a progress bar on stderr.
passes: also fill result.passes with emission, volume_direct, volume_indirect,
  surface_direct, surface_indirect, caustics (H, W, 3; they sum to the beauty)
  and depth (H, W).
crop: (x0, y0, x1, y1): render only those pixels (the rest are 0); the
  pixels are the same as in a full render, so crops assemble exactly.

The same scene and seed give exactly the pixels `murk render` writes. The GIL
is released while rendering; Ctrl-C (SIGINT) stops the render within a pixel
and raises KeyboardInterrupt. Errors (missing VDB, ...) raise murk.Error.
)doc");
}

// ---------------------------------------------------------------------------
// Image files

void writeExr(const py::object& path, const py::object& rgbObj, const py::object& alphaObj,
              const py::object& metadata) {
  using FArr = py::array_t<float, py::array::c_style | py::array::forcecast>;
  const FArr rgb = FArr::ensure(rgbObj);
  if (!rgb || rgb.ndim() != 3 || rgb.shape(2) != 3)
    throw py::value_error("write_exr: rgb must be an array of shape (H, W, 3)");
  Image img;
  img.height = int(rgb.shape(0));
  img.width = int(rgb.shape(1));
  img.rgb.assign(rgb.data(), rgb.data() + rgb.size());
  if (!alphaObj.is_none()) {
    const FArr a = FArr::ensure(alphaObj);
    if (!a || a.ndim() != 2 || a.shape(0) != img.height || a.shape(1) != img.width)
      throw py::value_error("write_exr: alpha must be an array of shape (H, W) matching rgb");
    img.alpha.assign(a.data(), a.data() + a.size());
  }
  std::map<std::string, std::string> meta;
  if (!metadata.is_none()) {
    for (auto kv : py::cast<py::dict>(metadata)) {
      const std::string k = py::cast<std::string>(py::str(kv.first));
      meta[k] = py::isinstance<py::str>(kv.second) ? py::cast<std::string>(kv.second) : toJson(kv.second);
    }
  }
  const std::string p = fsPath(path);
  py::gil_scoped_release release;
  writeImage(p, img, meta);
}

py::tuple readExr(const py::object& path) {
  const std::string p = fsPath(path);
  std::map<std::string, std::string> meta;
  Image img;
  {
    py::gil_scoped_release release;
    img = readImage(p, &meta);
  }
  py::dict md;
  for (const auto& [k, v] : meta) md[py::str(k)] = v;
  return py::make_tuple(rgbArray(img), alphaArray(img), md);
}

// The metrics of `murk compare`, in-process (the sweep compares hundreds of runs).
py::dict compareExr(const py::object& a, const py::object& b) {
  const std::string pa = fsPath(a), pb = fsPath(b);
  ImageMetrics mt;
  int w = 0, h = 0;
  {
    py::gil_scoped_release release;
    const Image ia = readImage(pa), ib = readImage(pb);
    mt = compareImages(ia, ib, pa, pb);
    w = ia.width;
    h = ia.height;
  }
  py::dict d;
  d["width"] = w;
  d["height"] = h;
  d["rmse"] = mt.rmse;
  d["relmse"] = mt.relMSE;
  d["mae"] = mt.mae;
  d["ssim"] = mt.ssim;
  d["mean_a"] = mt.meanA;
  d["mean_b"] = mt.meanB;
  d["nonfinite_a"] = mt.nonFiniteA;
  d["nonfinite_b"] = mt.nonFiniteB;
  d["rmse_noise_corrected"] = mt.noiseCorrected ? py::object(py::float_(mt.rmseNoiseCorrected)) : py::none();
  d["relmse_noise_corrected"] = mt.noiseCorrected ? py::object(py::float_(mt.relMSENoiseCorrected)) : py::none();
  return d;
}

void exportImage(py::module_& m) {
  m.def("write_exr", &writeExr, py::arg("path"), py::arg("rgb"), py::arg("alpha") = py::none(),
        py::arg("metadata") = py::none(), R"doc(
Write an image atomically (temporary file, then rename).

rgb: array-like (H, W, 3), converted to float32, row 0 at the top.
alpha: optional (H, W); with it an .exr has 4 channels (RGBA).
metadata: optional dict; keys become EXR string attributes; values that are
not str are stored as JSON text.
A .exr path writes linear float (zip); a .png path writes an sRGB preview
(metadata ignored). Raises murk.Error on failure.
)doc");
  m.def("compare_exr", &compareExr, py::arg("a"), py::arg("b"), R"doc(
Error metrics of image a against the reference b, as `murk compare --json`
computes them (without FLIP): dict with width, height, rmse, relmse
(mean of (a-b)^2 / (b^2 + 0.01)), mae, ssim (luminance), mean_a, mean_b,
nonfinite_a, nonfinite_b; rmse_noise_corrected and relmse_noise_corrected
(b's per-pixel "noise" layer, as murk reference writes it, subtracted; None
without one). Raises murk.Error when sizes differ.
)doc");
  m.def(
      "unfinished_output",
      [](const py::object& path) -> py::object {
        const std::string p = py::str(path);
        std::error_code ec;
        if (!std::filesystem::exists(p, ec)) return py::str("it does not exist");
        std::string why;
        if (imageFileComplete(p, &why)) return py::none();
        return py::str(why);
      },
      py::arg("path"), R"doc(
Why an existing output would not count as done, or None when it does.

None when path reads back as a whole image that is not a progressive
render's checkpoint (murk:checkpoint); else the reason ("it does not
exist", a read error for a truncated or corrupt file, "it is a checkpoint
...") as a short string. This is the test `--skip-existing` makes, in the
CLI, murk.sequence and murk.cluster.
)doc");
  m.def("read_exr", &readExr, py::arg("path"), R"doc(
Read an image (EXR or anything OpenImageIO reads) as linear float.

Returns (rgb float32 (H, W, 3), alpha float32 (H, W) or None, metadata dict
of str -> str with every header attribute, e.g. the murk:* ones the CLI and
RenderResult.write_exr store, plus OpenEXR's own such as 'compression').
)doc");
}

// ---------------------------------------------------------------------------
// VDB

py::tuple vec3(const Vec3& v) { return py::make_tuple(v.x, v.y, v.z); }

py::list vdbInfo(const py::object& path) {
  const std::string p = fsPath(path);
  std::vector<VdbGridInfo> grids;
  {
    py::gil_scoped_release release;
    grids = inspectVdbFile(p);
  }
  py::list out;
  for (const auto& g : grids) {
    py::dict d;
    d["name"] = g.name;
    d["type"] = g.type;
    d["class"] = g.gridClass;
    d["active_voxels"] = g.activeVoxels;
    d["index_min"] = py::make_tuple(g.indexMin[0], g.indexMin[1], g.indexMin[2]);
    d["index_max"] = py::make_tuple(g.indexMax[0], g.indexMax[1], g.indexMax[2]);
    d["world_min"] = vec3(g.worldMin);
    d["world_max"] = vec3(g.worldMax);
    d["voxel_size"] = vec3(g.voxelSize);
    d["value_range"] = g.hasRange ? py::object(py::make_tuple(g.minValue, g.maxValue)) : py::object(py::none());
    d["background"] = g.background;
    d["memory_bytes"] = g.memoryBytes;
    out.append(d);
  }
  return out;
}

void writeVdb(const py::object& path, const py::object& density, double voxelSize, const py::object& origin,
              const std::string& grid, bool half) {
  // Fortran order makes x the fastest index of array[x, y, z], as
  // writeDenseAsVdb expects.
  using FArr = py::array_t<float, py::array::f_style | py::array::forcecast>;
  const FArr a = FArr::ensure(density);
  if (!a || a.ndim() != 3) throw py::value_error("write_vdb: density must be a 3-D array indexed [x, y, z]");
  if (!(voxelSize > 0)) throw py::value_error("write_vdb: voxel_size must be > 0");
  if (grid.empty()) throw py::value_error("write_vdb: grid name must not be empty");
  const auto o = py::cast<std::vector<double>>(origin);
  if (o.size() != 3) throw py::value_error("write_vdb: origin must have 3 components");
  const std::string p = fsPath(path);
  const int nx = int(a.shape(0)), ny = int(a.shape(1)), nz = int(a.shape(2));
  py::gil_scoped_release release;
  writeDenseAsVdb(p, grid, a.data(), nx, ny, nz, voxelSize, Vec3(o[0], o[1], o[2]), half);
}

py::tuple readVdb(const std::string& path, const std::string& grid) {
  DenseGrid d;
  {
    py::gil_scoped_release release;
    d = readVdbDense(path, grid);
  }
  // array[x, y, z], as write_vdb takes it.
  py::array_t<float> a({d.dims[0], d.dims[1], d.dims[2]});
  auto v = a.mutable_unchecked<3>();
  for (int z = 0; z < d.dims[2]; ++z)
    for (int y = 0; y < d.dims[1]; ++y)
      for (int x = 0; x < d.dims[0]; ++x) v(x, y, z) = d.values[(size_t(z) * d.dims[1] + y) * d.dims[0] + x];
  py::array_t<double> m({4, 4});
  auto mm = m.mutable_unchecked<2>();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) mm(i, j) = i < 3 ? d.indexToWorld.m[i][j] : (j == 3 ? 1.0 : 0.0);
  return py::make_tuple(a, py::make_tuple(d.indexMin[0], d.indexMin[1], d.indexMin[2]), m);
}

void exportVdb(py::module_& m) {
  m.def("read_vdb", &readVdb, py::arg("path"), py::arg("grid") = "density", R"doc(
Read a scalar grid (float, double or half on disk) into a dense float32 array.

Returns (density, index_min, index_to_world): density[x, y, z] covers the
grid's active bounding box starting at index index_min (inactive voxels read
0); index_to_world is the 4x4 matrix (column vectors) mapping index
coordinates to world space. Raises murk.Error naming the file and the grids
it has when the grid is missing.
)doc");
  m.def("vdb_info", &vdbInfo, py::arg("path"), R"doc(
List the grids of a VDB file (like `murk info`): one dict per grid with
name, type, class, active_voxels, index_min/index_max (active voxel bbox,
inclusive), world_min/world_max, voxel_size, value_range ((min, max) or
None), background and memory_bytes.
)doc");
  m.def("write_vdb", &writeVdb, py::arg("path"), py::arg("density"), py::arg("voxel_size"),
        py::arg("origin") = py::make_tuple(0.0, 0.0, 0.0), py::arg("grid") = "density", py::arg("half") = false,
        R"doc(
Write a dense 3-D array as a sparse OpenVDB float fog-volume grid.

density: array-like indexed density[x, y, z] (shape (nx, ny, nz)), converted
to float32. Voxel (x, y, z) has its centre at origin + voxel_size * (x, y, z)
in world space. Zeros stay inactive, so only non-zero voxels are stored.
grid: the grid's name; half: store as 16-bit floats on disk. The file
appears atomically. Raises murk.Error / RuntimeError on I/O failure.
)doc");
}

py::dict doReference(const std::string& scene, long long spp, const std::vector<std::string>& overrides, int threads,
                     const std::string& cache, const std::string& output, bool progress) {
  ReferenceOptions opt;
  opt.spp = spp;
  opt.threads = threads;
  opt.cacheDir = cache;
  opt.output = output;
  opt.progress = progress;
  ReferenceResult r;
  {
    py::gil_scoped_release nogil;
    r = renderReference(scene, overrides, opt);
  }
  py::dict d;
  d["reference"] = r.path;
  d["cache_file"] = r.cached;
  d["cached"] = r.hit;
  d["spp"] = r.spp;
  d["noise_rmse"] = r.noiseRmse;
  return d;
}

void exportReference(py::module_& m) {
  m.def("reference", &doReference, py::arg("scene"), py::arg("spp") = 1024,
        py::arg("overrides") = std::vector<std::string>{}, py::arg("threads") = 0, py::arg("cache") = "",
        py::arg("output") = "", py::arg("progress") = false, R"doc(
A converged path-traced reference of a scene file, as `murk reference` makes it
(in this process, no subprocess): two independent halves of spp / 2 samples
(seeds 2s+1, 2s+2) averaged, with noise_rmse = RMS of (A - B) / 2, the
average's standard error. Cached in cache (default ~/.cache/murk/references)
by the effective scene, spp and murk's version. overrides: "KEY=VALUE" as
--set. output: also write the EXR there. Returns a dict: reference (output, or
the cache file), cache_file, cached (it was already there), spp, noise_rmse.
Raises murk.Error naming the scene file and the place. Not interruptible
from Python while it renders.
)doc");
}

}  // namespace

PYBIND11_MODULE(_murk, m) {
  m.doc() = "murk: volumetric renderer for OpenVDB media (compiled extension; use the murk package).";
  m.attr("version") = MURK_VERSION;
  m.attr("__version__") = MURK_VERSION;
  exportErrors(m);
  exportScene(m);
  exportRender(m);
  exportImage(m);
  exportVdb(m);
  exportReference(m);
}
