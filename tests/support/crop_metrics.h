#pragma once
/// Image metrics over the central crop (half the width and height), shared by the glossy tests and
/// bench/glossy_measure.cpp.
#include "image/image.h"

namespace pbgi::test {

/// Mean over the central crop of the beauty's channel sums, or of an AOV's when `aov` is given.
double crop_mean(const Image& image, const char* aov = nullptr);

/// Root-mean-square pixel difference over the crop (beauty, channel sums), relative to the
/// reference's crop mean: unlike the means, it sees a reflection blurred by the microbuffer.
double crop_rms(const Image& image, const Image& reference);

}  // namespace pbgi::test
