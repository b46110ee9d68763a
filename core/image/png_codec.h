#pragma once
/// 8-bit RGB PNG encoding through stb_image_write.
#include <string>
#include <vector>

namespace pbgi {

/// A PNG of `rgb` (width x height x 3 bytes, sRGB-encoded, top row first). `target` names the
/// output in errors. Throws OutputError.
std::vector<unsigned char> encode_png(int width, int height, const std::vector<unsigned char>& rgb,
                                      const std::string& target);

}  // namespace pbgi
