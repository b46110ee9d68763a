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

/// A glossy square panel (side 1, z = 0, facing +z, base `base`, the given metallic and
/// roughness) in an open room of diffuse walls: back (y = 1, albedo 0.8), left (x = -1.5, red)
/// and right (x = 1.5, green), z in [0, 2]. A spot light at (0, -1, 1.2) aims at the panel only
/// (outer cone 0.4 rad), so its reflection lights the back wall; a point light at (0, 0.3, 1.9)
/// lights the walls, which the panel then reflects towards glossy_panel_camera().
Scene glossy_panel_scene(float metallic = 1.0f, float roughness = 0.3f,
                         Color base = Color(0.9f, 0.9f, 0.9f));
/// Looks at the panel's centre from (0, -1.6, 1); the mirror direction there meets the back wall.
Camera glossy_panel_camera();

/// A Cornell-like box [-1, 1] x [-1, 1] x [0, 2], open at y = -1: diffuse white back wall and
/// ceiling, red left and green right walls, a glossy floor (base 0.8, `metallic`, `roughness`)
/// and a square area light (side 0.5, radiance `le`) just below the ceiling, facing down.
Scene glossy_floor_box(float metallic = 0.5f, float roughness = 0.3f, float le = 12.0f);
/// Looks into glossy_floor_box from its open side.
Camera glossy_floor_camera();

/// PBGI at bounces 1, 4 spp, 20k surfels and microbuffer `res`: the glossy scenes' test settings.
RenderSettings glossy_pbgi_settings(int res);
/// The path-traced reference for them at bounces 1.
RenderSettings glossy_reference_settings(int spp, uint32_t seed = 0);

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
