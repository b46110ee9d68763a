#pragma once
/// Vector types and small geometric helpers. Colour is linear Rec.709 RGB, scene-referred,
/// everywhere in pbgi; sRGB encoding happens only when writing 8-bit PNG.
#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>

namespace pbgi {

using Vec2 = glm::vec2;
using Vec3 = glm::vec3;
using Vec4 = glm::vec4;
using Mat4 = glm::mat4;
/// Linear Rec.709 RGB radiance, irradiance or reflectance.
using Color = glm::vec3;

constexpr float kPi = 3.14159265358979323846f;
constexpr float kInvPi = 0.31830988618379067154f;

/// Axis-aligned bounding box; empty when lo > hi.
struct Bounds3 {
    Vec3 lo{INFINITY}, hi{-INFINITY};
    void expand(const Vec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    void expand(const Bounds3& b) {
        lo = glm::min(lo, b.lo);
        hi = glm::max(hi, b.hi);
    }
    bool empty() const { return !(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z); }
    Vec3 center() const { return 0.5f * (lo + hi); }
    Vec3 extent() const { return empty() ? Vec3(0) : hi - lo; }
    float diagonal() const { return glm::length(extent()); }
};

/// Builds an orthonormal basis (t, b) around unit n (Duff et al. 2017, branchless).
inline void orthonormal_basis(const Vec3& n, Vec3& t, Vec3& b) {
    float sign = std::copysign(1.0f, n.z);
    float a = -1.0f / (sign + n.z);
    float bb = n.x * n.y * a;
    t = Vec3(1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x);
    b = Vec3(bb, sign + n.y * n.y * a, -n.y);
}

/// Local shading frame with z along the normal.
struct Frame {
    Vec3 t, b, n;
    static Frame from_normal(const Vec3& n) {
        Frame f;
        f.n = n;
        orthonormal_basis(n, f.t, f.b);
        return f;
    }
    Vec3 to_local(const Vec3& v) const {
        return Vec3(glm::dot(v, t), glm::dot(v, b), glm::dot(v, n));
    }
    Vec3 to_world(const Vec3& v) const { return v.x * t + v.y * b + v.z * n; }
};

inline bool all_finite(const Vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
inline float max_component(const Vec3& v) { return std::max(v.x, std::max(v.y, v.z)); }
inline float luminance(const Color& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

/// Deterministic 32-bit hash (lowbias32), used to derive per-pixel, per-sample random streams.
inline uint32_t hash_u32(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}
/// Maps a 32-bit integer to [0, 1).
inline float u32_to_unit(uint32_t x) { return float(x >> 8) * (1.0f / 16777216.0f); }

}  // namespace pbgi
