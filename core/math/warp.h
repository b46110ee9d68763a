#pragma once
/// Warps from [0,1)^2 to the disk and the cosine-weighted hemisphere, shared by the path tracer's
/// sampling and the BRDF (material/bsdf).
#include <algorithm>
#include <cmath>

#include "math/vecmath.h"

namespace pbgi {

/// Concentric map of the unit square to the unit disk (Shirley and Chiu 1997), low distortion.
inline Vec2 concentric_disk(Vec2 u) {
    const float ox = 2.0f * u.x - 1.0f, oy = 2.0f * u.y - 1.0f;
    if (ox == 0.0f && oy == 0.0f) return Vec2(0.0f);
    float r, theta;
    if (std::abs(ox) > std::abs(oy)) {
        r = ox;
        theta = 0.25f * kPi * (oy / ox);
    } else {
        r = oy;
        theta = 0.5f * kPi - 0.25f * kPi * (ox / oy);
    }
    return r * Vec2(std::cos(theta), std::sin(theta));
}

/// Cosine-weighted direction about +z (Malley's method); pdf = z / pi per steradian.
inline Vec3 cosine_hemisphere(Vec2 u) {
    const Vec2 d = concentric_disk(u);
    const float z = std::sqrt(std::max(0.0f, 1.0f - d.x * d.x - d.y * d.y));
    return Vec3(d.x, d.y, z);
}

}  // namespace pbgi
