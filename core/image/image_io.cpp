// Image encoding: fixed formats, checked dimensions, NaN/Inf removed and half range saturated
// before any codec sees a value; EXR through OpenEXR, PNG through stb (exr_codec, png_codec).
#include <stb/stb_image.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "image/exr_codec.h"
#include "image/image.h"
#include "image/png_codec.h"
#include "scene/texture.h"
#include "util/error.h"

namespace pbgi {
namespace {

constexpr float kHalfMax = 65504.0f;

// Interleaves beauty + AOVs into one float buffer with finite values only.
InterleavedPixels interleave(const Image& image, const EncodeOptions& options,
                             EncodeReport& report) {
    InterleavedPixels px;
    px.width = image.width;
    px.height = image.height;
    std::vector<std::string>& names = px.names;
    names = {"R", "G", "B"};
    const bool exr = options.format == ImageFormat::Exr;
    const bool alpha = exr && options.write_alpha && image.alpha.size() == image.pixels.size();
    if (alpha) names.push_back("A");
    std::vector<const Aov*> layers;
    if (exr && options.write_aovs) {
        for (const Aov& a : image.aovs) {
            layers.push_back(&a);
            for (const std::string& c : a.channel_names) names.push_back(a.name + "." + c);
        }
    }
    if (exr) px.metadata = image.metadata;
    const size_t n = size_t(image.width) * size_t(image.height);
    const size_t nc = names.size();
    std::vector<float>& buf = px.values;
    buf.resize(n * nc);
    auto clean = [&](float v, bool keeps_infinity) {
        if (keeps_infinity && v == INFINITY) return v;  // a half holds +inf too
        if (!std::isfinite(v)) {
            ++report.nonfinite_replaced;
            return 0.0f;
        }
        if (options.half && exr && std::abs(v) > kHalfMax) {
            ++report.saturated;
            return std::copysign(kHalfMax, v);
        }
        return v;
    };
    for (size_t i = 0; i < n; ++i) {
        float* out = &buf[i * nc];
        for (int c = 0; c < 3; ++c) out[c] = clean(image.pixels[i][c], false);
        size_t k = 3;
        if (alpha) out[k++] = clean(image.alpha[i], false);
        for (const Aov* a : layers) {
            size_t ac = a->channel_names.size();
            for (size_t c = 0; c < ac; ++c)
                out[k++] = clean(a->data[i * ac + c], a->keeps_infinity);
        }
    }
    return px;
}

void check_dimensions(const Image& image) {
    if (image.width <= 0 || image.height <= 0 || image.width > 65536 || image.height > 65536)
        throw OutputError("image", "refusing to encode a " + std::to_string(image.width) + "x" +
                                       std::to_string(image.height) + " image");
}

const char* extension(ImageFormat f) { return f == ImageFormat::Png ? "png" : "exr"; }

}  // namespace

ImageFormat format_from_path(const std::string& path) {
    auto ends = [&](const char* ext) {
        std::string e = ext;
        if (path.size() < e.size()) return false;
        std::string tail = path.substr(path.size() - e.size());
        std::transform(tail.begin(), tail.end(), tail.begin(), ::tolower);
        return tail == e;
    };
    if (ends(".exr")) return ImageFormat::Exr;
    if (ends(".png")) return ImageFormat::Png;
    throw OutputError(path, "unknown image format: use a .exr or .png file name");
}

std::vector<unsigned char> encode_image(const Image& image, const EncodeOptions& options,
                                        EncodeReport* report) {
    check_dimensions(image);
    EncodeReport local;
    const std::string name = std::string("memory.") + extension(options.format);
    const InterleavedPixels px = interleave(image, options, local);
    std::vector<unsigned char> bytes;
    if (options.format == ImageFormat::Png) {
        std::vector<unsigned char> rgb(px.values.size());
        for (size_t i = 0; i < px.values.size(); ++i)
            rgb[i] = (unsigned char)std::lround(linear_to_srgb(px.values[i]) * 255.0f);
        bytes = encode_png(image.width, image.height, rgb, name);
    } else {
        bytes = encode_exr(px, options.half, name);
    }
    if (report) *report = local;
    return bytes;
}

void write_image(const Image& image, const std::string& path, const EncodeOptions& options,
                 EncodeReport* report) {
    std::vector<unsigned char> bytes = encode_image(image, options, report);
    std::string tmp = path + ".tmp" + std::to_string(::getpid());
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f) throw OutputError(path, "cannot open for writing");
        f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
        f.flush();
        if (!f) {
            f.close();
            std::remove(tmp.c_str());
            throw OutputError(path, "write failed (disk full?)");
        }
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw OutputError(path, "cannot rename the temporary file into place");
    }
}

Image read_exr(const std::string& path, bool* srgb_encoded) {
    std::ifstream probe(path, std::ios::binary);
    unsigned char magic[8] = {0};
    probe.read(reinterpret_cast<char*>(magic), 8);
    const bool png = probe.gcount() == 8 && magic[0] == 0x89 && magic[1] == 'P' &&
                     magic[2] == 'N' && magic[3] == 'G';
    if (srgb_encoded) *srgb_encoded = png;
    if (!png) return decode_exr_file(path);
    int w = 0, h = 0, channels = 0;
    std::unique_ptr<unsigned char, void (*)(void*)> data(
        stbi_load(path.c_str(), &w, &h, &channels, 3), stbi_image_free);
    if (!data || w <= 0 || h <= 0 || w > 65536 || h > 65536)
        throw OutputError(path, "not a readable PNG of sane size");
    Image img(w, h);
    for (size_t i = 0; i < img.pixels.size(); ++i)
        img.pixels[i] =
            Color(data.get()[3 * i], data.get()[3 * i + 1], data.get()[3 * i + 2]) / 255.0f;
    return img;
}

}  // namespace pbgi
