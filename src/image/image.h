// A float RGB image with alpha, and its file formats.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace murk {

// An extra EXR layer: "name.R/G/B" for 3 channels, "name.Z" style for 1.
struct ImageLayer {
  std::string name;
  int channels = 3;         // 1 or 3
  std::vector<float> data;  // width * height * channels
};

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;          // width * height * 3, row 0 at the top
  std::vector<float> alpha;        // width * height (may be empty)
  std::vector<ImageLayer> layers;  // written to EXR only
  float* pixel(int x, int y) { return &rgb[(size_t(y) * width + x) * 3]; }
  const float* pixel(int x, int y) const { return &rgb[(size_t(y) * width + x) * 3]; }
};

// Writes by extension: .exr (linear float RGBA, metadata as string
// attributes) or .png (sRGB, clamped). The file appears atomically: it is
// written under a temporary name in the same folder, then renamed.
void writeImage(const std::string& path, const Image& img, const std::map<std::string, std::string>& metadata = {});

// Reads RGB (and A if present) as linear floats; metadata filled if asked.
// Images of more than maxValues values (width x height x channels), or
// more than 65536 pixels per side, are refused; for EXR files before
// OpenEXR sizes its buffers from the header (image/exr_header.h).
inline constexpr uint64_t kMaxImageReadValues = uint64_t(1) << 31;
Image readImage(const std::string& path, std::map<std::string, std::string>* metadata = nullptr,
                uint64_t maxValues = kMaxImageReadValues);

// The colour space of EXR output, stored as murk:colorspace (with the
// chromaticities attribute: Rec.709 primaries, D65 white).
inline constexpr const char* kExrColorSpace = "lin_rec709_srgb";

inline float linearToSrgb(float v) {
  v = v < 0 ? 0 : (v > 1 ? 1 : v);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

}  // namespace murk
