#include "pointcloud/triangle_groups.h"

#include <algorithm>
#include <cmath>

namespace pbgi {
namespace {

// Interleaves the low 21 bits of x, y, z.
uint64_t spread_bits(uint64_t v) {
    v &= 0x1FFFFF;
    v = (v | v << 32) & 0x1F00000000FFFFull;
    v = (v | v << 16) & 0x1F0000FF0000FFull;
    v = (v | v << 8) & 0x100F00F00F00F00Full;
    v = (v | v << 4) & 0x10C30C30C30C30C3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
}

uint64_t morton(const Vec3& p, const Bounds3& b) {
    const Vec3 e = glm::max(b.extent(), Vec3(1e-30f));
    const Vec3 u = glm::clamp((p - b.lo) / e, Vec3(0.0f), Vec3(1.0f)) * float((1u << 21) - 1);
    return spread_bits(uint64_t(u.x)) | spread_bits(uint64_t(u.y)) << 1 |
           spread_bits(uint64_t(u.z)) << 2;
}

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
    std::vector<Key> keys(small.size());
    for (size_t i = 0; i < small.size(); ++i) {
        const uint32_t t = small[i];
        keys[i] = {scene.triangle_material[t], morton(centroid_of(scene, t), scene.bounds), t};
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
