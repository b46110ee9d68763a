// The surfel bounces' receivers (render/bounce_receivers.h): interpolation that keeps each face's
// light to itself, and bounce energy against the closed-box analytic sum. Each states its metric
// and threshold.
#include <catch2/catch.hpp>
#include <cmath>

#include "render/bake.h"
#include "render/bounce_receivers.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// The furnace box's cloud (inward walls, Morton order), emission off.
PointCloud box_cloud(int64_t surfels) {
    Scene scene = furnace_box(0.5f, 0.0f);
    PreparedScene prepared(scene);
    RenderSettings s;
    s.surfel_count = surfels;
    return bake_geometry(prepared, s)->cloud;
}

// Which wall of furnace_box a surfel lies on: its inward normal's axis and sign, 0..5.
int wall_of(const Vec3& n) {
    const int axis = std::abs(n.x) > 0.5f ? 0 : std::abs(n.y) > 0.5f ? 1 : 2;
    return 2 * axis + (n[axis] > 0.0f ? 1 : 0);
}

// The cloud's reflected power, sum of area x pi x reflected radiance, per channel 0.
double reflected_power(const PointCloud& cloud) {
    double p = 0.0;
    for (size_t i = 0; i < cloud.size(); ++i)
        p += double(cloud.areas[i]) * kPi * double(cloud.reflected[i].x);
    return p;
}

}  // namespace

TEST_CASE("bounce receivers: spacing 1 gathers at every surfel", "[bounce]") {
    PointCloud cloud = box_cloud(3000);
    BounceReceivers r = BounceReceivers::plan(cloud, 1.0);
    REQUIRE(r.receivers().size() == cloud.size());
    std::vector<Color> values(cloud.size()), out;
    for (size_t i = 0; i < values.size(); ++i) values[i] = Color(float(i));
    r.interpolate(values, out);
    REQUIRE(out == values);
}

TEST_CASE("bounce receivers: a field constant per wall is reproduced exactly at every surfel",
          "[bounce]") {
    // Metric: every surfel's interpolated value against its wall's, 1e-5 relative. A receiver on
    // another wall (across a crease) would mix in its wall's value. Also: fewer receivers as the
    // spacing grows, about 1/spacing^2 of the surfels.
    PointCloud cloud = box_cloud(12000);
    size_t previous = cloud.size();
    for (double spacing : {1.5, 2.5, 4.0}) {
        BounceReceivers r = BounceReceivers::plan(cloud, spacing);
        const size_t m = r.receivers().size();
        CAPTURE(spacing, m, cloud.size());
        REQUIRE(m < previous);
        REQUIRE(double(m) < 1.2 * double(cloud.size()) / (spacing * spacing));
        previous = m;
        std::vector<Color> at(m), out;
        for (size_t k = 0; k < m; ++k)
            at[k] = Color(float(1 + wall_of(cloud.normals[r.receivers()[k]])));
        r.interpolate(at, out);
        REQUIRE(out.size() == cloud.size());
        for (size_t i = 0; i < cloud.size(); ++i)
            REQUIRE(out[i].x == Approx(1 + wall_of(cloud.normals[i])).epsilon(1e-5));
    }
}

TEST_CASE("bounce energy: a closed box lit by a point light reflects Phi sum rho^k, k = 1..B",
          "[bounce][furnace]") {
    // Every ray leaving a wall of a closed box meets a wall, so bounce k carries rho^k of the
    // light's power Phi = 4 pi I, however unevenly the light falls: the cloud's reflected power
    // after B bounces is Phi (rho + ... + rho^B). Within 1% with receivers at every surfel and
    // sparse ones alike (measured: 0.2% at most); and the sparse cloud's surfels agree with the
    // full one's: the median within 1%, the 99th percentile within 10% (measured at spacing 2,
    // bounces 2: 0.22%, 3.8%; the tail is shadowed surfels, where only bounce light falls).
    const float rho = 0.8f;
    Scene scene = furnace_box(rho, 0.0f);
    PunctualLight light;
    light.position = Vec3(0.3f, 0.5f, 0.2f);
    light.intensity = Color(2.0f);
    scene.lights.push_back(light);
    PreparedScene prepared(scene);
    const double phi = 4.0 * kPi * 2.0;
    for (int bounces : {1, 2, 4}) {
        double expected = 0.0, term = 1.0;
        for (int k = 1; k <= bounces; ++k) expected += (term *= rho);
        RenderSettings full;
        full.bounces = bounces;
        full.surfel_count = 8000;
        full.bounce_spacing = 1.0;  // a gather at every surfel
        auto reference = bake_point_cloud(prepared, full);
        CAPTURE(bounces);
        REQUIRE(reflected_power(reference->cloud) / phi == Approx(expected).epsilon(0.01));
        for (double spacing : {2.0, 4.0}) {
            RenderSettings sparse = full;
            sparse.bounce_spacing = spacing;
            auto baked = bake_point_cloud(prepared, sparse);
            CAPTURE(spacing);
            REQUIRE(reflected_power(baked->cloud) / phi == Approx(expected).epsilon(0.01));
            std::vector<double> rel;
            for (size_t i = 0; i < baked->cloud.size(); ++i)
                rel.push_back(std::abs(double(baked->cloud.reflected[i].x) /
                                           double(reference->cloud.reflected[i].x) -
                                       1.0));
            std::sort(rel.begin(), rel.end());
            const double median = rel[rel.size() / 2], p99 = rel[rel.size() * 99 / 100];
            CAPTURE(median, p99);
            REQUIRE(median < 0.01);
            REQUIRE(p99 < 0.1);
        }
    }
}
