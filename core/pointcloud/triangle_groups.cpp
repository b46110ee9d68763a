#include "pointcloud/triangle_groups.h"

#include <algorithm>
#include <cmath>

#include "math/morton.h"

namespace pbgi {
namespace {

Vec3 centroid_of(const Scene& scene, uint32_t t) {
    const glm::uvec3& tri = scene.triangles[t];
    return (scene.positions[tri.x] + scene.positions[tri.y] + scene.positions[tri.z]) / 3.0f;
}

}  // namespace

std::vector<TriangleGroup> group_small_triangles(const Scene& scene,
                                                 const std::vector<uint32_t>& small,
                                                 double spacing) {
    // Material first (a group has one albedo and emission), then Morton order for locality.
    struct Key {
        uint32_t material;
        uint64_t code;
        uint32_t triangle;
        bool operator<(const Key& o) const {
            if (material != o.material) return material < o.material;
            if (code != o.code) return code < o.code;
            return triangle < o.triangle;
        }
    };
    const Vec3 extent = scene.bounds.extent();
    const Vec3 inv(extent.x > 0.0f ? 1.0f / extent.x : 0.0f,
                   extent.y > 0.0f ? 1.0f / extent.y : 0.0f,
                   extent.z > 0.0f ? 1.0f / extent.z : 0.0f);
    std::vector<Key> keys(small.size());
    for (size_t i = 0; i < small.size(); ++i) {
        const uint32_t t = small[i];
        keys[i] = {scene.triangle_material[t],
                   morton_code(centroid_of(scene, t), scene.bounds, inv), t};
    }
    std::sort(keys.begin(), keys.end());

    const double target = spacing * spacing;
    std::vector<TriangleGroup> groups;
    // The open group: sums for its centroid and normal, its first triangle's normal and centre
    // (the locality tests), and its largest triangle.
    double area = 0.0;
    Vec3 weighted_centroid(0.0f), weighted_normal(0.0f), first_normal(0.0f), first_centre(0.0f);
    uint32_t material = 0, largest = 0;
    float largest_area = -1.0f;
    auto flush = [&] {
        if (area <= 0.0) return;
        const float len = glm::length(weighted_normal);
        groups.push_back({largest, float(area), first_centre + weighted_centroid / float(area),
                          len > 0.0f ? weighted_normal / len : first_normal});
        area = 0.0;
        weighted_centroid = weighted_normal = Vec3(0.0f);
        largest_area = -1.0f;
    };
    for (const Key& k : keys) {
        const uint32_t t = k.triangle;
        const float a = scene.triangle_area(t);
        const Vec3 n = glm::normalize(scene.triangle_cross(t));
        const Vec3 c = centroid_of(scene, t);
        if (area > 0.0 && (k.material != material || glm::dot(n, first_normal) < kGroupNormalCos ||
                           double(glm::length(c - first_centre)) > spacing))
            flush();
        if (area == 0.0) {
            material = k.material;
            first_normal = n;
            first_centre = c;
        }
        area += double(a);
        weighted_centroid += a * (c - first_centre);  // relative: exact far from the origin
        weighted_normal += a * n;
        if (a > largest_area) {
            largest_area = a;
            largest = t;
        }
        if (area >= target) flush();
    }
    flush();
    return groups;
}

}  // namespace pbgi
