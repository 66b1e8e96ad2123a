// readImage (the reader of `murk compare`, --resume and reference caches):
// pixels come in bands of rows, so what a file declares costs memory only
// as its pixels decode (issue 14: a corrupt EXR header declaring a large
// image made every fuzz input allocate and zero it whole). Round trips of
// scanline and tiled files over several bands, with a data window offset,
// alpha and layers; and the peak memory of a corrupt header, measured with
// a counting operator new in this executable (no timing).
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <new>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "image/image.h"
#include "test_util.h"

#include "alloc_counter.h"

namespace murk {
namespace {

using test::peakOf;

std::vector<float> randomValues(size_t n, uint64_t seed) {
  RNG rng(seed);
  std::vector<float> v(n);
  for (float& x : v) x = float(rng.uniform() * 4 - 1);
  return v;
}

// Writes w x h pixels of nc float channels with OIIO directly (tiled when
// tile > 0), data window origin (x0, y0).
void writeRaw(const std::string& path, int w, int h, int nc, int tile, int x0, int y0, const std::vector<float>& px,
              const std::vector<std::string>& names) {
  OIIO::ImageSpec spec(w, h, nc, OIIO::TypeDesc::FLOAT);
  spec.x = x0;
  spec.y = y0;
  spec.full_x = x0;
  spec.full_y = y0;
  spec.channelnames = names;
  if (tile > 0) {
    spec.tile_width = tile;
    spec.tile_height = tile;
  }
  spec.attribute("compression", "zip");
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out);
  ASSERT_TRUE(out->open(path, spec)) << out->geterror();
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data())) << out->geterror();
  ASSERT_TRUE(out->close());
}

}  // namespace

// 1024 x 600 with 8 channels: bands of 512 rows, so two bands.
TEST(ImageRead, ScanlineFileOverSeveralBandsWithAlphaAndLayers) {
  const std::string path = test::tempDir() + "/scan.exr";
  const int w = 1024, h = 600, nc = 8;
  const std::vector<float> px = randomValues(size_t(w) * h * nc, 1);
  writeRaw(path, w, h, nc, 0, 5, -3, px, {"R", "G", "B", "A", "depth.Y", "albedo.R", "albedo.G", "albedo.B"});
  const Image img = readImage(path);
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  ASSERT_EQ(img.rgb.size(), size_t(w) * h * 3);
  ASSERT_EQ(img.alpha.size(), size_t(w) * h);
  // OpenEXR stores channels sorted by name: the layers come back by name.
  ASSERT_EQ(img.layers.size(), 2u);
  const bool depthFirst = img.layers[0].name == "depth";
  const ImageLayer& depth = img.layers[depthFirst ? 0 : 1];
  const ImageLayer& albedo = img.layers[depthFirst ? 1 : 0];
  EXPECT_EQ(depth.name, "depth");
  EXPECT_EQ(albedo.name, "albedo");
  ASSERT_EQ(depth.data.size(), size_t(w) * h);
  ASSERT_EQ(albedo.data.size(), size_t(w) * h * 3);
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    for (int c = 0; c < 3; ++c) ASSERT_EQ(img.rgb[i * 3 + c], px[i * nc + c]) << i;
    ASSERT_EQ(img.alpha[i], px[i * nc + 3]) << i;
    ASSERT_EQ(depth.data[i], px[i * nc + 4]) << i;
    for (int c = 0; c < 3; ++c) ASSERT_EQ(albedo.data[i * 3 + c], px[i * nc + 5 + c]) << i;
  }
}

// 1000 x 1100 RGBA in 64^2 tiles (edge tiles partial): bands of 16 rows of
// tiles (1024 rows), so two bands, the last one short.
TEST(ImageRead, TiledFileOverSeveralBands) {
  const std::string path = test::tempDir() + "/tiled.exr";
  const int w = 1000, h = 1100, nc = 4;
  const std::vector<float> px = randomValues(size_t(w) * h * nc, 2);
  writeRaw(path, w, h, nc, 64, -7, 11, px, {"R", "G", "B", "A"});
  const Image img = readImage(path);
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  ASSERT_EQ(img.alpha.size(), size_t(w) * h);
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    for (int c = 0; c < 3; ++c) ASSERT_EQ(img.rgb[i * 3 + c], px[i * nc + c]) << i;
    ASSERT_EQ(img.alpha[i], px[i * nc + 3]) << i;
  }
}

// A 64 x 64 EXR whose header is made to declare 8192 x 8192 (2e8 values,
// within the 2^31 bound): the read fails naming the file, having allocated
// about one band (~17 MB), not the 805 MB the header declares.
TEST(ImageRead, CorruptHeaderCostsOneBandNotTheDeclaredImage) {
  const std::string path = test::tempDir() + "/corrupt.exr";
  Image small;
  small.width = small.height = 64;
  small.rgb = randomValues(64 * 64 * 3, 3);
  writeImage(path, small);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string key("dataWindow\0box2i\0", 17);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  int32_t box[4];
  std::memcpy(box, bytes.data() + at + key.size() + 4, sizeof box);  // after the attribute size
  ASSERT_EQ(box[2], 63);
  ASSERT_EQ(box[3], 63);
  box[2] = box[3] = 8191;
  std::memcpy(&bytes[at + key.size() + 4], box, sizeof box);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;

  std::string msg;
  const size_t peak = peakOf([&] {
    try {
      readImage(path);
    } catch (const Error& e) {
      msg = e.what();
    }
  });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_LT(peak, size_t(64) << 20) << msg;
}

}  // namespace murk
