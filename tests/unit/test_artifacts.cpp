// Structured error (docs/artifacts.md): the worst 8x8 block of a bundled scene at a preset against
// the in-project path tracer, so a regression in the gather's visibility shows as a failure.
#include <catch2/catch.hpp>

#include "image/metrics.h"
#include "math/spherical_polygon.h"
#include "microbuffer/microbuffer.h"
#include "render/camera.h"
#include "render/settings.h"
#include "scene/gltf_loader.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// A bundled scene at `preset=preview`, bounces 1, 64x64, and its 1024-spp path-traced reference.
struct PreviewAndReference {
    RenderResult pbgi, reference;
};
PreviewAndReference preview_against_path_tracer(const std::string& name) {
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/" + name);
    const Camera camera = select_camera(scene, 0);
    RenderSettings s;
    apply_preset(s, "preview");
    s.bounces = 1;
    RenderSettings pt;
    pt.method = RenderMethod::PathTrace;
    pt.bounces = 1;
    pt.spp = 1024;
    pt.seed = 7;
    return {render_scene(scene, camera, 64, 64, s), render_scene(scene, camera, 64, 64, pt)};
}

}  // namespace

TEST_CASE("artifacts: sun_room at preview, worst 8x8 block against the path tracer",
          "[artifacts][pbgi]") {
    // 64x64, bounces 1, against 1024-spp path tracing (its own worst block against 4096 spp:
    // 2.5% at 32x32). Measured worst block 9.9% (14.2% before a partly covered pixel at a
    // silhouette stopped being filled with its near surface, which lit the shadowed floor past
    // the sunlit box's edge and hid the sun patch behind the box's side); relMSE 4.4e-3.
    const auto [pbgi, reference] = preview_against_path_tracer("sun_room.gltf");
    REQUIRE(image_finite(pbgi.image));

    const BlockMetrics blocks = block_metrics(pbgi.image, reference.image, 8);
    CAPTURE(blocks.worst, blocks.worst_x, blocks.worst_y, blocks.p90);
    REQUIRE(blocks.worst < 0.11);
    REQUIRE(count_fireflies(pbgi.image, reference.image) == 0);
}

TEST_CASE("microbuffer: a dark plate's edge in front of a bright plane hides only what it covers",
          "[artifacts][microbuffer]") {
    // A black plate at z = 1 over x < 0.13 in front of a plane of radiance 1 at z = 10: the
    // receiver sees the plane's part at x > 1.3, exactly. Where the plate's edge crosses a pixel,
    // the neighbours beyond it see the plane, not the plate: filling that pixel with the plate
    // (as a quantisation hole) darkened the result by a share of each edge pixel: -12.4% / -5.9% /
    // +2.1% at res 4 / 6 / 8 before, -1.3% / +3.4% / +2.1% now (what is left is the plate's 3x3
    // subsample coverage of its edge pixels).
    const float edge = 0.27f;
    for (int res : {4, 6, 8}) {
        Microbuffer buffer(res);
        const Vec3 p0(-100.0f, -100.0f, 1.0f), p1(edge, -100.0f, 1.0f), p2(edge, 100.0f, 1.0f),
            p3(-100.0f, 100.0f, 1.0f);
        buffer.splat_triangle(p0, p1, p2, Color(0.0f));
        buffer.splat_triangle(p0, p2, p3, Color(0.0f));
        const Vec3 q0(-1000.0f, -1000.0f, 10.0f), q1(1000.0f, -1000.0f, 10.0f),
            q2(1000.0f, 1000.0f, 10.0f), q3(-1000.0f, 1000.0f, 10.0f);
        buffer.splat_triangle(q0, q1, q2, Color(1.0f));
        buffer.splat_triangle(q0, q2, q3, Color(1.0f));
        buffer.settle();
        const Vec3 seen[4] = {Vec3(10.0f * edge, -1000.0f, 10.0f), Vec3(1000.0f, -1000.0f, 10.0f),
                              Vec3(1000.0f, 1000.0f, 10.0f), Vec3(10.0f * edge, 1000.0f, 10.0f)};
        const double exact = polygon_irradiance(Vec3(0.0f), Vec3(0, 0, 1), seen, 4);
        const double got = double(buffer.irradiance().x);
        CAPTURE(res, exact, got);
        REQUIRE(got == Approx(exact).epsilon(0.04));
    }
}

TEST_CASE("artifacts: indirect at preview is not dark against the path tracer",
          "[artifacts][pbgi]") {
    // indirect's emitter lies 1 mm over its box's top, the lit wall right above it: seen from the
    // back wall, the panel and the box top form one layer at twice its coverage, and its dark
    // clusters' specks spread over the wall's brightest pixels. Two microbuffer rules filled
    // those pixels with the dark speck (Microbuffer::interior, settle). Metric: the image's mean
    // against 1024-spp path tracing (64x64, bounces 1; its own noise in the mean about 0.1%):
    // 0.947 before, 0.959 now.
    const auto [pbgi, reference] = preview_against_path_tracer("indirect.gltf");
    REQUIRE(image_finite(pbgi.image));
    double sum = 0.0, sum_ref = 0.0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            sum += double(luminance(pbgi.image.at(x, y)));
            sum_ref += double(luminance(reference.image.at(x, y)));
        }
    CAPTURE(sum / sum_ref);
    REQUIRE(sum / sum_ref > 0.955);
    REQUIRE(count_fireflies(pbgi.image, reference.image) == 0);
}

TEST_CASE("artifacts: the screen cache does not carry a wall's light past its base",
          "[artifacts][pbgi]") {
    // sun_room's back wall is lit by the sun patch but not at its base, beside the shadowed floor
    // strip: within two pixels its irradiance falls from 0.27 to 0.014. The cache against a gather
    // at every sample (gather_spacing 1), cheap gathers so that costs a second: worst 8x8 block
    // 11.3% at the wall's base (40, 72) when the finest level renormalised the upper anchors over
    // the cell, 5.5% elsewhere now that it gathers itself past a same-surface anchor's radius.
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/sun_room.gltf");
    const Camera camera = select_camera(scene, 0);
    RenderSettings s;
    s.bounces = 1;
    s.microbuffer_res = 4;
    s.surfel_count = 5000;
    s.max_solid_angle = 0.3;
    s.gather_tolerance = 0.3;
    s.spp = 4;
    s.direct_samples = 1;
    s.gather_spacing = 4;
    const RenderResult cached = render_scene(scene, camera, 128, 128, s);
    s.gather_spacing = 1;
    const RenderResult exact = render_scene(scene, camera, 128, 128, s);
    REQUIRE(image_finite(cached.image));

    const BlockMetrics blocks = block_metrics(cached.image, exact.image, 8);
    CAPTURE(blocks.worst, blocks.worst_x, blocks.worst_y, blocks.p90);
    REQUIRE(blocks.worst < 0.08);
}
