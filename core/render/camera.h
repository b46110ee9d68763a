#pragma once
/// Camera ray generation and the default camera that frames a scene.
#include "raytrace/raytracer.h"
#include "scene/scene.h"

namespace pbgi {

/// Generates primary rays for an image of width x height. The image's aspect always wins over
/// the file's aspectRatio, so a camera never distorts.
class CameraRays {
  public:
    CameraRays(const Camera& camera, int width, int height);
    /// Ray through film position (x, y) in pixels, (0, 0) at the top-left corner.
    Ray generate(float x, float y) const;
    /// World-space width of one pixel at `distance` along a ray.
    float footprint(float distance) const;

  private:
    Camera cam_;
    Vec3 right_;
    int width_, height_;
    float tan_half_y_, aspect_;
};

/// A perspective camera looking down -Z at the scene's bounds, framing them with a margin.
Camera default_camera(const Bounds3& bounds);

/// Picks camera `index` from the scene, or the default camera when index < 0 and the scene has
/// none; throws InvalidSettings when index is out of range.
Camera select_camera(const Scene& scene, int index);

}  // namespace pbgi
