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
  // When the reference b carries a "noise" layer (murk reference: its two
  // halves' (A - B) / 2 per pixel, whose square estimates the variance of
  // b's value): the same errors with that variance subtracted pixel by
  // pixel, so they estimate the error against the converged image.
  bool noiseCorrected = false;
  double rmseNoiseCorrected = 0;    // sqrt(max(0, mean of (a - b)^2 - d^2))
  double relMSENoiseCorrected = 0;  // mean of ((a - b)^2 - d^2) / (b^2 + 0.01); may be < 0 by noise
};

// The reference's per-pixel noise layer (see above), or nullptr.
const ImageLayer* referenceNoiseLayer(const Image& b);

// b is the reference. Sizes must match (throws murk::Error naming both).
ImageMetrics compareImages(const Image& a, const Image& b, const std::string& nameA = "A",
                           const std::string& nameB = "B");

}  // namespace murk
