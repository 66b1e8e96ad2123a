#include <algorithm>
#include <cstdio>
#include <filesystem>

#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/limits.h"
#include "image/exr_header.h"
#include "image/image.h"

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
      if (l.channels == 1)
        names.push_back(l.name + ".Y");
      else
        for (const char* c : {".R", ".G", ".B"}) names.push_back(l.name + c);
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

Image readImage(const std::string& path, std::map<std::string, std::string>* metadata, uint64_t maxValues) {
  // A corrupt header must not make us allocate without bound. OpenEXR sizes
  // its buffers from the header as the file is opened, so that is checked
  // first.
  checkExrHeaderSizes(path, readExrHeaderSizes(path), maxValues, limits::kMaxResolution);
  auto in = OIIO::ImageInput::open(path);
  if (!in) fail(path, ": cannot read image: ", OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  const int nc = spec.nchannels;
  if (nc < 3) fail(path, ": expected at least 3 channels (RGB), found ", nc);
  if (spec.width <= 0 || spec.height <= 0 || spec.width > limits::kMaxResolution ||
      spec.height > limits::kMaxResolution || nc > 1024 || double(spec.width) * spec.height * nc > double(maxValues))
    fail(path, ": image of ", spec.width, "x", spec.height, " with ", nc, " channels is not readable here (at most ",
         limits::kMaxResolution, " pixels per side, ", maxValues, " values)");
  // A volume (depth > 1, from another OIIO reader of a file named .exr)
  // would not fit the buffers below.
  if (spec.depth > 1) fail(path, ": image is a volume of depth ", spec.depth, "; expected a 2D image");
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  const size_t w = size_t(spec.width);
  const bool hasAlpha = spec.alpha_channel >= 0 || nc >= 4;
  const int ai = spec.alpha_channel >= 0 ? spec.alpha_channel : 3;
  // Layers "name.R/G/B" or "name.Y" after the beauty channels.
  std::vector<int> layerFirst;
  for (int c = 0; c < nc; ++c) {
    const std::string& cn = spec.channelnames[c];
    const size_t dot = cn.rfind('.');
    if (dot == std::string::npos) continue;
    const std::string layer = cn.substr(0, dot), ch = cn.substr(dot + 1);
    if (ch == "Y" || ch == "R") {
      ImageLayer l;
      l.name = layer;
      l.channels = ch == "Y" ? 1 : 3;
      if (c + l.channels > nc) continue;
      img.layers.push_back(std::move(l));
      layerFirst.push_back(c);
    }
  }
  // Pixels in bands of rows (whole rows of tiles for a tiled file), so that
  // memory grows with the pixels actually decoded: a corrupt header that
  // declares a huge image over a small file fails at its first missing
  // chunk having allocated one band, not the whole declared image.
  const bool tiled = spec.tile_width > 0;
  const int unit = tiled ? std::max(1, spec.tile_height) : 1;
  constexpr size_t kBandValues = size_t(1) << 18;
  const int bandRows =
      int(std::min<size_t>(size_t(spec.height), std::max<size_t>(1, kBandValues / (w * nc * unit)) * unit));
  // Scan lines of one format are read natively and converted here:
  // OpenImageIO's converting read_scanlines allocates 64 MB per call,
  // whatever the number of lines asked for.
  const bool native = !tiled && spec.channelformats.empty();
  std::vector<float> band;
  std::vector<unsigned char> raw;
  for (int y0 = 0; y0 < spec.height; y0 += bandRows) {
    const int y1 = std::min(spec.height, y0 + bandRows);
    const size_t m = size_t(y1 - y0) * w, first = size_t(y0) * w;
    band.resize(m * nc);
    bool ok;
    if (tiled) {
      ok = in->read_tiles(0, 0, spec.x, spec.x + spec.width, spec.y + y0, spec.y + y1, spec.z, spec.z + 1, 0, nc,
                          OIIO::TypeDesc::FLOAT, band.data());
    } else if (native) {
      raw.resize(m * nc * spec.format.size());
      ok = in->read_native_scanlines(0, 0, spec.y + y0, spec.y + y1, spec.z, 0, nc, raw.data()) &&
           OIIO::convert_pixel_values(spec.format, raw.data(), OIIO::TypeDesc::FLOAT, band.data(), int(m * nc));
    } else {
      ok = in->read_scanlines(0, 0, spec.y + y0, spec.y + y1, spec.z, 0, nc, OIIO::TypeDesc::FLOAT, band.data());
    }
    if (!ok) fail(path, ": cannot read pixels: ", in->geterror());
    img.rgb.resize((first + m) * 3);
    if (hasAlpha) img.alpha.resize(first + m);
    for (size_t i = 0; i < m; ++i) {
      for (int c = 0; c < 3; ++c) img.rgb[(first + i) * 3 + c] = band[i * nc + c];
      if (hasAlpha) img.alpha[first + i] = band[i * nc + ai];
    }
    for (size_t k = 0; k < img.layers.size(); ++k) {
      ImageLayer& l = img.layers[k];
      l.data.resize((first + m) * l.channels);
      for (size_t i = 0; i < m; ++i)
        for (int j = 0; j < l.channels; ++j) l.data[(first + i) * l.channels + j] = band[i * nc + layerFirst[k] + j];
    }
  }
  if (metadata) {
    for (const auto& p : spec.extra_attribs) metadata->emplace(p.name().string(), p.get_string());
  }
  in->close();
  return img;
}

}  // namespace murk
