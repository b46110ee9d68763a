#include "scene/texture.h"

#include <algorithm>
#include <cmath>

namespace pbgi {
namespace {

int wrap_index(int i, int n, WrapMode mode) {
    switch (mode) {
        case WrapMode::ClampToEdge:
            return std::clamp(i, 0, n - 1);
        case WrapMode::MirroredRepeat: {
            int period = 2 * n;
            int m = ((i % period) + period) % period;
            return m < n ? m : period - 1 - m;
        }
        case WrapMode::Repeat:
        default:
            return ((i % n) + n) % n;
    }
}

}  // namespace

Vec4 Texture::sample(Vec2 uv) const {
    if (width <= 0 || height <= 0 || texels.empty()) return Vec4(1.0f);
    if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) uv = Vec2(0.0f);
    // Keep the coordinates small before the float-to-int conversion; wrapping is periodic anyway.
    float x = float(std::fmod(double(uv.x), 2.0)) * float(width) - 0.5f;
    float y = float(std::fmod(double(uv.y), 2.0)) * float(height) - 0.5f;
    if (wrap_s == WrapMode::ClampToEdge) x = std::clamp(uv.x, 0.0f, 1.0f) * float(width) - 0.5f;
    if (wrap_t == WrapMode::ClampToEdge) y = std::clamp(uv.y, 0.0f, 1.0f) * float(height) - 0.5f;
    float fx = std::floor(x), fy = std::floor(y);
    float tx = x - fx, ty = y - fy;
    int x0 = int(fx), y0 = int(fy);
    auto at = [&](int i, int j) {
        return texels[size_t(wrap_index(j, height, wrap_t)) * size_t(width) +
                      size_t(wrap_index(i, width, wrap_s))];
    };
    Vec4 top = glm::mix(at(x0, y0), at(x0 + 1, y0), tx);
    Vec4 bottom = glm::mix(at(x0, y0 + 1), at(x0 + 1, y0 + 1), tx);
    return glm::mix(top, bottom, ty);
}

float srgb_to_linear(float v) {
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float v) {
    if (!(v > 0.0f)) return 0.0f;
    if (v >= 1.0f) return 1.0f;
    return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

}  // namespace pbgi
