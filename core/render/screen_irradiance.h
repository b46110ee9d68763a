#pragma once
/// Screen-space irradiance caching for the camera gather: gathers run at a sparse grid of "anchor"
/// pixels and every camera sample on the same surface interpolates them (bilinearly, in film
/// space), so gathers no longer scale with pixels x spp. Samples whose anchors lie on another
/// surface (crease, silhouette, depth jump) gather themselves. Indirect light is smooth, which is
/// what makes this safe; `gather_spacing` = 1 turns it off.
#include <algorithm>
#include <cmath>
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

/// The gathers one pixel's samples made themselves (where the anchors failed them), so further
/// samples of that pixel on the same surface reuse them: a pixel then costs one gather per
/// surface it shows, not one per sample. Samples are within a pixel of each other, far closer
/// than the anchors the cache interpolates across, so the reuse adds no visible error.
class PixelGathers {
  public:
    void clear() { count_ = 0; }
    /// A stored gather on the surface of (p, n) within `reach` world units, if any. Samples of
    /// one pixel on a surface seen at angle theta lie up to about footprint / cos(theta) apart.
    bool find(const Vec3& p, const Vec3& n, float reach, Color& irradiance) const;
    /// Stores a gather (the oldest is replaced once kMax are held).
    void add(const Vec3& p, const Vec3& n, const Color& irradiance);

    /// How far apart one pixel's samples on a surface can be: `footprint` (world width of a
    /// pixel at the hit) over the cosine between normal and view, capped at grazing angles.
    static float reach(float footprint, float view_cos) {
        return kReachFootprints * footprint / std::max(std::abs(view_cos), kMinViewCos);
    }

    static constexpr int kMax = 4;
    static constexpr float kReachFootprints = 1.5f;
    static constexpr float kMinViewCos = 0.25f;

  private:
    struct Entry {
        Vec3 position, normal;
        Color irradiance;
    };
    Entry entries_[kMax];
    int count_ = 0, next_ = 0;
};

}  // namespace pbgi
