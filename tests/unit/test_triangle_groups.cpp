// Small triangles sharing surfels (group_small_triangles): exact area, faithful geometry, the
// requested surfel count on fine meshes, and the furnace still right.
#include <catch2/catch.hpp>
#include <cmath>

#include "pointcloud/point_cloud.h"
#include "pointcloud/triangle_groups.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// Splits every triangle into four at its edge midpoints, `levels` times.
Scene subdivide(const Scene& in, int levels) {
    Scene s = in;
    for (int l = 0; l < levels; ++l) {
        Scene next;
        next.materials = s.materials;
        for (uint32_t t = 0; t < s.triangles.size(); ++t) {
            const glm::uvec3& tri = s.triangles[t];
            const Vec3 a = s.positions[tri.x], b = s.positions[tri.y], c = s.positions[tri.z];
            const Vec3 ab = 0.5f * (a + b), bc = 0.5f * (b + c), ca = 0.5f * (c + a);
            const uint32_t m = s.triangle_material[t];
            next.add_triangle(a, ab, ca, m);
            next.add_triangle(ab, b, bc, m);
            next.add_triangle(ca, bc, c, m);
            next.add_triangle(ab, bc, ca, m);
        }
        s = next;
    }
    s.finalize();
    return s;
}

}  // namespace

TEST_CASE("triangle groups: exact area, on the surface, about the requested count", "[placement]") {
    // A 10 x 10 plane split into 2 x 4^6 = 8192 triangles, 1000 surfels requested: grouping
    // must cover every triangle once (total area exact to 1e-5), keep centroids on the plane and
    // normals +z, and place within a factor 2 of the request.
    const Scene plane = subdivide(plane_scene(0.5f), 6);
    REQUIRE(plane.triangles.size() == 8192);
    PlacementOptions o;
    o.target_count = 1000;
    o.group_small = true;
    const PointCloud cloud = place_surfels(plane, o);
    CAPTURE(cloud.size());
    REQUIRE(cloud.size() >= 500);
    REQUIRE(cloud.size() <= 2000);
    double area = 0.0;
    for (size_t i = 0; i < cloud.size(); ++i) {
        area += cloud.areas[i];
        REQUIRE(std::abs(cloud.positions[i].z) < 1e-5f);
        REQUIRE(cloud.normals[i].z == Approx(1.0f).margin(1e-5));
        // The footprint carries the surfel's area: |e1 x e2| / 2 = area.
        REQUIRE(0.5f * glm::length(glm::cross(cloud.edge1[i], cloud.edge2[i])) ==
                Approx(cloud.areas[i]).epsilon(1e-4));
    }
    REQUIRE(area == Approx(100.0).epsilon(1e-5));

    // Off (the default): one surfel per triangle at least.
    o.group_small = false;
    REQUIRE(place_surfels(plane, o).size() == 8192);
    // An explicit spacing is honoured as given: no grouping.
    o.group_small = true;
    o.spacing = 0.3;
    REQUIRE(place_surfels(plane, o).size() == 8192);
}

TEST_CASE("triangle groups: groups never mix materials or opposed normals", "[placement]") {
    // A fine furnace box (6 faces, 6144 triangles) with 200 surfels requested: every group's
    // normal is one of the six face normals, and its centroid lies on that face's plane.
    const Scene box = subdivide(furnace_box(0.5f, 1.0f), 4);
    const std::vector<uint32_t> all = [&] {
        std::vector<uint32_t> v(box.triangles.size());
        for (uint32_t i = 0; i < v.size(); ++i) v[i] = i;
        return v;
    }();
    const std::vector<TriangleGroup> groups = group_small_triangles(box, all, 0.3);
    double area = 0.0;
    for (const TriangleGroup& g : groups) {
        area += g.area;
        const Vec3 a = glm::abs(g.normal);
        const float major = std::max(a.x, std::max(a.y, a.z));
        REQUIRE(major == Approx(1.0f).margin(1e-5));
        const int axis = a.x == major ? 0 : a.y == major ? 1 : 2;
        REQUIRE(std::abs(g.centroid[axis]) == Approx(1.0f).margin(1e-4));
    }
    REQUIRE(area == Approx(24.0).epsilon(1e-5));
}

TEST_CASE("triangle groups: a finely tessellated furnace stays at the analytic value",
          "[placement][furnace]") {
    // Furnace, albedo 0.5, emission 1 carried by surfels, bounces 1, over 6144 triangles with
    // 600 surfels requested (grouped). Metric: image mean within 5% of sum rho^k (the tolerance
    // of the one-surfel-per-triangle extreme).
    const Scene box = subdivide(furnace_box(0.5f, 1.0f), 4);
    RenderSettings s;
    s.surfel_count = 600;
    s.group_small_triangles = true;
    s.area_lights = AreaLightMode::Surfels;
    const RenderResult r = render_scene(box, inside_box_camera(), 12, 12, s);
    REQUIRE(image_finite(r.image));
    const double surfels = r.stats.counts.at("surfels");
    CAPTURE(surfels);
    REQUIRE(surfels < 1500);
    const double mean = image_mean(r.image).x, expected = furnace_expected(0.5, 1);
    CAPTURE(mean, expected);
    REQUIRE(mean == Approx(expected).epsilon(0.05));
}
