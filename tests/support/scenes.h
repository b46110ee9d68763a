#pragma once
/// Analytic test scenes built in code, and a one-call render helper for tests.
#include "render/renderer.h"
#include "scene/scene.h"

namespace pbgi::test {

/// A diffuse square of side `size` in the z = 0 plane, centred at the origin, facing +z.
Scene plane_scene(float albedo, float size = 10.0f);

/// A closed axis-aligned box [-h, h]^3 with inward-facing walls of albedo rho emitting `le`.
Scene furnace_box(float rho, float le, float h = 1.0f);

/// An emitting square (side s, radiance le, facing -z) at height d above a receiving square (side
/// s, albedo rho, facing +z) at z = 0, both centred on the z axis. Optionally an opaque plate
/// (side 1.5 s, albedo 0.5, both faces) halfway between.
Scene parallel_squares(float s, float d, float rho, float le, bool plate = false);

/// An orthographic camera at height `height` above the origin looking down -z, framing
/// `half` x `half` world units (half extents).
Camera top_down_camera(float height, float half);

/// A perspective camera inside furnace_box looking at a corner region of the walls.
Camera inside_box_camera();

/// The furnace's analytic pixel value: sum of rho^k for k = 0..bounces+1 (emission, direct and
/// `bounces` indirect bounces).
double furnace_expected(double rho, int bounces);

/// Renders with the given settings; width x height pixels.
RenderResult render_scene(const Scene& scene, const Camera& camera, int width, int height,
                          const RenderSettings& settings);

/// Irradiance-independent check helpers.
bool image_finite(const Image& image);
Color image_mean(const Image& image);

/// Point-to-parallel-square view factor: a differential area under the centre of a square of
/// side s at height h (Howell's catalogue, corner formula x 4).
double view_factor_point_square(double s, double h);

}  // namespace pbgi::test
