#pragma once
/// Error metrics between a rendered image and a reference (`pbgi compare`, bench/trade), over the
/// beauty pixels' RGB channel values; AOV layers are not compared.
#include <cstdint>

#include "image/image.h"

namespace pbgi {

/// The epsilon in the relative metrics' denominators: it keeps near-black reference values from
/// dominating (the usual relMSE convention, e.g. Rousselle et al. 2011).
constexpr double kRelativeErrorEpsilon = 0.01;

/// How far `image` is from `reference`. A channel value pair is compared only when both values are
/// finite; non-finite values are counted instead, so one NaN cannot hide the rest of the error.
struct ImageMetrics {
    int width = 0, height = 0;
    int64_t values = 0;               ///< channel value pairs compared (both finite)
    double rmse = 0.0;                ///< sqrt(mean (a - b)^2)
    double rel_mse = 0.0;             ///< mean (a - b)^2 / (b^2 + 0.01)
    double mean_abs_rel_error = 0.0;  ///< mean |a - b| / (|b| + 0.01)
    double max_abs_error = 0.0;       ///< max |a - b|
    int max_x = -1, max_y = -1;       ///< pixel holding max_abs_error (-1 when nothing compared)
    double mean_image = 0.0;          ///< mean channel value of the image (finite values)
    double mean_reference = 0.0;      ///< same for the reference: the two give the bias
    int64_t nan_image = 0, inf_image = 0;          ///< non-finite channel values in the image
    int64_t nan_reference = 0, inf_reference = 0;  ///< same in the reference

    int64_t nonfinite() const { return nan_image + inf_image + nan_reference + inf_reference; }
};

/// Compares `image` (a) with `reference` (b); the relative metrics divide by the reference.
/// Throws InvalidSettings("images", ...) when the sizes differ.
ImageMetrics compare_images(const Image& image, const Image& reference);

/// How the false-colour error image maps error to colour.
struct ErrorImageOptions {
    double min_error = 1e-3;  ///< relative error shown as the colour map's bottom (black)
    double max_error = 1.0;   ///< relative error shown as its top (pale yellow); above saturates
};

/// False-colour error image: per pixel the largest channel's |a - b| / (|b| + 0.01), on a log
/// scale from min_error to max_error through a perceptual black-purple-orange-yellow map
/// (inferno-like); a pixel with a NaN or Inf in either image is pure magenta in a PNG. Colours
/// are stored linear so an sRGB PNG shows the map as designed. Throws like compare_images.
Image error_image(const Image& image, const Image& reference,
                  const ErrorImageOptions& options = {});

}  // namespace pbgi
