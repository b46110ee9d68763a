#pragma once
/// Deterministic quadrature over the hemisphere for BRDF tests, independent of Bsdf::sample and
/// Bsdf::pdf: the hemisphere is covered twice, once with a cosine-mapped grid and once with a grid
/// mapped through the GGX half-vector distribution D(h) cos(theta_h) about wo, and each point is
/// weighted by the balance heuristic of the two grid densities (computed from their formulas).
/// The integrand over either density stays bounded even for alpha = 2e-3.
#include <functional>

#include "material/bsdf.h"

namespace pbgi::test {

/// Calls visit(wi, w) for every point; sum of w g(wi) approximates the integral of g over the
/// upper hemisphere. n x n points per grid.
void hemisphere_quadrature(double alpha, const Vec3& wo,
                           const std::function<void(const Vec3&, double)>& visit, int n = 384);

/// Directional albedo of bsdf for wo by hemisphere_quadrature: integral of f(wo, wi) cos.
glm::dvec3 quadrature_albedo(const Bsdf& bsdf, const Vec3& wo, int n = 384);

/// Unit direction with z = cos_theta at azimuth phi.
Vec3 hemisphere_direction(float cos_theta, float phi);

}  // namespace pbgi::test
