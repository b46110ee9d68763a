// Screen-space irradiance caching: a pixel's samples reuse the pixel's own gathers on one
// surface, and the cached image stays close to gathering at every sample.
#include <catch2/catch.hpp>
#include <cmath>

#include "render/camera.h"
#include "render/renderer.h"
#include "render/screen_irradiance.h"
#include "scene/gltf_loader.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

TEST_CASE("pixel gathers: reused only on the same surface and within reach", "[irradiance_cache]") {
    PixelGathers own;
    const Vec3 n(0.0f, 0.0f, 1.0f);
    own.add(Vec3(0.0f), n, Color(1.0f, 2.0f, 3.0f), Color(0.0f));
    Color e(0.0f);
    REQUIRE(own.find(Vec3(0.05f, 0.0f, 0.0f), n, 0.1f, e));
    REQUIRE(e.y == 2.0f);
    REQUIRE_FALSE(own.find(Vec3(0.2f, 0.0f, 0.0f), n, 0.1f, e));               // beyond reach
    REQUIRE_FALSE(own.find(Vec3(0.05f, 0.0f, 0.05f), n, 0.1f, e));             // off the plane
    REQUIRE_FALSE(own.find(Vec3(0.05f, 0.0f, 0.0f), Vec3(1, 0, 0), 0.1f, e));  // other normal
    own.clear();
    REQUIRE_FALSE(own.find(Vec3(0.0f), n, 0.1f, e));
    // The oldest entry gives way once kMax are held.
    for (int i = 0; i <= PixelGathers::kMax; ++i)
        own.add(Vec3(float(i), 0.0f, 0.0f), n, Color(float(i)), Color(0.0f));
    REQUIRE_FALSE(own.find(Vec3(0.0f), n, 0.1f, e));
    REQUIRE(own.find(Vec3(float(PixelGathers::kMax), 0.0f, 0.0f), n, 0.1f, e));
    // Oblique views spread a pixel over more surface, up to the grazing cap.
    REQUIRE(PixelGathers::reach(1.0f, -1.0f) == Approx(PixelGathers::kReachFootprints));
    REQUIRE(PixelGathers::reach(1.0f, 0.5f) == Approx(2.0f * PixelGathers::kReachFootprints));
    REQUIRE(PixelGathers::reach(1.0f, 1e-3f) == Approx(PixelGathers::kReachFootprints / 0.25f));
}

TEST_CASE("own gathers: shared with the 8 neighbouring pixels on the same surface, blended",
          "[irradiance_cache]") {
    ScreenIrradiance cache(8, 0.5f);
    cache.begin_tile(0, 0, 8, 8, 16, 16);
    const Vec3 n(0.0f, 0.0f, 1.0f);
    cache.add_own(3, 3, Vec3(0.0f), n, Color(1.0f), Color(0.5f));
    Color e(0.0f);
    REQUIRE(cache.find_own(4, 4, Vec3(0.04f, 0.0f, 0.0f), n, 0.2f, e));  // a neighbour
    REQUIRE(e.x == 1.0f);
    REQUIRE_FALSE(cache.find_own(5, 3, Vec3(0.04f, 0.0f, 0.0f), n, 0.2f, e));  // two pixels away
    REQUIRE_FALSE(cache.find_own(4, 3, Vec3(0.2f, 0.0f, 0.0f), n, 0.1f, e));   // beyond reach
    REQUIRE_FALSE(cache.find_own(4, 3, Vec3(0.04f, 0.0f, 0.0f), Vec3(1, 0, 0), 0.2f, e));
    // A neighbour's gather serves within a quarter of the reach, the pixel's own within all.
    REQUIRE_FALSE(cache.find_own(4, 4, Vec3(0.06f, 0.0f, 0.0f), n, 0.2f, e));
    REQUIRE(cache.find_own(3, 3, Vec3(0.06f, 0.0f, 0.0f), n, 0.2f, e));
    // Two on the surface: the nearer weighs more (inverse distance), the mean lies between.
    cache.add_own(4, 3, Vec3(0.06f, 0.0f, 0.0f), n, Color(3.0f), Color(0.5f));
    REQUIRE(cache.find_own(4, 4, Vec3(0.04f, 0.0f, 0.0f), n, 0.2f, e));
    REQUIRE(e.x == Approx((1.0f / 0.04f + 3.0f / 0.02f) / (1.0f / 0.04f + 1.0f / 0.02f)));
    // A new tile forgets them.
    cache.begin_tile(0, 0, 8, 8, 16, 16);
    REQUIRE_FALSE(cache.find_own(3, 3, Vec3(0.0f), n, 0.1f, e));
}

TEST_CASE("irradiance cache: Cornell box at 9 spp gathers per pixel surface, not per sample",
          "[irradiance_cache][pbgi]") {
    // Metric: the cached render (gather_spacing 2) against gathering at every sample
    // (gather_spacing 1): mean indirect within 1%, per-pixel relative RMS of the beauty within
    // 4.5% (measured 3.5%; 3.1% when failed samples gathered one by one, with 2.6x the gathers);
    // and at most 1/4 of the gathers (measured 691 of 8590: failed samples share their gathers
    // with the neighbouring pixels; 833 and rel RMS 4.0% when only within a pixel).
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/cornell.gltf");
    const Camera camera = select_camera(scene, 0);
    RenderSettings s;
    s.spp = 9;
    s.surfel_count = 15000;
    s.gather_spacing = 1;
    const RenderResult every = render_scene(scene, camera, 32, 32, s);
    s.gather_spacing = 2;
    const RenderResult cached = render_scene(scene, camera, 32, 32, s);
    REQUIRE(image_finite(cached.image));

    const double gathers_every = every.stats.counts.at("camera_gathers");
    const double gathers_cached = cached.stats.counts.at("camera_gathers");
    CAPTURE(gathers_every, gathers_cached);
    REQUIRE(gathers_cached < 0.25 * gathers_every);

    double sum_sq = 0.0, ind_every = 0.0, ind_cached = 0.0;
    const Image& a = every.image;
    const Image& b = cached.image;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        const double ref = double(luminance(a.pixels[i]));
        const double d = double(luminance(b.pixels[i])) - ref;
        sum_sq += d * d / (ref * ref + 1e-4);
    }
    const double rel_rms = std::sqrt(sum_sq / double(a.pixels.size()));
    const Aov* ia = every.image.find_aov("indirect");
    const Aov* ib = cached.image.find_aov("indirect");
    REQUIRE((ia && ib));
    for (size_t i = 0; i < ia->data.size(); ++i) {
        ind_every += double(ia->data[i]);
        ind_cached += double(ib->data[i]);
    }
    CAPTURE(rel_rms, ind_every, ind_cached);
    REQUIRE(ind_cached == Approx(ind_every).epsilon(0.01));
    REQUIRE(rel_rms < 0.045);
}

TEST_CASE("microbuffer: the Schlick moment of a uniform sky is pi / 21", "[microbuffer]") {
    // The integral of (1 - cos)^5 cos over the hemisphere is 2 pi B(2, 6) = pi / 21.
    for (int res : {4, 6, 8, 16}) {
        Microbuffer buffer(res);
        buffer.fill(Color(1.0f));
        CAPTURE(res);
        REQUIRE(buffer.irradiance().x == Approx(kPi).epsilon(1e-4));
        REQUIRE(buffer.schlick_moment().x == Approx(kPi / 21.0f).epsilon(2e-3));
    }
}
