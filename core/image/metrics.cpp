#include "image/metrics.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "scene/texture.h"
#include "util/error.h"

namespace pbgi {
namespace {

void check_same_size(const Image& image, const Image& reference) {
    if (image.width != reference.width || image.height != reference.height ||
        image.pixels.size() != reference.pixels.size())
        throw InvalidSettings("images", "sizes differ: " + std::to_string(image.width) + "x" +
                                            std::to_string(image.height) + " vs reference " +
                                            std::to_string(reference.width) + "x" +
                                            std::to_string(reference.height));
}

// Inferno-like stops, sRGB-encoded (sampled from matplotlib's inferno at 0, .25, .5, .75, 1).
constexpr float kStops[5][3] = {{0.001f, 0.000f, 0.014f},
                                {0.341f, 0.062f, 0.429f},
                                {0.735f, 0.216f, 0.330f},
                                {0.978f, 0.557f, 0.035f},
                                {0.988f, 0.998f, 0.645f}};

Color colour_map(double t) {
    t = std::clamp(t, 0.0, 1.0) * 4.0;
    const int i = std::min(3, int(t));
    const float f = float(t - double(i));
    Color c;
    for (int k = 0; k < 3; ++k)
        c[k] = srgb_to_linear((1.0f - f) * kStops[i][k] + f * kStops[i + 1][k]);
    return c;
}

}  // namespace

ImageMetrics compare_images(const Image& image, const Image& reference) {
    check_same_size(image, reference);
    ImageMetrics m;
    m.width = image.width;
    m.height = image.height;
    double sum_sq = 0.0, sum_rel_sq = 0.0, sum_abs_rel = 0.0, sum_a = 0.0, sum_b = 0.0;
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double a = image.pixels[i][c], b = reference.pixels[i][c];
            m.nan_image += std::isnan(a);
            m.inf_image += std::isinf(a);
            m.nan_reference += std::isnan(b);
            m.inf_reference += std::isinf(b);
            if (!std::isfinite(a) || !std::isfinite(b)) continue;
            const double d = a - b;
            sum_sq += d * d;
            sum_rel_sq += d * d / (b * b + kRelativeErrorEpsilon);
            sum_abs_rel += std::abs(d) / (std::abs(b) + kRelativeErrorEpsilon);
            sum_a += a;
            sum_b += b;
            if (std::abs(d) > m.max_abs_error || m.max_x < 0) {
                m.max_abs_error = std::abs(d);
                m.max_x = int(i % size_t(image.width));
                m.max_y = int(i / size_t(image.width));
            }
            ++m.values;
        }
    }
    if (m.values > 0) {
        const double n = double(m.values);
        m.rmse = std::sqrt(sum_sq / n);
        m.rel_mse = sum_rel_sq / n;
        m.mean_abs_rel_error = sum_abs_rel / n;
        m.mean_image = sum_a / n;
        m.mean_reference = sum_b / n;
    }
    return m;
}

Image error_image(const Image& image, const Image& reference, const ErrorImageOptions& options) {
    check_same_size(image, reference);
    if (!(options.min_error > 0.0) || !(options.max_error > options.min_error))
        throw InvalidSettings("error_image", "need 0 < min_error < max_error");
    Image out(image.width, image.height);
    const double log_lo = std::log10(options.min_error), log_hi = std::log10(options.max_error);
    for (size_t i = 0; i < image.pixels.size(); ++i) {
        double err = 0.0;
        bool finite = true;
        for (int c = 0; c < 3; ++c) {
            const double a = image.pixels[i][c], b = reference.pixels[i][c];
            if (!std::isfinite(a) || !std::isfinite(b)) {
                finite = false;
                break;
            }
            err = std::max(err, std::abs(a - b) / (std::abs(b) + kRelativeErrorEpsilon));
        }
        if (!finite) {
            out.pixels[i] = Color(1.0f, 0.0f, 1.0f);
            continue;
        }
        // Zero error maps to the bottom: log10(0) is -inf, which the clamp takes to 0.
        const double t = err > 0.0 ? (std::log10(err) - log_lo) / (log_hi - log_lo) : 0.0;
        out.pixels[i] = colour_map(t);
    }
    return out;
}

}  // namespace pbgi
