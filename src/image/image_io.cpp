#include <cstdio>
#include <filesystem>

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include "core/error.h"
#include "image/image.h"
#include "core/interrupt.h"

namespace murk {

namespace fs = std::filesystem;

void writeImage(const std::string& path, const Image& img, const std::map<std::string, std::string>& metadata) {
  std::string ext = fs::path(path).extension().string();
  for (auto& c : ext) c = char(std::tolower(c));
  const bool exr = ext == ".exr";
  if (!exr && ext != ".png") fail(path, ": unsupported output format \"", ext, "\" (use .exr or .png)");
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(dir)) fail(path, ": output folder \"", dir.string(), "\" does not exist");
  const fs::path tmp = dir / strCat(".", target.filename().string(), ".tmp", ::getpid(), ext);

  auto out = OIIO::ImageOutput::create(path);
  if (!out) fail(path, ": cannot create an image writer: ", OIIO::geterror());
  const int base = exr && !img.alpha.empty() ? 4 : 3;
  std::vector<std::string> names = {"R", "G", "B"};
  if (base == 4) names.push_back("A");
  int nc = base;
  if (exr)
    for (const ImageLayer& l : img.layers) {
      if (l.channels == 1) names.push_back(l.name + ".Y");
      else for (const char* c : {".R", ".G", ".B"}) names.push_back(l.name + c);
      nc += l.channels;
    }
  OIIO::ImageSpec spec(img.width, img.height, nc, exr ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  spec.channelnames = names;
  if (base == 4) spec.alpha_channel = 3;
  std::vector<float> data(size_t(img.width) * img.height * nc);
  for (size_t i = 0; i < size_t(img.width) * img.height; ++i) {
    for (int c = 0; c < 3; ++c) {
      const float v = img.rgb[i * 3 + c];
      data[i * nc + c] = exr ? v : linearToSrgb(v);
    }
    if (base == 4) data[i * nc + 3] = img.alpha[i];
    if (!exr) continue;
    int c = base;
    for (const ImageLayer& l : img.layers)
      for (int k = 0; k < l.channels; ++k) data[i * nc + c++] = l.data[i * l.channels + k];
  }
  if (exr) {
    spec.attribute("compression", "zip");
    // The values are linear Rec.709 / sRGB primaries with a D65 white
    // (ITU-R BT.709-6 table 1; CIE 1931 xy): OpenEXR's standard
    // chromaticities attribute (red, green, blue, white) plus a colour-space
    // name (the colour interop ID of OCIO's ACES configs for "Linear Rec.709
    // (sRGB)"), so pipelines using OCIO know what the numbers mean.
    static const float kRec709D65[8] = {0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f};
    spec.attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), kRec709D65);
    spec.attribute("murk:colorspace", kExrColorSpace);
    for (const auto& [k, v] : metadata) spec.attribute(k, v);
  } else {
    spec.attribute("oiio:ColorSpace", "sRGB");
  }
  const PendingOutput pending(tmp.string());  // removed if a signal ends the process now
  if (!out->open(tmp.string(), spec)) fail(path, ": cannot open for writing: ", out->geterror());
  const bool ok = out->write_image(OIIO::TypeDesc::FLOAT, data.data());
  const bool closed = out->close();
  if (!ok || !closed) {
    std::remove(tmp.string().c_str());
    fail(path, ": write failed: ", out->geterror());
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.string().c_str());
    fail(path, ": cannot move the finished image into place: ", ec.message());
  }
}

Image readImage(const std::string& path, std::map<std::string, std::string>* metadata) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) fail(path, ": cannot read image: ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.nchannels < 3) fail(path, ": expected at least 3 channels (RGB), found ", spec.nchannels);
  // A corrupt header must not make us allocate without bound.
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels > 1024 ||
      double(spec.width) * spec.height * spec.nchannels > double(1u << 31))
    fail(path, ": image of ", spec.width, "x", spec.height, " with ", spec.nchannels, " channels is not readable here");
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  std::vector<float> data(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data()))
    fail(path, ": cannot read pixels: ", in->geterror());
  const size_t n = size_t(spec.width) * spec.height;
  img.rgb.resize(n * 3);
  const bool hasAlpha = spec.alpha_channel >= 0 || spec.nchannels >= 4;
  const int ai = spec.alpha_channel >= 0 ? spec.alpha_channel : 3;
  if (hasAlpha) img.alpha.resize(n);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) img.rgb[i * 3 + c] = data[i * spec.nchannels + c];
    if (hasAlpha) img.alpha[i] = data[i * spec.nchannels + ai];
  }
  // Layers "name.R/G/B" or "name.Y" after the beauty channels.
  for (int c = 0; c < spec.nchannels; ++c) {
    const std::string& cn = spec.channelnames[c];
    const size_t dot = cn.rfind('.');
    if (dot == std::string::npos) continue;
    const std::string layer = cn.substr(0, dot), ch = cn.substr(dot + 1);
    if (ch == "Y" || ch == "R") {
      ImageLayer l;
      l.name = layer;
      l.channels = ch == "Y" ? 1 : 3;
      if (c + l.channels > spec.nchannels) continue;
      l.data.resize(n * l.channels);
      for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < l.channels; ++k) l.data[i * l.channels + k] = data[i * spec.nchannels + c + k];
      img.layers.push_back(std::move(l));
    }
  }
  if (metadata) {
    for (const auto& p : spec.extra_attribs) metadata->emplace(p.name().string(), p.get_string());
  }
  in->close();
  return img;
}

}  // namespace murk
