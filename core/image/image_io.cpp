// Image encoding with OpenImageIO: fixed formats, checked dimensions, every return value and
// geterror() checked, NaN removed before writing (OIIO 2.4 writers are not hardened).
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "image/image.h"
#include "scene/texture.h"
#include "util/error.h"

namespace pbgi {
namespace {

constexpr float kHalfMax = 65504.0f;

// Interleaves beauty + AOVs into one float buffer with finite values only.
std::vector<float> interleave(const Image& image, const EncodeOptions& options,
                              std::vector<std::string>& names, EncodeReport& report) {
    names = {"R", "G", "B"};
    std::vector<const Aov*> layers;
    if (options.format == ImageFormat::Exr && options.write_aovs) {
        for (const Aov& a : image.aovs) {
            layers.push_back(&a);
            for (const std::string& c : a.channel_names) names.push_back(a.name + "." + c);
        }
    }
    const size_t n = size_t(image.width) * size_t(image.height);
    const size_t nc = names.size();
    std::vector<float> buf(n * nc);
    auto clean = [&](float v) {
        if (!std::isfinite(v)) {
            ++report.nonfinite_replaced;
            return 0.0f;
        }
        if (options.half && options.format == ImageFormat::Exr && std::abs(v) > kHalfMax) {
            ++report.saturated;
            return std::copysign(kHalfMax, v);
        }
        return v;
    };
    for (size_t i = 0; i < n; ++i) {
        float* out = &buf[i * nc];
        for (int c = 0; c < 3; ++c) out[c] = clean(image.pixels[i][c]);
        size_t k = 3;
        for (const Aov* a : layers) {
            size_t ac = a->channel_names.size();
            for (size_t c = 0; c < ac; ++c) out[k++] = clean(a->data[i * ac + c]);
        }
    }
    return buf;
}

void write_with(OIIO::ImageOutput& out, const std::string& target, const Image& image,
                const EncodeOptions& options, EncodeReport& report) {
    std::vector<std::string> names;
    std::vector<float> buf = interleave(image, options, names, report);
    const int nc = int(names.size());
    if (options.format == ImageFormat::Png) {
        OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
        spec.attribute("oiio:ColorSpace", "sRGB");
        std::vector<unsigned char> bytes(buf.size());
        for (size_t i = 0; i < buf.size(); ++i)
            bytes[i] = (unsigned char)std::lround(linear_to_srgb(buf[i]) * 255.0f);
        if (!out.open(target, spec) || !out.write_image(OIIO::TypeDesc::UINT8, bytes.data()) ||
            !out.close())
            throw OutputError(target, "PNG write failed: " + out.geterror());
        return;
    }
    OIIO::ImageSpec spec(image.width, image.height, nc,
                         options.half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    spec.attribute("compression", "zip");
    spec.attribute("oiio:ColorSpace", "Linear");
    if (!out.open(target, spec) || !out.write_image(OIIO::TypeDesc::FLOAT, buf.data()) ||
        !out.close())
        throw OutputError(target, "EXR write failed: " + out.geterror());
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
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    std::string name = std::string("memory.") + extension(options.format);
    auto out = OIIO::ImageOutput::create(name);
    if (!out) throw OutputError(name, "no OpenImageIO writer: " + OIIO::geterror());
    if (!out->supports("ioproxy") || !out->set_ioproxy(&proxy))
        throw OutputError(name, "the writer cannot encode to memory");
    write_with(*out, name, image, options, local);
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
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw OutputError(path, "cannot read: " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.width > 65536 || spec.height > 65536 ||
        spec.nchannels < 3)
        throw OutputError(path, "not an RGB image of sane size");
    if (srgb_encoded) {
        // OIIO tags 8-bit PNG/JPEG "sRGB" and EXR linear ("Linear", "lin_srgb", "lin_rec709").
        std::string cs = spec.get_string_attribute("oiio:ColorSpace");
        std::transform(cs.begin(), cs.end(), cs.begin(), ::tolower);
        *srgb_encoded = cs.rfind("lin", 0) != 0 && cs.find("srgb") != std::string::npos;
    }
    std::vector<float> buf(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
    if (!in->read_image(OIIO::TypeDesc::FLOAT, buf.data()))
        throw OutputError(path, "read failed: " + in->geterror());
    Image img(spec.width, spec.height);
    for (size_t i = 0; i < img.pixels.size(); ++i)
        img.pixels[i] = Color(buf[i * spec.nchannels], buf[i * spec.nchannels + 1],
                              buf[i * spec.nchannels + 2]);
    in->close();
    return img;
}

}  // namespace pbgi
