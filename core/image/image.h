#pragma once
/// Render output: a linear RGB beauty image plus named AOV layers.
#include <string>
#include <utility>
#include <vector>

#include "math/vecmath.h"

namespace pbgi {

/// One extra output layer, `channels` floats per pixel (e.g. "direct" RGB, "depth" Z).
struct Aov {
    std::string name;
    std::vector<std::string> channel_names;  ///< e.g. {"R","G","B"} or {"Z"}
    std::vector<float> data;      ///< width x height x channels, row-major, top row first
    bool keeps_infinity = false;  ///< +inf is a value here (depth where nothing was hit)
};

/// What a renderer knows about an image beyond its pixels, written into the EXR header under
/// the names pbrt-v4 and Blender use (PNG carries none).
struct ImageMetadata {
    bool has_camera = false;
    /// OpenEXR `worldToCamera`: to camera space, x right, y up, z the viewing direction
    /// (left-handed). Column-vector convention here; Imath's row-vector form is the same bytes.
    Mat4 world_to_camera{1.0f};
    /// OpenEXR `worldToNDC`: after the divide by w, (0, 0) is the top-left corner of the image
    /// and (1, 1) the bottom-right; z is discarded.
    Mat4 world_to_ndc{1.0f};
    int samples_per_pixel = 0;          ///< `samplesPerPixel` (pbrt-v4); 0: not written
    double render_time_seconds = -1.0;  ///< `renderTimeSeconds` (pbrt-v4); < 0: not written
    /// String attributes in order, e.g. {"software", "pbgi 0.1.0"}, {"pbgi.settings", JSON}.
    std::vector<std::pair<std::string, std::string>> strings;
};

/// Linear Rec.709 RGB image, row-major, top row first.
struct Image {
    int width = 0, height = 0;
    std::vector<Color> pixels;
    std::vector<Aov> aovs;
    /// Coverage per pixel in [0, 1] (the fraction of samples that hit a surface), written as the
    /// EXR's A channel; empty: no alpha. The beauty is premultiplied, as EXR expects.
    std::vector<float> alpha;
    ImageMetadata metadata;

    Image() = default;
    Image(int w, int h) : width(w), height(h), pixels(size_t(w) * size_t(h), Color(0.0f)) {}
    Color& at(int x, int y) { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
    const Color& at(int x, int y) const { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
    /// Adds an AOV of the image's size filled with zeros and returns it.
    Aov& add_aov(const std::string& name, std::vector<std::string> channel_names);
    const Aov* find_aov(const std::string& name) const;
};

/// Output file formats.
enum class ImageFormat { Exr, Png };

/// How to encode an image.
struct EncodeOptions {
    ImageFormat format = ImageFormat::Exr;
    bool half = false;        ///< EXR: 16-bit half floats instead of 32-bit float
    bool write_aovs = true;   ///< EXR: include AOV layers as `name.R` ... channels
    bool write_alpha = true;  ///< EXR: include the A channel when the image has one
};

/// What encoding had to change; values a half can't hold saturate at 65504.
struct EncodeReport {
    long long nonfinite_replaced = 0;  ///< NaN/Inf pixels written as 0 (should never happen)
    long long saturated = 0;           ///< half channels clamped to 65504
};

/// Encodes to memory (for the daemon). Throws OutputError.
std::vector<unsigned char> encode_image(const Image& image, const EncodeOptions& options,
                                        EncodeReport* report = nullptr);
/// Writes to a file through a temporary file and rename, so no partial file is ever visible.
void write_image(const Image& image, const std::string& path, const EncodeOptions& options,
                 EncodeReport* report = nullptr);
/// Picks the format from the file extension (.exr, .png); throws OutputError otherwise.
ImageFormat format_from_path(const std::string& path);

/// Reads the R, G, B channels of an EXR: pbgi's outputs or another renderer's (Cycles writes
/// RGBA ZIP float); an 8-bit PNG comes back as stored (sRGB-encoded, not linearised).
/// `srgb_encoded`, when given, is set for such a PNG, so a caller can warn. Uploads are never
/// opened with it.
Image read_exr(const std::string& path, bool* srgb_encoded = nullptr);

}  // namespace pbgi
