#pragma once
/// OpenEXR encoding and decoding, through OpenEXR's own library (no OpenImageIO: its Debian build
/// links some 260 shared libraries, a third of a second at every process start).
#include <string>
#include <vector>

#include "image/image.h"

namespace pbgi {

/// Pixels ready for a codec: `names.size()` interleaved, already finite floats per pixel.
struct InterleavedPixels {
    int width = 0, height = 0;
    std::vector<std::string> names;
    std::vector<float> values;  ///< width x height x names.size(), row-major, top row first
    ImageMetadata metadata;     ///< header attributes
};

/// A scanline, ZIP-compressed EXR of every channel in `pixels`, 32-bit float or 16-bit half, with
/// `pixels.metadata` in the header.
/// `target` names the output in errors. Throws OutputError.
std::vector<unsigned char> encode_exr(const InterleavedPixels& pixels, bool half,
                                      const std::string& target);

/// The R, G and B channels of any single-part flat EXR (scanline or tiled, any compression, any
/// data window, half/float/uint), as linear RGB. Throws OutputError.
Image decode_exr_file(const std::string& path);

}  // namespace pbgi
