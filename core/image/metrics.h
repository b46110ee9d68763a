#pragma once
/// Error metrics between a rendered image and a reference (`pbgi compare`, bench/trade), over the
/// beauty pixels' RGB channel values; AOV layers are not compared.
#include <cstdint>
#include <vector>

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

/// A block is a light-edge block when its reference pixels' luminance spans more than this factor,
/// (max + eps) / (min + eps) > 20 with eps = kRelativeErrorEpsilon. Such a block holds an emitter's
/// (or a highlight's) edge seen from the camera: its mean is dominated by where the edge falls
/// inside it, so sub-pixel geometry differences, not lighting error, decide its error. Decided from
/// the reference alone, so the same blocks are left out whatever image is compared. A penumbra
/// spans far less than 20x in a lit scene (indirect light fills the umbra), so it stays in.
constexpr double kEdgeBlockLuminanceRatio = 20.0;

/// One square block's error: the relative error of its mean colour.
struct BlockError {
    int x = 0, y = 0;    ///< top-left pixel
    double error = 0.0;  ///< (1/3) sum over R,G,B of |mean_a - mean_b| / (|mean_b| + 0.01)
    bool edge = false;   ///< a light-edge block (kEdgeBlockLuminanceRatio)
};

/// Structured error: per-pixel noise averages out in a block's mean, bands and blotches do not.
/// Blocks tile the image from the top-left corner; only whole blocks count (a partial block at the
/// right or bottom border would be a few noisy pixels). Pixels with a NaN or Inf in either image
/// are left out of their block's means (compare_images counts them).
struct BlockMetrics {
    int size = 0;                    ///< block side in pixels
    int blocks = 0;                  ///< whole blocks, edge blocks included
    int edge_blocks = 0;             ///< light-edge blocks, left out of worst and p90
    double worst = 0.0;              ///< largest non-edge block error (0 when there is none)
    int worst_x = -1, worst_y = -1;  ///< its top-left pixel (-1 when there is none)
    double p90 = 0.0;                ///< 90th percentile (nearest rank) of non-edge block errors
    double edge_worst = 0.0;         ///< largest edge block error, reported apart
    int edge_worst_x = -1, edge_worst_y = -1;  ///< its top-left pixel
    std::vector<BlockError> ranked;            ///< the non-edge blocks, worst first
};

/// Block errors of `image` against `reference` over size x size blocks. Throws InvalidSettings when
/// the sizes differ or size < 1.
BlockMetrics block_metrics(const Image& image, const Image& reference, int size);

/// A firefly is a pixel whose luminance exceeds 4x the median luminance of its 3x3 neighbourhood
/// (itself included; clipped at the border, upper median) plus kRelativeErrorEpsilon, the
/// epsilon keeping near-black neighbourhoods from counting every speck.
constexpr double kFireflyRatio = 4.0;

/// The least excess of a firefly over the reference's own pixel: at an emitter's edge the two
/// renders cover the edge pixels differently, so an edge pixel can be hot against its own
/// neighbours in one image only, while it is no brighter than the reference's.
constexpr double kFireflyExcess = 2.0;

/// Pixels that are fireflies in `image` where the same pixel of `reference` is not one (a small
/// highlight or an emitter's pixel that the reference also has is not an artifact) and that are
/// brighter than kFireflyExcess x the reference's pixel plus kRelativeErrorEpsilon. Pixels with
/// a NaN or Inf in either image are not counted. Throws like compare_images.
int64_t count_fireflies(const Image& image, const Image& reference);

/// Draws a one-pixel outline just inside each of `blocks` (size x size) in `colour`, clipped to
/// the image: `pbgi compare --diff` marks the worst blocks on the error image with it.
void outline_blocks(Image& image, const std::vector<BlockError>& blocks, int size, Color colour);

}  // namespace pbgi
