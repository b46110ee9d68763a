#include "math/spherical_polygon.h"

#include <algorithm>
#include <cmath>

namespace pbgi {

int clip_to_hemisphere(const Vec3& p, const Vec3& n, const Vec3* in, int count, Vec3* out) {
    int m = 0;
    for (int i = 0; i < count; ++i) {
        const Vec3& a = in[i];
        const Vec3& b = in[(i + 1) % count];
        float da = glm::dot(n, a - p), db = glm::dot(n, b - p);
        if (da >= 0.0f) out[m++] = a;
        if ((da >= 0.0f) != (db >= 0.0f)) {
            float t = da / (da - db);
            out[m++] = a + t * (b - a);
        }
    }
    return m;
}

float polygon_irradiance(const Vec3& p, const Vec3& n, const Vec3* vertices, int count) {
    Vec3 clipped[16];
    int m = clip_to_hemisphere(p, n, vertices, std::min(count, 6), clipped);
    if (m < 3) return 0.0f;
    // E = 1/2 sum_i theta_i (n . unit(r_i x r_{i+1})).
    double sum = 0.0;
    for (int i = 0; i < m; ++i) {
        glm::dvec3 a = glm::normalize(glm::dvec3(clipped[i] - p));
        glm::dvec3 b = glm::normalize(glm::dvec3(clipped[(i + 1) % m] - p));
        glm::dvec3 c = glm::cross(a, b);
        double len = glm::length(c);
        if (len < 1e-300) continue;
        double theta = std::atan2(len, glm::dot(a, b));
        sum += theta * glm::dot(glm::dvec3(n), c / len);
    }
    return float(0.5 * std::abs(sum));
}

double rectangle_solid_angle(double u0, double v0, double u1, double v1) {
    auto f = [](double u, double v) { return std::atan2(u * v, std::sqrt(1.0 + u * u + v * v)); };
    return f(u1, v1) - f(u0, v1) - f(u1, v0) + f(u0, v0);
}

}  // namespace pbgi
