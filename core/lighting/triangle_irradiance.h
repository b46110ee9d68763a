#pragma once
/// The unoccluded irradiance of an emissive triangle, the analytic half of every camera sample's
/// direct light: Lambert's polygon formula as math/spherical_polygon's polygon_irradiance, made
/// cheaper where a render spends it (each vertex direction normalised once, one division per
/// edge, no clipping above the horizon, and a polynomial atan2 instead of libm's).
#include <cmath>

#include "math/spherical_polygon.h"
#include "math/vecmath.h"

namespace pbgi {

/// atan2(y, x) for y >= 0 and (x, y) != 0, in [0, pi]. Octant reduction to |q| <= tan(pi/8), then
/// a degree-23 odd polynomial (Chebyshev fit of atan(q)/q in q^2): relative error below 2e-15
/// against std::atan2 (tests/unit/test_direct.cpp measures it), about 1.5x faster than glibc's.
inline double atan2_upper(double y, double x) {
    const double ax = std::abs(x);
    const bool steep = y > ax;
    const double r = steep ? ax / y : y / ax;   // in [0, 1]
    const bool high = r > 0.41421356237309503;  // tan(pi/8)
    const double q = high ? (r - 1.0) / (r + 1.0) : r;
    const double z = q * q;
    double poly = -0.19440506095997986;
    poly = poly * z + 0.2038582642659699;
    poly = poly * z - 0.1170340163080235;
    poly = poly * z + 0.07341770445111355;
    poly = poly * z - 0.068670070893452909;
    poly = poly * z + 0.077094043893461459;
    poly = poly * z - 0.09091799063950165;
    poly = poly * z + 0.11111137440136799;
    poly = poly * z - 0.14285714655446277;
    poly = poly * z + 0.20000000001076199;
    poly = poly * z - 0.33333333333317655;
    poly = poly * z + 0.99999999999999911;
    double t = q * poly + (high ? 0.78539816339744828 : 0.0);  // + pi/4: atan(r) = pi/4 + atan(q)
    if (steep) t = 1.5707963267948966 - t;
    if (x < 0.0) t = 3.1415926535897931 - t;
    return t;
}

/// polygon_irradiance(p, n, {v0, v1, v2}, 3): the integral of max(0, n . w) over the directions
/// w from p through the triangle, clipped to n's hemisphere. Same sums in double (a small or far
/// triangle's edge terms cancel to its size), with atan2_upper: within 1e-6 relative of
/// polygon_irradiance (tested).
inline float triangle_irradiance(const Vec3& p, const Vec3& n, const Vec3& v0, const Vec3& v1,
                                 const Vec3& v2) {
    const Vec3 in[3] = {v0, v1, v2};
    Vec3 clipped[4];
    const Vec3* poly = in;
    int m = 3;
    // Clipping keeps a polygon wholly above the horizon as it is; only a crossing one needs it.
    if (glm::dot(n, v0 - p) < 0.0f || glm::dot(n, v1 - p) < 0.0f || glm::dot(n, v2 - p) < 0.0f) {
        m = clip_to_hemisphere(p, n, in, 3, clipped);
        if (m < 3) return 0.0f;
        poly = clipped;
    }
    glm::dvec3 u[4];
    for (int i = 0; i < m; ++i) u[i] = glm::normalize(glm::dvec3(poly[i] - p));
    // E = 1/2 sum_i theta_i (n . unit(r_i x r_{i+1})).
    const glm::dvec3 nd(n);
    double sum = 0.0;
    for (int i = 0; i < m; ++i) {
        const glm::dvec3& a = u[i];
        const glm::dvec3& b = u[i + 1 == m ? 0 : i + 1];
        const glm::dvec3 c = glm::cross(a, b);
        const double len = std::sqrt(glm::dot(c, c));
        if (len < 1e-300) continue;
        sum += atan2_upper(len, glm::dot(a, b)) * glm::dot(nd, c) / len;
    }
    return float(0.5 * std::abs(sum));
}

}  // namespace pbgi
