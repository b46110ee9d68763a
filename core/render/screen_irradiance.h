#pragma once
/// Screen-space irradiance caching for the camera gather: gathers run at a sparse grid of "anchor"
/// pixels and every camera sample on the same surface interpolates them (bilinearly, in film
/// space), so gathers no longer scale with pixels x spp. Samples whose anchors lie on another
/// surface (crease, silhouette, depth jump) gather themselves. Indirect light is smooth, which is
/// what makes this safe; `gather_spacing` = 1 turns it off.
#include <vector>

#include "gather/gather.h"
#include "raytrace/raytracer.h"
#include "render/camera.h"

namespace pbgi {

/// Anchors and their irradiance for one image tile.
class ScreenIrradiance {
  public:
    explicit ScreenIrradiance(int spacing) : spacing_(spacing) {}

    /// Gathers at every anchor pixel (multiples of the spacing) whose bilinear footprint reaches
    /// the tile [x0, x1) x [y0, y1) of a width x height image.
    void build(int x0, int y0, int x1, int y1, int width, int height, const CameraRays& camera,
               const RayTracer& tracer, Gatherer& gatherer, GatherStats* stats);

    /// Interpolated irradiance for a sample at film position `film` whose hit is (p, n, distance);
    /// false when too few anchors lie on the same surface.
    bool lookup(Vec2 film, const Vec3& p, const Vec3& n, float distance, const CameraRays& camera,
                Color& irradiance) const;

  private:
    struct Anchor {
        bool valid = false;
        Vec3 position, normal;
        Color irradiance;
    };
    const Anchor* anchor(int ax, int ay) const;

    int spacing_;
    int ax0_ = 0, ay0_ = 0, nx_ = 0, ny_ = 0;  ///< anchor grid origin (in anchor units) and size
    std::vector<Anchor> anchors_;
};

}  // namespace pbgi
