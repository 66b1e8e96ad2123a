// Per-pixel error heatmap with a labelled colour bar, as a PNG.
#pragma once

#include <string>

#include "image/image.h"

namespace murk {

// Error per pixel: mean over channels of |a - b| / (|b| + 0.01) (relative,
// matching relMSE's guard). The colour scale runs from 0 to the 99th
// percentile (printed on the bar); returns that maximum.
double writeErrorHeatmap(const Image& a, const Image& b, const std::string& pngPath);

}  // namespace murk
