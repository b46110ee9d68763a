#include "support/bsdf_quadrature.h"

#include <algorithm>
#include <cmath>

namespace pbgi::test {
namespace {

// Density over wi of reflecting wo about a half vector drawn from D(h) cos(theta_h).
double ggx_reflection_density(double alpha, const Vec3& wo, const Vec3& wi) {
    const Vec3 sum = wo + wi;
    const float len = glm::length(sum);
    if (!(len > 0.0f)) return 0.0;
    const Vec3 h = sum / len;
    if (h.z <= 0.0f) return 0.0;
    const double a2 = alpha * alpha, c2 = double(h.z) * h.z;
    const double d = c2 * (a2 - 1.0) + 1.0;
    const double D = a2 / (M_PI * d * d);
    return D * h.z / (4.0 * std::max(1e-12, double(glm::dot(wo, h))));
}

}  // namespace

Vec3 hemisphere_direction(float cos_theta, float phi) {
    const float s = std::sqrt(std::max(0.0f, 1.0f - cos_theta * cos_theta));
    return Vec3(s * std::cos(phi), s * std::sin(phi), cos_theta);
}

void hemisphere_quadrature(double alpha, const Vec3& wo,
                           const std::function<void(const Vec3&, double)>& visit, int n) {
    const double cell = 1.0 / (double(n) * n);
    auto weight = [&](const Vec3& wi) {  // 1 / (p_cos + p_ggx) per point
        return cell / (wi.z / M_PI + ggx_reflection_density(alpha, wo, wi));
    };
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const double u = (i + 0.5) / n, v = (j + 0.5) / n;
            // Cosine-mapped grid: cos(theta) = sqrt(1 - u).
            const Vec3 wc = hemisphere_direction(float(std::sqrt(1.0 - u)), float(2.0 * M_PI * v));
            if (wc.z > 0.0f) visit(wc, weight(wc));
            // GGX-mapped grid: tan^2(theta_h) = alpha^2 u / (1 - u).
            const double t2 = alpha * alpha * u / (1.0 - u);
            const Vec3 h =
                hemisphere_direction(float(1.0 / std::sqrt(1.0 + t2)), float(2.0 * M_PI * v));
            const Vec3 wh = 2.0f * glm::dot(wo, h) * h - wo;
            if (wh.z > 0.0f && glm::dot(wo, h) > 0.0f) visit(wh, weight(wh));
        }
    }
}

glm::dvec3 quadrature_albedo(const Bsdf& bsdf, const Vec3& wo, int n) {
    glm::dvec3 total(0.0);
    hemisphere_quadrature(
        bsdf.alpha(), wo,
        [&](const Vec3& wi, double w) { total += glm::dvec3(bsdf.eval(wo, wi) * wi.z) * w; }, n);
    return total;
}

}  // namespace pbgi::test
