// Previews read the EXR's layers through OpenEXR directly: core's reader returns only R, G, B,
// and a preview needs any layer (direct.R, normal.X, depth.Z ...).
#include "dashboard_preview.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "api_error.h"
#include "image/image.h"
#include "image/metrics.h"
#include "image/png_codec.h"
#include "scene/texture.h"
#include "util/error.h"

namespace pbgi::server {
namespace {

constexpr int kBlockSize = 8;  // pbgi compare's default block size

// The channels of `layer` in a pbgi EXR ("" prefix for beauty).
std::vector<std::string> layer_channels(const std::string& layer) {
    if (layer == "beauty") return {"R", "G", "B"};
    if (layer == "normal") return {"normal.X", "normal.Y", "normal.Z"};
    if (layer == "depth") return {"depth.Z"};
    return {layer + ".R", layer + ".G", layer + ".B"};
}

bool is_radiance(const std::string& layer) {
    return layer == "beauty" || layer == "direct" || layer == "indirect" || layer == "emission";
}

struct Layer {
    int width = 0, height = 0;
    int channels = 0;
    std::vector<float> values;  // width x height x channels, top row first
};

std::unique_ptr<Imf::InputFile> open_exr(const std::string& path) {
    try {
        return std::make_unique<Imf::InputFile>(path.c_str(), 0);
    } catch (const std::exception&) {
        throw ApiError(404, "not_found", "output file is missing or unreadable", "output");
    }
}

Layer read_layer(const std::string& path, const std::string& layer) {
    auto file = open_exr(path);
    const Imath::Box2i window = file->header().dataWindow();
    const int64_t w = int64_t(window.max.x) - window.min.x + 1,
                  h = int64_t(window.max.y) - window.min.y + 1;
    if (w <= 0 || h <= 0 || w > 65536 || h > 65536)
        throw ApiError(500, "internal", "output of unexpected size");
    const std::vector<std::string> names = layer_channels(layer);
    for (const std::string& n : names)
        if (!file->header().channels().findChannel(n.c_str()))
            throw ApiError(404, "not_found", "this job's EXR has no " + layer + " layer", "aov");
    Layer out;
    out.width = int(w);
    out.height = int(h);
    out.channels = int(names.size());
    out.values.assign(size_t(w) * size_t(h) * names.size(), 0.0f);
    const size_t xs = sizeof(float) * names.size();
    Imf::FrameBuffer frame;
    for (size_t c = 0; c < names.size(); ++c)
        frame.insert(names[c],
                     Imf::Slice::Make(Imf::FLOAT, &out.values[c], window, xs, xs * size_t(w)));
    try {
        file->setFrameBuffer(frame);
        file->readPixels(window.min.y, window.max.y);
    } catch (const std::exception& e) {
        throw ApiError(500, "internal", std::string("EXR read failed: ") + e.what());
    }
    return out;
}

unsigned char to_byte(float display) {
    if (!std::isfinite(display)) return 0;
    return (unsigned char)std::lround(std::clamp(display, 0.0f, 1.0f) * 255.0f);
}

Image read_image(const std::string& path) {
    try {
        return read_exr(path);
    } catch (const Error&) {
        throw ApiError(404, "not_found", "output file is missing or unreadable", "output");
    }
}

}  // namespace

const std::vector<std::string>& preview_layers() {
    static const std::vector<std::string> layers = {"beauty", "direct", "indirect", "emission",
                                                    "albedo", "normal", "depth"};
    return layers;
}

std::vector<std::string> exr_layers(const std::string& exr_path) {
    auto file = open_exr(exr_path);
    std::vector<std::string> out;
    for (const std::string& layer : preview_layers()) {
        bool all = true;
        for (const std::string& n : layer_channels(layer))
            all = all && file->header().channels().findChannel(n.c_str()) != nullptr;
        if (all) out.push_back(layer);
    }
    return out;
}

std::vector<unsigned char> preview_png(const std::string& exr_path, const PreviewOptions& options) {
    const Layer l = read_layer(exr_path, options.aov);
    const size_t n = size_t(l.width) * size_t(l.height);
    std::vector<unsigned char> rgb(n * 3);
    if (options.aov == "depth") {
        // Background is 0 or infinity; the rest spans [near, far] -> [1, 0.1].
        float near = std::numeric_limits<float>::max(), far = 0.0f;
        for (float d : l.values)
            if (std::isfinite(d) && d > 0.0f) near = std::min(near, d), far = std::max(far, d);
        const float span = std::max(far - near, 1e-20f);
        for (size_t i = 0; i < n; ++i) {
            const float d = l.values[i];
            const bool hit = std::isfinite(d) && d > 0.0f;
            const unsigned char v = hit ? to_byte(1.0f - 0.9f * (d - near) / span) : 0;
            rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = v;
        }
    } else if (options.aov == "normal") {
        for (size_t i = 0; i < n * 3; ++i) rgb[i] = to_byte(0.5f * (l.values[i] + 1.0f));
    } else {
        // The job's PNG encoding (image_io.cpp): lround(linear_to_srgb(v) * 255), so beauty at
        // exposure 0 is the job's PNG byte for byte.
        const float scale = is_radiance(options.aov) ? float(std::exp2(options.exposure)) : 1.0f;
        for (size_t i = 0; i < n * 3; ++i) {
            float v = l.values[i] * scale;
            if (!std::isfinite(v)) v = 0.0f;
            rgb[i] = (unsigned char)std::lround(linear_to_srgb(v) * 255.0f);
        }
    }
    return encode_png(l.width, l.height, rgb, "preview.png");
}

Json compare_json(const std::string& a_path, const std::string& b_path) {
    const Image a = read_image(a_path), b = read_image(b_path);
    if (a.width != b.width || a.height != b.height)
        throw ApiError(422, "invalid_request",
                       "the images differ in size (" + std::to_string(a.width) + "x" +
                           std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" +
                           std::to_string(b.height) + ")",
                       "b");
    const ImageMetrics m = compare_images(a, b);
    Json out = {{"width", m.width},
                {"height", m.height},
                {"values", m.values},
                {"rmse", m.rmse},
                {"rel_mse", m.rel_mse},
                {"mean_abs_rel_error", m.mean_abs_rel_error},
                {"max_abs_error", m.max_abs_error},
                {"max_x", m.max_x},
                {"max_y", m.max_y},
                {"mean_a", m.mean_image},
                {"mean_b", m.mean_reference},
                {"bias", m.mean_reference != 0.0 ? m.mean_image / m.mean_reference - 1.0 : 0.0},
                {"nonfinite", m.nonfinite()},
                {"fireflies", count_fireflies(a, b)}};
    if (a.width >= kBlockSize && a.height >= kBlockSize) {
        const BlockMetrics bm = block_metrics(a, b, kBlockSize);
        out["blocks"] = {
            {"size", bm.size},   {"count", bm.blocks},    {"edge_blocks", bm.edge_blocks},
            {"worst", bm.worst}, {"worst_x", bm.worst_x}, {"worst_y", bm.worst_y},
            {"p90", bm.p90}};
    }
    return out;
}

std::vector<unsigned char> difference_png(const std::string& a_path, const std::string& b_path) {
    const Image a = read_image(a_path), b = read_image(b_path);
    if (a.width != b.width || a.height != b.height)
        throw ApiError(422, "invalid_request", "the images differ in size", "b");
    EncodeOptions png;
    png.format = ImageFormat::Png;
    return encode_image(error_image(a, b), png);
}

}  // namespace pbgi::server
