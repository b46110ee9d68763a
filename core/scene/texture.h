#pragma once
/// Decoded texture images and their bilinear lookup with glTF sampler wrap modes.
#include <string>
#include <vector>

#include "math/vecmath.h"

namespace pbgi {

/// glTF sampler wrap modes (10497 REPEAT, 33071 CLAMP_TO_EDGE, 33648 MIRRORED_REPEAT).
enum class WrapMode { Repeat, ClampToEdge, MirroredRepeat };

/// An RGBA float image, already linear: colour textures are sRGB-decoded at load time, data
/// textures (metallic-roughness) are kept as stored.
struct Texture {
    int width = 0, height = 0;
    std::vector<Vec4> texels;  ///< row-major, row 0 is the top of the image (glTF v = 0)
    WrapMode wrap_s = WrapMode::Repeat, wrap_t = WrapMode::Repeat;
    std::string name;

    /// Bilinear lookup at glTF texture coordinates (u right, v down).
    Vec4 sample(Vec2 uv) const;
};

/// The glTF sRGB transfer function, decoded to linear.
float srgb_to_linear(float v);
/// Linear to sRGB-encoded, for 8-bit output.
float linear_to_srgb(float v);

}  // namespace pbgi
