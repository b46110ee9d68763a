#pragma once
/// Decoding of glTF texture images (PNG and JPEG only, through stb_image) into linear textures.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "scene/texture.h"

namespace pbgi {

/// An 8-bit RGBA image as stored in the file (row 0 at the top).
struct Rgba8Image {
    int width = 0, height = 0;
    std::vector<uint8_t> pixels;  ///< width x height x 4 bytes
};

/// Decodes PNG or JPEG bytes to RGBA8. The header is read first so that an image over
/// `max_pixels` (width x height) is refused before its pixels are allocated. Throws InvalidScene
/// naming `where`.
Rgba8Image decode_image(const uint8_t* data, size_t size, uint64_t max_pixels,
                        const std::string& where);

/// Converts RGBA8 pixels to a float texture; RGB is sRGB-decoded when `srgb` (colour textures),
/// kept as stored otherwise (data textures); alpha is always linear.
Texture texture_from_rgba8(const uint8_t* pixels, int width, int height, bool srgb);

}  // namespace pbgi
