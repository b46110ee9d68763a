#pragma once
/// Closest-hit and occlusion queries over a Scene with Embree 3 (one device per process, robust
/// build). Ray offsets scale with the scene so the same scene at 1e-3 or 1e4 units renders alike.
#include <cstdint>
#include <memory>

#include "scene/scene.h"

namespace pbgi {

/// A ray with origin, unit direction and parametric extent.
struct Ray {
    Vec3 origin;
    Vec3 direction;
    float tmin = 0.0f;
    float tmax = INFINITY;
};

/// What a closest-hit query found, and the surface there.
struct SurfaceHit {
    uint32_t triangle = 0;
    float t = 0.0f;
    Vec3 position;
    Vec3 geometric_normal;   ///< unit, faces the incoming ray
    Vec3 shading_normal;     ///< unit, interpolated, on the same side as geometric_normal
    bool front_face = true;  ///< the ray hit the triangle's front (counter-clockwise) side
    Vec2 uv;
};

/// Embree scene wrapper. Thread-safe for queries after construction.
class RayTracer {
  public:
    explicit RayTracer(const Scene& scene);
    ~RayTracer();
    RayTracer(const RayTracer&) = delete;
    RayTracer& operator=(const RayTracer&) = delete;

    /// Closest hit along the ray, or false.
    bool intersect(const Ray& ray, SurfaceHit& hit) const;
    /// True if anything blocks the open segment from `from` to `to`; both ends are offset.
    bool occluded(const Vec3& from, const Vec3& from_normal, const Vec3& to) const;
    /// Offset distance for spawning rays off a surface at `p`: relative to the scene's size and
    /// to the magnitude of p (float spacing grows with distance from the origin).
    float offset_at(const Vec3& p) const;
    /// Origin moved off the surface along n towards the side `dir` leaves from.
    Vec3 spawn_point(const Vec3& p, const Vec3& n, const Vec3& dir) const;

    const Scene& scene() const { return scene_; }

  private:
    const Scene& scene_;
    float scene_scale_;
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace pbgi
