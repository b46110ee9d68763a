#pragma once
/// Exact integrals over polygons seen from a point: the cosine-weighted solid angle (Lambert's
/// polygon formula), used for area-light irradiance and the microbuffer's per-pixel weights.
#include "math/vecmath.h"

namespace pbgi {

/// Integral of max(0, n . w) dw over the directions w from p through the convex polygon
/// (vertices in either winding; at most 6), i.e. the irradiance from a unit-radiance polygon
/// clipped to n's hemisphere. Exact (Lambert 1760, vector irradiance form).
float polygon_irradiance(const Vec3& p, const Vec3& n, const Vec3* vertices, int count);

/// Clips the convex polygon `in` (`count` vertices) to the half-space dot(n, x - p) >= 0, writing
/// at most count + 1 vertices to `out`; returns their number.
int clip_to_hemisphere(const Vec3& p, const Vec3& n, const Vec3* in, int count, Vec3* out);

/// Solid angle of the rectangle [u0,u1] x [v0,v1] on the plane z = 1 seen from the origin.
double rectangle_solid_angle(double u0, double v0, double u1, double v1);

}  // namespace pbgi
