// Structured error (docs/artifacts.md): the worst 8x8 block of a bundled scene at a preset against
// the in-project path tracer, so a regression in the gather's visibility shows as a failure.
#include <catch2/catch.hpp>

#include "image/metrics.h"
#include "render/camera.h"
#include "render/settings.h"
#include "scene/gltf_loader.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

TEST_CASE("artifacts: sun_room at preview, worst 8x8 block against the path tracer",
          "[artifacts][pbgi]") {
    // 64x64, bounces 1, against 1024-spp path tracing (its own worst block against 4096 spp:
    // 2.5% at 32x32). Measured worst block 9.5% (14.2% before a partly covered pixel at a
    // silhouette stopped being filled with its near surface, which lit the shadowed floor past
    // the sunlit box's edge and hid the sun patch behind the box's side); relMSE 4.4e-3.
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/sun_room.gltf");
    const Camera camera = select_camera(scene, 0);
    RenderSettings s;
    apply_preset(s, "preview");
    s.bounces = 1;
    const RenderResult pbgi = render_scene(scene, camera, 64, 64, s);
    RenderSettings pt;
    pt.method = RenderMethod::PathTrace;
    pt.bounces = 1;
    pt.spp = 1024;
    pt.seed = 7;
    const RenderResult reference = render_scene(scene, camera, 64, 64, pt);
    REQUIRE(image_finite(pbgi.image));

    const BlockMetrics blocks = block_metrics(pbgi.image, reference.image, 8);
    CAPTURE(blocks.worst, blocks.worst_x, blocks.worst_y, blocks.p90);
    REQUIRE(blocks.worst < 0.11);
    REQUIRE(count_fireflies(pbgi.image, reference.image) == 0);
}
