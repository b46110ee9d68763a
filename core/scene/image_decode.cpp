#include "scene/image_decode.h"

#include <stb/stb_image.h>

#include <climits>
#include <cstring>
#include <memory>

#include "util/error.h"

namespace pbgi {
namespace {

bool is_png(const uint8_t* d, size_t n) {
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    return n >= 8 && std::memcmp(d, sig, 8) == 0;
}

bool is_jpeg(const uint8_t* d, size_t n) {
    return n >= 3 && d[0] == 0xff && d[1] == 0xd8 && d[2] == 0xff;
}

std::string stb_reason() {
    const char* r = stbi_failure_reason();
    return r ? r : "unknown error";
}

}  // namespace

Rgba8Image decode_image(const uint8_t* data, size_t size, uint64_t max_pixels,
                        const std::string& where) {
    if (!data || size == 0) throw InvalidScene(where, "image data is empty");
    // stb_image knows many more formats; glTF allows only these two, so the rest stays unreachable.
    if (!is_png(data, size) && !is_jpeg(data, size))
        throw InvalidScene(where, "image is neither PNG nor JPEG");
    if (size > size_t(INT_MAX))
        throw InvalidScene(where, "image of " + std::to_string(size) + " bytes is too large");
    int w = 0, h = 0, comp = 0;
    if (!stbi_info_from_memory(data, int(size), &w, &h, &comp))
        throw InvalidScene(where, "cannot read the image header: " + stb_reason());
    uint64_t pixels = uint64_t(w) * uint64_t(h);
    if (w <= 0 || h <= 0 || pixels > max_pixels)
        throw InvalidScene(where, "image " + std::to_string(w) + " x " + std::to_string(h) +
                                      " is over the limit of " + std::to_string(max_pixels) +
                                      " pixels");
    int lw = 0, lh = 0, lc = 0;
    std::unique_ptr<stbi_uc, void (*)(void*)> decoded(
        stbi_load_from_memory(data, int(size), &lw, &lh, &lc, 4), stbi_image_free);
    if (!decoded) throw InvalidScene(where, "cannot decode the image: " + stb_reason());
    if (lw != w || lh != h) throw InvalidScene(where, "image size changed while decoding");
    Rgba8Image out;
    out.width = w;
    out.height = h;
    out.pixels.assign(decoded.get(), decoded.get() + size_t(pixels) * 4);
    return out;
}

Texture texture_from_rgba8(const uint8_t* pixels, int width, int height, bool srgb) {
    float lut[256];
    for (int i = 0; i < 256; ++i) {
        float v = float(i) / 255.0f;
        lut[i] = srgb ? srgb_to_linear(v) : v;
    }
    Texture t;
    t.width = width;
    t.height = height;
    const size_t n = size_t(width) * size_t(height);
    t.texels.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const uint8_t* p = pixels + 4 * i;
        t.texels[i] = Vec4(lut[p[0]], lut[p[1]], lut[p[2]], float(p[3]) / 255.0f);
    }
    return t;
}

}  // namespace pbgi
