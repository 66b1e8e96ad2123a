#include "image/metrics.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace murk {

namespace {

std::vector<double> luminance(const Image& img) {
  std::vector<double> y(size_t(img.width) * img.height);
  for (size_t i = 0; i < y.size(); ++i) {
    const float* p = &img.rgb[i * 3];
    const double v = 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    y[i] = std::isfinite(v) ? std::min(1.0, std::max(0.0, v)) : 0.0;
  }
  return y;
}

// Mean SSIM with an 11x11 Gaussian window (sigma 1.5), C1 = (0.01)^2, C2 = (0.03)^2
// for a dynamic range of 1, as in Wang, Bovik, Sheikh & Simoncelli 2004.
double ssim(const Image& a, const Image& b) {
  const int W = a.width, H = a.height, R = 5;
  const std::vector<double> x = luminance(a), y = luminance(b);
  double g[2 * R + 1], gs = 0;
  for (int i = -R; i <= R; ++i) gs += g[i + R] = std::exp(-(i * i) / (2 * 1.5 * 1.5));
  for (double& v : g) v /= gs;
  const double C1 = 1e-4, C2 = 9e-4;
  double sum = 0;
  long n = 0;
  for (int py = 0; py < H; ++py)
    for (int px = 0; px < W; ++px) {
      double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0, wsum = 0;
      for (int dy = -R; dy <= R; ++dy) {
        const int yy = py + dy;
        if (yy < 0 || yy >= H) continue;
        for (int dx = -R; dx <= R; ++dx) {
          const int xx = px + dx;
          if (xx < 0 || xx >= W) continue;
          const double w = g[dx + R] * g[dy + R];
          const size_t i = size_t(yy) * W + xx;
          mx += w * x[i];
          my += w * y[i];
          sxx += w * x[i] * x[i];
          syy += w * y[i] * y[i];
          sxy += w * x[i] * y[i];
          wsum += w;
        }
      }
      mx /= wsum;
      my /= wsum;
      const double vx = sxx / wsum - mx * mx, vy = syy / wsum - my * my, cxy = sxy / wsum - mx * my;
      sum += ((2 * mx * my + C1) * (2 * cxy + C2)) / ((mx * mx + my * my + C1) * (vx + vy + C2));
      ++n;
    }
  return n ? sum / n : 1.0;
}

}  // namespace

const ImageLayer* referenceNoiseLayer(const Image& b) {
  for (const ImageLayer& l : b.layers)
    if (l.name == "noise" && l.channels == 3 && l.data.size() == b.rgb.size()) return &l;
  return nullptr;
}

ImageMetrics compareImages(const Image& a, const Image& b, const std::string& nameA, const std::string& nameB) {
  if (a.width != b.width || a.height != b.height)
    fail("image sizes differ: ", nameA, " is ", a.width, "x", a.height, ", ", nameB, " is ", b.width, "x", b.height);
  ImageMetrics m;
  const size_t n = a.rgb.size();
  double se = 0, rel = 0, ae = 0, sa = 0, sb = 0, seC = 0, relC = 0;
  const ImageLayer* noise = referenceNoiseLayer(b);
  for (size_t i = 0; i < n; ++i) {
    const double va = a.rgb[i], vb = b.rgb[i];
    if (!std::isfinite(va)) {
      ++m.nonFiniteA;
      continue;
    }
    if (!std::isfinite(vb)) {
      ++m.nonFiniteB;
      continue;
    }
    const double d = va - vb;
    se += d * d;
    rel += d * d / (vb * vb + 0.01);
    if (noise) {
      const double dn = noise->data[i], e = d * d - dn * dn;
      seC += e;
      relC += e / (vb * vb + 0.01);
    }
    ae += std::abs(d);
    sa += va;
    sb += vb;
  }
  const double N = double(n > 0 ? n : 1);
  m.rmse = std::sqrt(se / N);
  m.relMSE = rel / N;
  m.mae = ae / N;
  if (noise) {
    m.noiseCorrected = true;
    m.rmseNoiseCorrected = std::sqrt(std::max(0.0, seC / N));
    m.relMSENoiseCorrected = relC / N;
  }
  m.meanA = sa / N;
  m.meanB = sb / N;
  m.ssim = ssim(a, b);
  return m;
}

}  // namespace murk
