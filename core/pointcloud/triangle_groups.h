#pragma once
/// Surfels for meshes finer than the surfel spacing. Placement gives every triangle at least one
/// surfel, so a 1M-triangle mesh would bake 1M surfels whatever surfel_count asks for. Where that
/// would overshoot the target, triangles much smaller than the spacing are grouped with their
/// neighbours (Morton order, same material and side, similar normals, within one spacing) into
/// groups of about spacing^2 area, each one surfel carrying the group's exact area.
#include <cstdint>
#include <vector>

#include "math/vecmath.h"
#include "scene/scene.h"

namespace pbgi {

/// One group of small triangles, placed as one surfel.
struct TriangleGroup {
    uint32_t representative;  ///< the group's largest triangle: material, uv and footprint shape
    float area;               ///< total area of the group's triangles
    Vec3 centroid;            ///< area-weighted centroid
    Vec3 normal;              ///< unit area-weighted normal
};

/// Triangles whose sqrt(area) is below this fraction of the spacing count as small (they would
/// get a single surfel even though they cover far less than spacing^2).
constexpr double kSmallTriangle = 0.5;
/// Grouped triangles' normals stay within this cosine of the group's first triangle.
constexpr float kGroupNormalCos = 0.9f;

/// Groups the triangles listed in `small` (indices into scene.triangles) for `spacing`. Every
/// listed triangle lands in exactly one group; the groups' areas sum to the triangles' areas.
/// Deterministic: depends only on the scene and the list.
std::vector<TriangleGroup> group_small_triangles(const Scene& scene,
                                                 const std::vector<uint32_t>& small,
                                                 double spacing);

}  // namespace pbgi
