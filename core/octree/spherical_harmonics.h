#pragma once
/// Real spherical harmonics up to order 2 (9 coefficients), used to store a cluster's projected
/// area and emitted power as functions of direction (Christensen 2008, sec. 4.2).
#include <array>

#include "math/vecmath.h"

namespace pbgi {

using Sh9 = std::array<float, 9>;

/// The 9 basis functions at unit direction d.
inline Sh9 sh_basis(const Vec3& d) {
    return {0.282095f,
            0.488603f * d.y,
            0.488603f * d.z,
            0.488603f * d.x,
            1.092548f * d.x * d.y,
            1.092548f * d.y * d.z,
            0.315392f * (3.0f * d.z * d.z - 1.0f),
            1.092548f * d.x * d.z,
            0.546274f * (d.x * d.x - d.y * d.y)};
}

/// Coefficients of max(0, n . w) (a clamped cosine around unit n), scaled by `weight`:
/// zonal factors pi, 2pi/3, pi/4 per band (Ramamoorthi and Hanrahan 2001).
inline Sh9 sh_clamped_cosine(const Vec3& n, float weight) {
    Sh9 y = sh_basis(n);
    const float band[9] = {kPi,     2 * kPi / 3, 2 * kPi / 3, 2 * kPi / 3, kPi / 4,
                           kPi / 4, kPi / 4,     kPi / 4,     kPi / 4};
    for (int i = 0; i < 9; ++i) y[i] *= band[i] * weight;
    return y;
}

/// Evaluates coefficients c at unit direction d.
inline float sh_eval(const float* c, const Sh9& basis) {
    float s = 0.0f;
    for (int i = 0; i < 9; ++i) s += c[i] * basis[i];
    return s;
}

}  // namespace pbgi
