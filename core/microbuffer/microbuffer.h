#pragma once
/// The microbuffer (Christensen 2010, sec. 3): a tiny cube of z-ordered faces around a receiver,
/// in the receiver's local frame (z = normal). Only the hemisphere matters, so it keeps the +z face
/// and the four side faces; pixels below the horizon carry zero weight.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "math/vecmath.h"

namespace pbgi {

/// Local direction (not normalised) of face coordinates (u, v) in [-1, 1] on face `face`. Faces:
/// 0 = +z, 1 = +x, 2 = -x, 3 = +y, 4 = -y; side faces use v as z.
inline Vec3 microbuffer_face_point(int face, float u, float v) {
    switch (face) {
        case 0:
            return Vec3(u, v, 1.0f);
        case 1:
            return Vec3(1.0f, u, v);
        case 2:
            return Vec3(-1.0f, u, v);
        case 3:
            return Vec3(u, 1.0f, v);
        default:
            return Vec3(u, -1.0f, v);
    }
}

/// Per-resolution pixel tables, computed once and shared by every microbuffer of that size.
struct MicrobufferLayout {
    int res = 0;
    int pixel_count = 0;             ///< 5 x res x res
    std::vector<Vec3> direction;     ///< unit centre direction per pixel (local frame)
    std::vector<float> solid_angle;  ///< exact solid angle of the whole pixel
    std::vector<float> cos_weight;   ///< exact integral of max(0, cos) over the pixel
    /// Integral of (1 - cos)^5 max(0, cos) over the pixel (kSchlickSubsamples^2 midpoints, scaled
    /// to cos_weight): with cos_weight, what Schlick's Fresnel at the light does to a diffuse lobe.
    std::vector<float> schlick_weight;
    std::vector<float> radius;     ///< angular radius of a disk of the pixel's solid angle
    std::vector<Vec3> subsamples;  ///< kSubsamples^2 unit directions per pixel (disk raster)
    /// Per pixel: the largest distance from its centre direction to one of its subsamples, so a
    /// plane through the origin farther than this from the centre has every subsample on one side.
    std::vector<float> subsample_reach;
    /// neighbor_across() tabulated per face over i, j in [-1, res] (the splat taps and the
    /// 4-neighbours of settle/interior cross face edges constantly).
    std::vector<int> ring;
    float max_radius = 0;  ///< largest `radius`

    static constexpr int kSubsamples = 3;
    static constexpr int kSchlickSubsamples = 16;
    /// A pixel whose four neighbours are each covered at least this much by their nearest surface
    /// is inside that surface: any gap in it is a quantisation hole, not a silhouette.
    static constexpr float kSolidCoverage = 0.5f;
    /// ... unless a neighbour's nearest surface lies behind it (a silhouette) and the surface
    /// behind in the pixel differs from the near one by more than this luminance ratio.
    static constexpr float kSilhouetteContrast = 2.0f;
    /// Splats up to this many pixel radii across are splatted bilinearly to 4 pixels; larger ones
    /// get an anti-aliased footprint.
    static constexpr float kBilinearMaxChord = 1.0f;
    /// A planar splat's bilinear tap is dropped when the tap pixel's centre lies more than this
    /// many pixel radii behind the splat's plane (the pixel cannot see the plane's front).
    static constexpr float kEdgeOnClip = 0.5f;

    /// The shared layout for `res` (1..128), built on first use.
    static const MicrobufferLayout& get(int res);
    /// A splat's cosine-weighting in `pixel`: unit direction d's cosine over the pixel's mean.
    float cos_ratio(int pixel, const Vec3& d) const {
        const float cw = cos_weight[size_t(pixel)];
        return cw > 0.0f ? std::max(0.0f, d.z) * solid_angle[size_t(pixel)] / cw : 0.0f;
    }
    /// Pixel whose cone contains local direction d, or -1 when d maps to the missing -z face.
    int pixel_of(const Vec3& d) const;
    /// Pixel (i, j) of `face`, where i or j may run one past the face's edge onto its neighbour.
    int neighbor(int face, int i, int j) const {
        if (unsigned(i) < unsigned(res) && unsigned(j) < unsigned(res))
            return (face * res + j) * res + i;
        return ring[size_t((face * (res + 2) + j + 1) * (res + 2) + i + 1)];
    }
    /// neighbor() for (i, j) past the face's edge.
    int neighbor_across(int face, int i, int j) const;
    /// Face (0..4) and face coordinates in [-1, 1] of local direction d; false for the -z face.
    bool face_coords(const Vec3& d, int& face, float& u, float& v) const;
};

/// Where a splatted element lies, so each pixel gets its depth: planar elements (surfels, disk
/// clusters) give the exact depth of their plane along the pixel's direction, so the tiles of one
/// surface agree in every pixel; curved clusters give their centre distance, give or take radius.
struct SplatDepth {
    Vec3 point;      ///< element centre, local frame
    Vec3 normal;     ///< unit plane normal, local frame (planar elements)
    float distance;  ///< centre distance
    float radius;    ///< element size
    bool planar;
    /// Depth along unit local direction dir.
    float at(const Vec3& dir) const {
        if (!planar) return distance;
        const float den = glm::dot(normal, dir);
        if (den > -1e-3f) return distance;  // edge-on or facing away along dir
        return glm::dot(normal, point) / den;
    }
    /// Depths within this of the nearest surface's belong to it.
    float tolerance(float depth) const { return planar ? kSameSurface * depth : radius; }
    /// Relative depth difference within which planar splats are one surface.
    static constexpr float kSameSurface = 0.03f;
};

/// One receiver's buffer: per pixel, the nearest surface, the one behind it, and what shows
/// through both. Splats must arrive nearest first; a splat whose depth along the pixel matches a
/// surface's joins it and their coverage adds (so quantising splats to pixels loses no energy).
/// An overfull nearest surface, or one with a hole while its neighbours are covered, covers the
/// whole pixel with its mean radiance, so holes let no farther light leak through; at silhouettes
/// the surface behind fills the gap up to its own coverage.
class Microbuffer {
  public:
    explicit Microbuffer(int res);

    void clear();
    /// Splats a surface element seen in unit local direction `dir` covering `solid_angle` sr, as an
    /// equal-solid-angle footprint (anti-aliased, renormalised to exactly `solid_angle`, spilling
    /// across faces as the directions fall).
    void splat_solid_angle(const Vec3& dir, float solid_angle, const Color& radiance,
                           const SplatDepth& where);
    /// Rasterises a triangle exactly (kSubsamples^2 ray-triangle tests per candidate pixel),
    /// vertices in the local frame with the receiver at the origin. For near and overlapping
    /// surfels, whose footprints (unlike disks) tile the surface, so creases keep their light.
    void splat_triangle(const Vec3& a, const Vec3& b, const Vec3& c, const Color& radiance);
    /// Returns coverage that the splat filter spilled across a silhouette or crease to where it
    /// shows: a surface's coverage that is overfull or hidden in a pixel moves to the 4-neighbours
    /// where the same surface (overlapping depth) is nearest and not yet full (over a contrasting
    /// surface behind, up to the neighbour's own coverage of it at most). Call once, after
    /// the last splat; it changes no pixel whose surfaces stay within their pixel.
    void settle();
    /// Sets every pixel to `radiance` at full coverage (tests: the integral of a uniform sky).
    void fill(const Color& radiance);

    /// Irradiance: sum over pixels of radiance x cos x solid angle (exact per-pixel weights).
    Color irradiance() const;
    /// The Schlick moment of the incident light, the integral of L (1 - cos)^5 cos: a BRDF whose
    /// diffuse part is weighted by 1 - F(n.l) (Bsdf::diffuse_weight) reflects a view-independent
    /// (1 - f0)(irradiance - schlick_moment) of it, so it can be interpolated like irradiance.
    Color schlick_moment() const;

    const MicrobufferLayout& layout() const { return *layout_; }
    /// Covered fraction of a pixel, in [0, 1].
    float coverage(int pixel) const;
    /// Radiance a pixel contributes (coverage-weighted).
    Color radiance(int pixel) const { return resolve(pixel); }
    /// Depth of the nearest surface in a pixel (INFINITY when empty).
    float depth(int pixel) const { return pixels_[size_t(pixel)].near_depth; }

  private:
    /// A splat joins the nearest surface when its depth lies within that surface's tolerance.
    /// cos_ratio weights its radiance: its own direction's cosine over the pixel's mean cosine.
    /// plane_n, plane_d: the plane of a planar splat (dot(plane_n, x) = plane_d; zero normal for
    /// curved clusters), kept for the pixel's nearest surface.
    void composite(int pixel, float fraction, const Color& radiance, float depth, float tolerance,
                   float cos_ratio, const Vec3& plane_n, float plane_d);

    /// One surface in a pixel: the farthest depth (plus tolerance) of its splats, their summed
    /// coverage (may exceed 1) and coverage-weighted radiance.
    /// Radiance is weighted per splat by cos(splat direction) / the pixel's mean cosine, and
    /// `weight` sums coverage so weighted: a partly covered pixel then delivers each splat's
    /// exact L omega cos, and a full one the cosine-weighted mean radiance (unchanged where the
    /// radiance is uniform), so a small bright splat counts at its own cosine, not the pixel's.
    struct Layer {
        float first;  ///< nearest depth of its splats
        float far;
        float cover;
        float weight;
        Color radiance;
        Color mean() const { return weight > 0.0f ? radiance / weight : Color(0.0f); }
    };
    struct Pixel {
        float near_depth;  ///< depth of the first splat
        Layer near, second;
        float back_cover;  ///< coverage filled by farther surfaces, clamped to the gaps
        float back_weight;
        Color back_radiance;
        Vec3 plane_n;  ///< the nearest surface's plane (zero when curved): interior() extends it
        float plane_d;
    };
    /// Radiance x coverage a pixel contributes.
    Color resolve(int pixel) const;
    /// True when the four neighbours' nearest surfaces cover at least kSolidCoverage each and,
    /// where the surface behind contrasts (kSilhouetteContrast), none lies behind this pixel's
    /// nearest surface (that neighbour sees past its silhouette) and this pixel's own nearest
    /// surface covers at least kSolidCoverage (a speck is no surface with a hole).
    bool interior(int pixel) const;
    /// True when the four neighbours are each covered at least kSolidCoverage by all surfaces.
    bool enclosed(int pixel) const;
    const MicrobufferLayout* layout_;
    std::vector<Pixel> pixels_;
};

}  // namespace pbgi
