// Image error metrics for comparing a render against a reference.
#pragma once

#include "image/image.h"

namespace murk {

struct ImageMetrics {
  double rmse = 0;    // sqrt(mean over pixels and channels of (a - b)^2)
  double relMSE = 0;  // mean of (a - b)^2 / (b^2 + 0.01)
  double mae = 0;     // mean |a - b|
  double ssim = 0;    // SSIM of the luminance (Wang et al. 2004), values clamped to [0, 1]
  double meanA = 0, meanB = 0;
  long nonFiniteA = 0, nonFiniteB = 0;
};

// b is the reference. Sizes must match (throws murk::Error naming both).
ImageMetrics compareImages(const Image& a, const Image& b, const std::string& nameA = "A",
                           const std::string& nameB = "B");

}  // namespace murk
