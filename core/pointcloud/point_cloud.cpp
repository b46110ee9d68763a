#include "pointcloud/point_cloud.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "pointcloud/triangle_groups.h"
#include "util/error.h"
#include "util/parallel.h"

namespace pbgi {

void PointCloud::resize(size_t n) {
    positions.resize(n);
    normals.resize(n);
    areas.resize(n);
    albedo.resize(n);
    emission.resize(n);
    reflected.resize(n);
    triangle.resize(n);
    edge1.resize(n);
    edge2.resize(n);
}

namespace {
template <typename T>
void permute(std::vector<T>& v, const std::vector<uint32_t>& order) {
    std::vector<T> out(order.size());
    for (size_t i = 0; i < order.size(); ++i) out[i] = v[order[i]];
    v.swap(out);
}
}  // namespace

void PointCloud::reorder(const std::vector<uint32_t>& order) {
    permute(positions, order);
    permute(normals, order);
    permute(areas, order);
    permute(albedo, order);
    permute(emission, order);
    permute(reflected, order);
    permute(triangle, order);
    permute(edge1, order);
    permute(edge2, order);
    if (glossy.empty()) return;
    // The glossy table follows its surfels: new index of each old one, then re-sorted.
    std::vector<uint32_t> new_index(order.size());
    for (size_t i = 0; i < order.size(); ++i) new_index[order[i]] = uint32_t(i);
    std::vector<std::pair<uint32_t, uint32_t>> moved(glossy.size());  // (new surfel, old entry)
    for (size_t g = 0; g < glossy.size(); ++g) moved[g] = {new_index[glossy[g]], uint32_t(g)};
    std::sort(moved.begin(), moved.end());
    std::vector<uint32_t> offsets(1, 0);
    std::vector<VmfLobe> out;
    out.reserve(lobes.size());
    for (size_t g = 0; g < moved.size(); ++g) {
        glossy[g] = moved[g].first;
        const uint32_t old = moved[g].second;
        out.insert(out.end(), lobes.begin() + lobe_offset[old],
                   lobes.begin() + lobe_offset[old + 1]);
        offsets.push_back(uint32_t(out.size()));
    }
    lobe_offset.swap(offsets);
    lobes.swap(out);
}

size_t PointCloud::first_glossy_at(uint32_t i) const {
    return size_t(std::lower_bound(glossy.begin(), glossy.end(), i) - glossy.begin());
}

size_t PointCloud::glossy_bytes() const {
    return glossy.size() * sizeof(uint32_t) + lobe_offset.size() * sizeof(uint32_t) +
           lobes.size() * sizeof(VmfLobe);
}

size_t PointCloud::bytes() const { return size() * kBytesPerSurfel + glossy_bytes(); }

double resolve_spacing(const Scene& scene, const PlacementOptions& options) {
    if (options.spacing > 0.0) return options.spacing;
    double total = 0.0;
    for (uint32_t t = 0; t < scene.triangles.size(); ++t) total += scene.triangle_area(t);
    int64_t target = std::max<int64_t>(1, options.target_count);
    return total > 0.0 ? std::sqrt(total / double(target)) : 1.0;
}

PointCloud place_surfels(const Scene& scene, const PlacementOptions& options,
                         std::vector<Vec2>* uvs) {
    const double spacing = resolve_spacing(scene, options);
    const size_t nt = scene.triangles.size();
    // Pass 1: surfels per triangle, with the count checked before anything is allocated.
    std::vector<uint64_t> offsets(nt + 1, 0);
    std::vector<uint32_t> splits(nt);
    auto sides_of = [&](uint32_t t) -> uint64_t {
        return scene.materials[scene.triangle_material[t]].double_sided ? 2 : 1;
    };
    uint64_t per_triangle = 0;  // surfels if every triangle got its own
    for (size_t t = 0; t < nt; ++t) {
        double a = scene.triangle_area(uint32_t(t));
        double k = std::max(1.0, std::round(std::sqrt(a) / spacing));
        k = std::min(k, 65535.0);
        splits[t] = uint32_t(k);
        per_triangle += uint64_t(k) * uint64_t(k) * sides_of(uint32_t(t));
    }
    // Meshes finer than the spacing: when the count derives from target_count and one surfel per
    // triangle would overshoot it by over kGroupOvershoot, small triangles share surfels.
    std::vector<TriangleGroup> groups;
    if (options.group_small && options.spacing <= 0.0 &&
        double(per_triangle) >
            kGroupOvershoot * double(std::max<int64_t>(1, options.target_count))) {
        std::vector<uint32_t> small;
        for (size_t t = 0; t < nt; ++t)
            if (std::sqrt(double(scene.triangle_area(uint32_t(t)))) < kSmallTriangle * spacing) {
                small.push_back(uint32_t(t));
                splits[t] = 0;
            }
        groups = group_small_triangles(scene, small, spacing);
    }
    for (size_t t = 0; t < nt; ++t) {
        const uint64_t k = splits[t];
        offsets[t + 1] = offsets[t] + k * k * sides_of(uint32_t(t));
    }
    uint64_t total = offsets[nt];
    for (const TriangleGroup& g : groups) total += sides_of(g.representative);
    if (total > uint64_t(options.max_count))
        throw LimitExceeded("surfel_spacing",
                            "more than " + std::to_string(options.max_count) +
                                " surfels; raise surfel_spacing or lower surfel_count");
    PointCloud cloud;
    cloud.resize(size_t(total));
    if (uvs) uvs->resize(cloud.size());
    parallel_for(int64_t(nt), 256, [&](int64_t begin, int64_t end) {
        for (int64_t ti = begin; ti < end; ++ti) {
            const uint32_t t = uint32_t(ti);
            const glm::uvec3& tri = scene.triangles[t];
            const Vec3 p0 = scene.positions[tri.x], p1 = scene.positions[tri.y],
                       p2 = scene.positions[tri.z];
            const Vec2 t0 = scene.uvs[tri.x], t1 = scene.uvs[tri.y], t2 = scene.uvs[tri.z];
            const Vec3 n = glm::normalize(scene.triangle_cross(t));
            const bool two = scene.materials[scene.triangle_material[t]].double_sided;
            const uint32_t k = splits[t];
            if (k == 0) continue;  // grouped
            const float area = scene.triangle_area(t) / float(k * k);
            size_t out = size_t(offsets[t]);
            const Vec3 e1 = (p1 - p0) / float(k), e2 = (p2 - p0) / float(k);
            auto emit = [&](float a, float b, bool up) {  // barycentric (a, b) of p1, p2
                Vec3 p = p0 + a * (p1 - p0) + b * (p2 - p0);
                Vec2 uv = t0 + a * (t1 - t0) + b * (t2 - t0);
                SurfaceSample m = evaluate_material(scene, t, uv);
                for (int side = 0; side < (two ? 2 : 1); ++side) {
                    cloud.positions[out] = p;
                    cloud.normals[out] = side == 0 ? n : -n;
                    cloud.areas[out] = area;
                    cloud.albedo[out] = m.albedo;
                    cloud.emission[out] = m.emission;
                    cloud.reflected[out] = Color(0.0f);
                    cloud.triangle[out] = t;
                    if (uvs) (*uvs)[out] = uv;
                    // A downward sub-triangle is the upward one mirrored through its centroid.
                    cloud.edge1[out] = up ? e1 : -e1;
                    cloud.edge2[out] = up ? e2 : -e2;
                    ++out;
                }
            };
            const float inv = 1.0f / float(k);
            for (uint32_t i = 0; i < k; ++i) {
                for (uint32_t j = 0; i + j < k; ++j) {
                    // Upward sub-triangle (i, j), then the downward one beside it.
                    emit((float(i) + 1.0f / 3.0f) * inv, (float(j) + 1.0f / 3.0f) * inv, true);
                    if (i + j + 1 < k)
                        emit((float(i) + 2.0f / 3.0f) * inv, (float(j) + 2.0f / 3.0f) * inv, false);
                }
            }
        }
    });
    // Grouped small triangles: one surfel per group at its centroid, carrying its whole area;
    // the footprint is the largest triangle's shape scaled to that area.
    size_t out = size_t(offsets[nt]);
    for (const TriangleGroup& g : groups) {
        const uint32_t t = g.representative;
        const glm::uvec3& tri = scene.triangles[t];
        const Vec3 p0 = scene.positions[tri.x], p1 = scene.positions[tri.y],
                   p2 = scene.positions[tri.z];
        const Vec2 uv = (scene.uvs[tri.x] + scene.uvs[tri.y] + scene.uvs[tri.z]) / 3.0f;
        const SurfaceSample m = evaluate_material(scene, t, uv);
        const float scale = std::sqrt(g.area / scene.triangle_area(t));
        for (uint64_t side = 0; side < sides_of(t); ++side) {
            cloud.positions[out] = g.centroid;
            cloud.normals[out] = side == 0 ? g.normal : -g.normal;
            cloud.areas[out] = g.area;
            cloud.albedo[out] = m.albedo;
            cloud.emission[out] = m.emission;
            cloud.reflected[out] = Color(0.0f);
            cloud.triangle[out] = t;
            if (uvs) (*uvs)[out] = uv;
            cloud.edge1[out] = scale * (p1 - p0);
            cloud.edge2[out] = scale * (p2 - p0);
            ++out;
        }
    }
    return cloud;
}

}  // namespace pbgi
