#pragma once
/// Screen-space irradiance caching for the camera gather: gathers run at "anchor" pixels and every
/// camera sample on the same surface interpolates them (bilinearly, in film space), so gathers no
/// longer scale with pixels x spp. The anchors form a hierarchy: the grid of `gather_spacing`
/// first, refined by halves (down to spacing 4, or 2 under a grid of 4) wherever a sample's
/// anchors lie on another surface (crease, silhouette, depth jump) or farther than their
/// irradiance-cache radius (Ward's R_i times `tolerance`: corners, contacts). Anchors are gathered
/// lazily, so a flat wall costs one gather per coarse cell and only edges pay for fine ones.
/// Samples that no level serves gather themselves and share those gathers with the samples of
/// the 3x3 pixels around on the same surface. Indirect light is smooth, which is what makes this
/// safe; `gather_spacing` = 1 turns it off.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "gather/gather.h"
#include "raytrace/raytracer.h"
#include "render/camera.h"

namespace pbgi {

/// Counters of the anchor hierarchy, for the stats report.
struct AnchorStats {
    int64_t anchors = 0;  ///< anchor gathers made (all levels)
    int64_t refined = 0;  ///< lookups refined because the anchors disagreed
    void add(const AnchorStats& o) {
        anchors += o.anchors;
        refined += o.refined;
    }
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
    bool find(const Vec3& p, const Vec3& n, float reach, Color& irradiance,
              Color* schlick = nullptr) const;
    /// Adds the stored gathers on the surface of (p, n) within `reach`, weighted by inverse
    /// distance, to `weight`, `sum` and `schlick_sum` (their Schlick moments).
    void blend(const Vec3& p, const Vec3& n, float reach, float& weight, Color& sum,
               Color& schlick_sum) const;
    /// Stores a gather (the oldest is replaced once kMax are held).
    void add(const Vec3& p, const Vec3& n, const Color& irradiance, const Color& schlick);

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
        Color irradiance, schlick;
    };
    Entry entries_[kMax];
    int count_ = 0, next_ = 0;
};

/// Lazily gathered anchors for one image tile and the pixels around it.
class ScreenIrradiance {
  public:
    /// `spacing`: the coarsest anchor grid (pixels, a power of two is best); `tolerance`: an
    /// anchor serves samples within tolerance x the harmonic mean distance of the surfaces its
    /// gather saw (Ward's irradiance-cache radius), so corners and contacts refine.
    ScreenIrradiance(int spacing, float tolerance) : spacing_(spacing), tolerance_(tolerance) {}

    /// Prepares for samples in the tile [x0, x1) x [y0, y1) of a width x height image (anchors
    /// of earlier tiles of the same image are reused, its own gathers forgotten).
    void begin_tile(int x0, int y0, int x1, int y1, int width, int height);

    /// Interpolated irradiance for a sample at film position `film` whose hit is (p, n, distance),
    /// gathering the anchors it needs; false when no level has enough anchors on its surface.
    /// With `schlick`, also the interpolated Schlick moment (Gatherer::schlick_moment), for glossy
    /// receivers' diffuse part.
    bool lookup(Vec2 film, const Vec3& p, const Vec3& n, float distance, const CameraRays& camera,
                const RayTracer& tracer, Gatherer& gatherer, GatherStats* stats,
                AnchorStats* anchor_stats, Color& irradiance, Color* schlick = nullptr);

    /// The gathers that samples in pixel (x, y) and its 8 neighbours made themselves (where no
    /// anchor level served them: creases, silhouettes) on the surface of (p, n) within `reach`
    /// (a quarter of it for the neighbours'), blended by inverse distance; so a crease costs a
    /// gather per few pixels, not one per pixel. With `schlick`, their Schlick moment too.
    bool find_own(int x, int y, const Vec3& p, const Vec3& n, float reach, Color& irradiance,
                  Color* schlick = nullptr) const;
    /// Stores a sample's own gather (and its Schlick moment) for pixel (x, y) of the tile.
    void add_own(int x, int y, const Vec3& p, const Vec3& n, const Color& irradiance,
                 const Color& schlick);

  private:
    enum class State : uint8_t { Unknown, Valid, Missed };
    struct Anchor {
        State state = State::Unknown;
        Vec3 position, normal;
        Color irradiance, schlick;
        float valid_radius;  ///< tolerance x harmonic mean distance of what the gather saw
    };
    /// The anchor at pixel (px, py), gathered on first use; null when its ray misses or it lies
    /// outside the image.
    const Anchor* anchor(int px, int py, const CameraRays& camera, const RayTracer& tracer,
                         Gatherer& gatherer, GatherStats* stats, AnchorStats* anchor_stats);

    int spacing_;
    float tolerance_;
    int width_ = 0, height_ = 0;
    int rx0_ = 0, ry0_ = 0, rw_ = 0, rh_ = 0;  ///< the pixel region anchors may come from
    std::vector<Anchor> anchors_;
    /// Every anchor gathered since the image began, by pixel: tiles share the anchors on their
    /// borders (an anchor is a function of its pixel alone, so the image is the same whichever
    /// tile gathers it first, and for any thread count).
    std::unordered_map<uint64_t, Anchor> kept_;
    int tx0_ = 0, ty0_ = 0, tw_ = 0, th_ = 0;  ///< the tile
    std::vector<PixelGathers> own_;            ///< per pixel of the tile
};

}  // namespace pbgi
