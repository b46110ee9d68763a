// PNG through stb_image_write, its deflate replaced by zlib's (already loaded for OpenEXR):
// stb's own is as fast but makes files about 40% larger than libpng's.
#include "image/png_codec.h"

#include <zlib.h>

#include <cstdlib>

#include "util/error.h"

namespace {

// stb's hook: a zlib stream of `data`, allocated with malloc (stb frees it), or null.
unsigned char* zlib_compress(unsigned char* data, int size, int* out_size, int /*quality*/) {
    uLongf n = compressBound(uLong(size));
    auto* out = static_cast<unsigned char*>(std::malloc(n));
    // Level 6, zlib's and libpng's default: what the OpenImageIO writer used.
    if (out && compress2(out, &n, data, uLong(size), 6) == Z_OK) {
        *out_size = int(n);
        return out;
    }
    std::free(out);
    return nullptr;
}

}  // namespace

// A private copy of the writer (static functions), so Debian's libstb keeps its own symbols.
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#define STBIW_ZLIB_COMPRESS zlib_compress
#define STBI_WRITE_NO_STDIO
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

namespace pbgi {

std::vector<unsigned char> encode_png(int width, int height, const std::vector<unsigned char>& rgb,
                                      const std::string& target) {
    std::vector<unsigned char> bytes;
    auto append = [](void* context, void* data, int size) {
        auto* out = static_cast<std::vector<unsigned char>*>(context);
        const auto* p = static_cast<const unsigned char*>(data);
        out->insert(out->end(), p, p + size);
    };
    if (!stbi_write_png_to_func(append, &bytes, width, height, 3, rgb.data(), width * 3))
        throw OutputError(target, "PNG write failed: stb_image_write could not encode it");
    return bytes;
}

}  // namespace pbgi
