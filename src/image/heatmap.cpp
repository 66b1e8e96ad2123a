#include "image/heatmap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "core/error.h"

namespace murk {

namespace {

// Viridis at 5 stops, interpolated linearly (perceptually ordered, colour-blind safe).
void viridis(double t, float rgb[3]) {
  static const float stops[5][3] = {{0.267f, 0.005f, 0.329f},
                                    {0.229f, 0.322f, 0.546f},
                                    {0.128f, 0.567f, 0.551f},
                                    {0.369f, 0.789f, 0.383f},
                                    {0.993f, 0.906f, 0.144f}};
  t = std::min(1.0, std::max(0.0, t)) * 4;
  const int i = std::min(3, int(t));
  const float f = float(t - i);
  for (int c = 0; c < 3; ++c) rgb[c] = stops[i][c] * (1 - f) + stops[i + 1][c] * f;
}

// A 3x5 pixel font for the bar's numbers.
const char* glyph(char c) {
  switch (c) {
    case '0': return "111101101101111";
    case '1': return "010110010010111";
    case '2': return "111001111100111";
    case '3': return "111001111001111";
    case '4': return "101101111001001";
    case '5': return "111100111001111";
    case '6': return "111100111101111";
    case '7': return "111001001001001";
    case '8': return "111101111101111";
    case '9': return "111101111001111";
    case '.': return "000000000000010";
    case 'e': return "000111101110111";
    case '-': return "000000111000000";
    case '+': return "000010111010000";
  }
  return "000000000000000";
}

void drawText(Image& img, int x0, int y0, const std::string& s, int scale) {
  for (size_t k = 0; k < s.size(); ++k) {
    const char* g = glyph(s[k]);
    for (int gy = 0; gy < 5; ++gy)
      for (int gx = 0; gx < 3; ++gx) {
        if (g[gy * 3 + gx] != '1') continue;
        for (int sy = 0; sy < scale; ++sy)
          for (int sx = 0; sx < scale; ++sx) {
            const int x = x0 + int(k) * 4 * scale + gx * scale + sx, y = y0 + gy * scale + sy;
            if (x >= 0 && x < img.width && y >= 0 && y < img.height) {
              float* p = img.pixel(x, y);
              p[0] = p[1] = p[2] = 1.0f;
            }
          }
      }
  }
}

}  // namespace

double writeErrorHeatmap(const Image& a, const Image& b, const std::string& pngPath) {
  if (a.width != b.width || a.height != b.height) fail("image sizes differ: cannot make a heatmap");
  const int W = a.width, H = a.height;
  std::vector<double> err(size_t(W) * H);
  for (size_t i = 0; i < err.size(); ++i) {
    double e = 0;
    for (int c = 0; c < 3; ++c) {
      const double va = a.rgb[i * 3 + c], vb = b.rgb[i * 3 + c];
      e += std::isfinite(va) && std::isfinite(vb) ? std::abs(va - vb) / (std::abs(vb) + 0.01) : 1e30;
    }
    err[i] = e / 3;
  }
  std::vector<double> sorted = err;
  const size_t q = std::min(sorted.size() - 1, size_t(0.99 * double(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + long(q), sorted.end());
  double emax = sorted[q];
  if (!(emax > 0) || !std::isfinite(emax)) emax = 1e-6;

  const int scale = H >= 200 ? 2 : 1, barW = 14 * scale, labelW = 6 * 4 * scale + 6;
  Image out;
  out.width = W + 8 + barW + 4 + labelW;
  out.height = std::max(H, 40 * scale);
  out.rgb.assign(size_t(out.width) * out.height * 3, 0.08f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) viridis(err[size_t(y) * W + x] / emax, out.pixel(x, y));
  const int bx = W + 8;
  for (int y = 0; y < out.height; ++y)
    for (int x = bx; x < bx + barW; ++x) viridis(1.0 - double(y) / (out.height - 1), out.pixel(x, y));
  char top[32];
  std::snprintf(top, sizeof top, "%.2g", emax);
  drawText(out, bx + barW + 4, 1, top, scale);
  drawText(out, bx + barW + 4, out.height - 6 * scale, "0", scale);
  // PNG is written sRGB-encoded; pre-linearise so the colours come out as mapped.
  for (float& v : out.rgb) v = v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
  writeImage(pngPath, out);
  return emax;
}

}  // namespace murk
