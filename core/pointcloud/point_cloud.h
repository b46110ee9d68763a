#pragma once
/// Step I of PBGI: the scene's surfaces as a cloud of surfels (Christensen 2008, sec. 3; Daemen
/// 2014, "Step I"). Structure of arrays, so hot loops read only what they need.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "math/vecmath.h"
#include "math/vmf.h"
#include "scene/scene.h"

namespace pbgi {

/// Surfels as parallel arrays. A surfel is a disk: position, normal, radius, and its outgoing
/// radiance split into emission and reflected (albedo/pi x irradiance) parts.
struct PointCloud {
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;       ///< unit, the lit side
    std::vector<float> areas;        ///< disk area; radius = sqrt(area / pi)
    std::vector<Color> albedo;       ///< diffuse reflectance, texture-sampled
    std::vector<Color> emission;     ///< emitted radiance (0 for non-emitters)
    std::vector<Color> reflected;    ///< albedo/pi x irradiance (direct, then bounces)
    std::vector<uint32_t> triangle;  ///< source triangle, for debugging and re-lighting
    /// The surfel's exact footprint, its sub-triangle: vertices = position + (-(e1 + e2),
    /// 2 e1 - e2, 2 e2 - e1) / 3. Near-field gathers rasterise it, since disks do not tile.
    std::vector<Vec3> edge1, edge2;

    /// Non-diffuse surfels (NDPBGI, Daemen 2014), stored sparsely so that a diffuse-only cloud
    /// carries nothing: the surfel index of each glossy surfel (ascending), and its HRA as
    /// lobes[lobe_offset[g] .. lobe_offset[g + 1]) in world space (amplitude in radiance x sr).
    /// Its radiance towards unit w is the reflected (diffuse) part plus the lobes at w.
    std::vector<uint32_t> glossy;
    std::vector<uint32_t> lobe_offset;  ///< glossy.size() + 1 entries, or empty when no glossy
    std::vector<VmfLobe> lobes;

    size_t size() const { return positions.size(); }
    bool has_glossy() const { return !glossy.empty(); }
    /// Index g into `glossy` of the first glossy surfel at or after surfel i.
    size_t first_glossy_at(uint32_t i) const;
    /// The glossy lobes' radiance towards unit w for glossy entry g, averaged over directions of
    /// angular variance spread2 about w (vmf_eval_spread: the surfel's footprint; 0 = at w).
    Color lobe_radiance(size_t g, const Vec3& w, float spread2 = 0.0f) const {
        Color l(0.0f);
        for (uint32_t j = lobe_offset[g]; j < lobe_offset[g + 1]; ++j)
            l += vmf_eval_spread(lobes[j], w, spread2);
        return l;
    }
    void resize(size_t n);
    /// Applies a permutation: new[i] = old[order[i]].
    void reorder(const std::vector<uint32_t>& order);
    /// Bytes held by the arrays.
    size_t bytes() const;
    /// Bytes of the glossy table and lobes alone.
    size_t glossy_bytes() const;
    /// Bytes per surfel of storage.
    static constexpr size_t kBytesPerSurfel =
        4 * sizeof(Vec3) + sizeof(float) + 3 * sizeof(Color) + sizeof(uint32_t);
};

/// How densely to place surfels.
struct PlacementOptions {
    double spacing = 0.0;  ///< world units between surfel centres; 0 = from target_count
    int64_t target_count = 60000;
    int64_t max_count = 50'000'000;  ///< refused above this (LimitExceeded)
    bool group_small = false;        ///< let small triangles share surfels (see place_surfels)
};

/// Per-triangle placement may overshoot target_count by this factor before small triangles are
/// grouped.
constexpr double kGroupOvershoot = 2.0;

/// The spacing PlacementOptions resolves to for a scene (sqrt(total area / target_count)).
double resolve_spacing(const Scene& scene, const PlacementOptions& options);

/// Places surfels on every triangle: a triangle of area A gets n = k^2 surfels, k = max(1,
/// round(sqrt(A) / spacing)), one at the centroid of each of its k^2 congruent sub-triangles, so
/// the placement is deterministic, stratified and the surfels share the area exactly (and their
/// footprints tile the surface). Double-sided
/// materials get a second surfel per site facing the other way. Geometry and albedo only.
/// With `uvs`, also returns each surfel's texture coordinate. With group_small, when the spacing
/// derives from target_count and one surfel per triangle would exceed kGroupOvershoot x
/// target_count, triangles much smaller than the spacing share surfels
/// (pointcloud/triangle_groups.h), so a fine mesh bakes about the surfels asked for instead of one
/// per triangle.
PointCloud place_surfels(const Scene& scene, const PlacementOptions& options,
                         std::vector<Vec2>* uvs = nullptr);

}  // namespace pbgi
