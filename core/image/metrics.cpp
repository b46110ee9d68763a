#include "image/metrics.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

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

BlockMetrics block_metrics(const Image& image, const Image& reference, int size) {
    check_same_size(image, reference);
    if (size < 1) throw InvalidSettings("block_size", "must be at least 1");
    BlockMetrics m;
    m.size = size;
    const int bw = image.width / size, bh = image.height / size;
    std::vector<BlockError> normal;
    for (int by = 0; by < bh; ++by) {
        for (int bx = 0; bx < bw; ++bx) {
            double sum_a[3] = {0, 0, 0}, sum_b[3] = {0, 0, 0};
            int64_t n = 0;
            double lum_lo = INFINITY, lum_hi = -INFINITY;
            for (int y = by * size; y < (by + 1) * size; ++y) {
                for (int x = bx * size; x < (bx + 1) * size; ++x) {
                    const Color& a = image.at(x, y);
                    const Color& b = reference.at(x, y);
                    bool finite = true;
                    for (int c = 0; c < 3; ++c)
                        finite = finite && std::isfinite(a[c]) && std::isfinite(b[c]);
                    if (!finite) continue;
                    for (int c = 0; c < 3; ++c) {
                        sum_a[c] += a[c];
                        sum_b[c] += b[c];
                    }
                    const double lum = luminance(b);
                    lum_lo = std::min(lum_lo, lum);
                    lum_hi = std::max(lum_hi, lum);
                    ++n;
                }
            }
            if (n == 0) continue;  // nothing finite to compare
            BlockError e;
            e.x = bx * size;
            e.y = by * size;
            for (int c = 0; c < 3; ++c) {
                const double ma = sum_a[c] / double(n), mb = sum_b[c] / double(n);
                e.error += std::abs(ma - mb) / (std::abs(mb) + kRelativeErrorEpsilon) / 3.0;
            }
            // Luminance can be slightly negative in a reference with negative lobes; clamp so the
            // ratio stays meaningful.
            const double lo = std::max(lum_lo, 0.0), hi = std::max(lum_hi, 0.0);
            e.edge = (hi + kRelativeErrorEpsilon) >
                     kEdgeBlockLuminanceRatio * (lo + kRelativeErrorEpsilon);
            ++m.blocks;
            if (e.edge) {
                ++m.edge_blocks;
                if (e.error > m.edge_worst || m.edge_worst_x < 0) {
                    m.edge_worst = e.error;
                    m.edge_worst_x = e.x;
                    m.edge_worst_y = e.y;
                }
            } else {
                normal.push_back(e);
            }
        }
    }
    // Worst first; ties keep raster order so the result does not depend on the sort.
    std::stable_sort(normal.begin(), normal.end(),
                     [](const BlockError& l, const BlockError& r) { return l.error > r.error; });
    if (!normal.empty()) {
        m.worst = normal.front().error;
        m.worst_x = normal.front().x;
        m.worst_y = normal.front().y;
        // Nearest rank: the smallest error at or above 90% of the blocks.
        const size_t rank = size_t(std::ceil(0.9 * double(normal.size())));  // 1-based, ascending
        m.p90 = normal[normal.size() - rank].error;
    }
    m.ranked = std::move(normal);
    return m;
}

namespace {

// Luminance per pixel; NaN where the pixel holds a non-finite channel.
std::vector<double> luminances(const Image& image) {
    std::vector<double> out(image.pixels.size());
    for (size_t i = 0; i < out.size(); ++i) {
        const Color& c = image.pixels[i];
        const bool finite = std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z);
        out[i] = finite ? double(luminance(c)) : NAN;
    }
    return out;
}

bool is_firefly(const std::vector<double>& lum, int w, int h, int x, int y) {
    const double centre = lum[size_t(y) * size_t(w) + size_t(x)];
    if (!std::isfinite(centre)) return false;
    double v[9];
    int n = 0;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
            const double l = lum[size_t(yy) * size_t(w) + size_t(xx)];
            if (std::isfinite(l)) v[n++] = l;
        }
    }
    std::nth_element(v, v + n / 2, v + n);
    return centre > kFireflyRatio * v[n / 2] + kRelativeErrorEpsilon;
}

}  // namespace

int64_t count_fireflies(const Image& image, const Image& reference) {
    check_same_size(image, reference);
    const std::vector<double> la = luminances(image), lb = luminances(reference);
    int64_t count = 0;
    for (int y = 0; y < image.height; ++y) {
        for (int x = 0; x < image.width; ++x) {
            const size_t i = size_t(y) * size_t(image.width) + size_t(x);
            if (!std::isfinite(lb[i])) continue;
            if (!(la[i] > kFireflyExcess * std::max(lb[i], 0.0) + kRelativeErrorEpsilon)) continue;
            if (is_firefly(la, image.width, image.height, x, y) &&
                !is_firefly(lb, image.width, image.height, x, y))
                ++count;
        }
    }
    return count;
}

void outline_blocks(Image& image, const std::vector<BlockError>& blocks, int size, Color colour) {
    for (const BlockError& b : blocks) {
        const int x0 = std::max(b.x, 0), y0 = std::max(b.y, 0);
        const int x1 = std::min(b.x + size, image.width) - 1;
        const int y1 = std::min(b.y + size, image.height) - 1;
        for (int y = y0; y <= y1; ++y) {
            for (int x = x0; x <= x1; ++x) {
                if (x == b.x || y == b.y || x == b.x + size - 1 || y == b.y + size - 1)
                    image.at(x, y) = colour;
            }
        }
    }
}

}  // namespace pbgi
