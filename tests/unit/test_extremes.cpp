// Stability at the extremes (issue 5): scene scale and position, albedo 0 and 1, long bounce
// chains, huge emission, every PBGI knob at both ends of its range, degenerate receivers and
// geometry, empty and one-triangle scenes, and image sizes. Each case renders finite images with
// a stated metric and threshold, or refuses with a clear error; never NaN, Inf, a hang or a crash.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <string>

#include "gather/gather.h"
#include "render/bake.h"
#include "support/scenes.h"
#include "util/error.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// The camera inside the unit box of test_pbgi, with its position scaled and moved by `offset`.
Camera box_camera(float scale = 1.0f, Vec3 offset = Vec3(0.0f)) {
    Camera c;
    c.position = offset + scale * Vec3(0.1f, -0.2f, 0.15f);
    c.forward = glm::normalize(Vec3(0.4f, 0.3f, -1.0f));
    c.up = glm::normalize(glm::cross(glm::cross(c.forward, Vec3(0, 1, 0)), c.forward));
    c.yfov = 1.2f;
    return c;
}

// A closed box [-scale, scale]^3 + offset, albedo 0.6, lit by a point light inside it. The light's
// intensity grows with scale^2 so irradiance (and so the image) is the same at every scale.
Scene lit_box(float scale = 1.0f, Vec3 offset = Vec3(0.0f)) {
    Scene scene = furnace_box(0.6f, 0.0f, scale);
    for (Vec3& p : scene.positions) p = offset + p;
    scene.finalize();
    PunctualLight light;
    light.position = offset + scale * Vec3(0.3f, 0.5f, 0.2f);
    light.intensity = Color(2.0f * scale * scale);
    scene.lights.push_back(light);
    return scene;
}

RenderSettings small_settings(int bounces = 1, int64_t surfels = 3000) {
    RenderSettings s;
    s.bounces = bounces;
    s.surfel_count = surfels;
    return s;
}

// Largest per-pixel relative difference of a against b over all channels. Every pixel of the
// scenes compared here is lit, so b > 0; the floor only guards the division.
double max_relative_diff(const Image& a, const Image& b) {
    double worst = 0.0;
    for (size_t i = 0; i < a.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            double ref = std::max(double(std::abs(b.pixels[i][c])), 1e-12);
            worst = std::max(worst, std::abs(double(a.pixels[i][c]) - b.pixels[i][c]) / ref);
        }
    return worst;
}

double relative(double a, double b) { return std::abs(a - b) / std::abs(b); }

bool all_black(const Image& image) {
    for (const Color& c : image.pixels)
        if (c.x != 0.0f || c.y != 0.0f || c.z != 0.0f) return false;
    return true;
}

// A grey diffuse material.
Material grey(float albedo) {
    Material m;
    m.base_color = Color(albedo);
    m.metallic = 0.0f;
    return m;
}

}  // namespace

TEST_CASE("extremes: scene scale 1e-3 and 1e4 render as scale 1 within 1%", "[extremes]") {
    // Lit box interior, bounces 1; camera, light position and light intensity (x scale^2) scaled
    // with the scene. Metric: relative difference of the image mean and of every pixel (each
    // channel) against the scale-1 render; threshold 1% (measured: mean 0.01% / 0.03%, worst
    // pixel 0.40% / 0.61% at 1e-3 / 1e4).
    const RenderSettings s = small_settings(1, 3000);
    const Image reference = render_scene(lit_box(1.0f), box_camera(1.0f), 16, 16, s).image;
    REQUIRE(image_finite(reference));
    REQUIRE(image_mean(reference).x > 0.0f);
    for (float scale : {1e-3f, 1e4f}) {
        const Image img = render_scene(lit_box(scale), box_camera(scale), 16, 16, s).image;
        REQUIRE(image_finite(img));
        const double mean_err = relative(image_mean(img).x, image_mean(reference).x);
        const double pixel_err = max_relative_diff(img, reference);
        CAPTURE(scale, mean_err, pixel_err);
        REQUIRE(mean_err < 0.01);
        REQUIRE(pixel_err < 0.01);
    }
}

TEST_CASE("extremes: a scene 1e6 units from the origin renders as at the origin", "[extremes]") {
    // A lit box of half size 100 moved by (1e6, -1e6, 1e6): float spacing there is 0.0625, 6e-4 of
    // the box. Metric: relative difference of the image mean, and of every pixel, against the same
    // box at the origin, threshold 3%; every pixel finite (measured: mean 0.05%, pixel 0.63%).
    const float scale = 100.0f;
    const Vec3 far(1e6f, -1e6f, 1e6f);
    const RenderSettings s = small_settings(1, 3000);
    const Image near_img = render_scene(lit_box(scale), box_camera(scale), 16, 16, s).image;
    const Image far_img =
        render_scene(lit_box(scale, far), box_camera(scale, far), 16, 16, s).image;
    REQUIRE(image_finite(near_img));
    REQUIRE(image_finite(far_img));
    const double mean_err = relative(image_mean(far_img).x, image_mean(near_img).x);
    CAPTURE(mean_err, max_relative_diff(far_img, near_img));
    REQUIRE(mean_err < 0.03);
    REQUIRE(max_relative_diff(far_img, near_img) < 0.03);
}

TEST_CASE("extremes: albedo 0 and 1 in the furnace", "[extremes]") {
    // Furnace (closed box emitting 1), bounces 2. Albedo 0: every pixel is the emission, 1, to
    // 1e-5. Albedo 1: sum of 1^k, k = 0..3 = 4; mean within 2%, each pixel within 2.5% (the
    // furnace thresholds of test_pbgi).
    for (AreaLightMode mode : {AreaLightMode::Sampled, AreaLightMode::Surfels}) {
        RenderSettings s = small_settings(2, 3000);
        s.area_lights = mode;
        const Image black = render_scene(furnace_box(0.0f, 1.0f), box_camera(), 12, 12, s).image;
        REQUIRE(image_finite(black));
        for (const Color& c : black.pixels) REQUIRE(c.x == Approx(1.0).epsilon(1e-5));
        const Image white = render_scene(furnace_box(1.0f, 1.0f), box_camera(), 12, 12, s).image;
        REQUIRE(image_finite(white));
        CAPTURE(int(mode), image_mean(white).x);
        REQUIRE(image_mean(white).x == Approx(4.0).epsilon(0.02));
        for (const Color& c : white.pixels) REQUIRE(c.x == Approx(4.0).epsilon(0.025));
    }
}

TEST_CASE("extremes: albedo 0 plane under a point light is black, albedo 1 is I cos/(pi d^2)",
          "[extremes]") {
    // Point light I = 3 at height 2 over a 10 x 10 plane, bounces 1 (a plane never sees itself, so
    // the gather adds nothing). Metric: albedo 0 -> every pixel exactly 0; albedo 1 -> the centre
    // pixel within 0.5% of I / (pi d^2) (cos = 1 there).
    for (float albedo : {0.0f, 1.0f}) {
        Scene scene = plane_scene(albedo);
        scene.finalize();
        PunctualLight light;
        light.position = Vec3(0, 0, 2);
        light.intensity = Color(3.0f);
        scene.lights.push_back(light);
        const Image img =
            render_scene(scene, top_down_camera(5.0f, 0.01f), 1, 1, small_settings(1, 2000)).image;
        REQUIRE(image_finite(img));
        CAPTURE(albedo, img.pixels[0].x);
        if (albedo == 0.0f)
            REQUIRE(all_black(img));
        else
            REQUIRE(img.pixels[0].x == Approx(3.0 / (M_PI * 4.0)).epsilon(0.005));
    }
}

TEST_CASE("extremes: furnace with albedo 0.999 and 50 bounces", "[extremes][furnace]") {
    // Sum of 0.999^k, k = 0..51 = 50.70. Every surfel gather of a closed box must return all of
    // its light, or 50 bounces compound the loss (each gather lost ~0.3% until the microbuffer
    // kept near-field triangles and disks of one wall in one layer and stopped bilinear taps
    // spilling coverage across a crease: -7.9% here then). Metric: every pixel finite, the mean
    // within 0.5% of the sum and every pixel within 1%. 3000 surfels and 8 x 8 pixels keep it
    // fast.
    RenderSettings s = small_settings(50, 3000);
    const double expected = furnace_expected(0.999, 50);
    const Image img = render_scene(furnace_box(0.999f, 1.0f), box_camera(), 8, 8, s).image;
    REQUIRE(image_finite(img));
    double lo = 1e30, hi = 0.0;
    for (const Color& c : img.pixels)
        lo = std::min(lo, double(c.x)), hi = std::max(hi, double(c.x));
    CAPTURE(expected, image_mean(img).x, lo, hi);
    REQUIRE(image_mean(img).x == Approx(expected).epsilon(0.005));
    REQUIRE(lo > expected * 0.99);
    REQUIRE(hi < expected * 1.01);
}

TEST_CASE("extremes: emission 1e6 is exact in float EXR and saturates in half", "[extremes]") {
    // A directly seen emitter of radiance 1e6 (furnace, albedo 0, bounces 0). Metric: every Image
    // pixel is exactly 1e6; a float EXR reports no saturation and reads back exactly; a half EXR
    // reports saturated > 0 (1e6 > 65504), replaces nothing as non-finite and reads back as the
    // finite 65504.
    RenderSettings s = small_settings(0);
    const Image img = render_scene(furnace_box(0.0f, 1e6f), box_camera(), 8, 8, s).image;
    REQUIRE(image_finite(img));
    for (const Color& c : img.pixels) REQUIRE(c == Color(1e6f));

    const std::string path_float = "test_extremes_float.exr", path_half = "test_extremes_half.exr";
    EncodeOptions opt;
    EncodeReport full;
    write_image(img, path_float, opt, &full);
    CHECK(full.saturated == 0);
    CHECK(full.nonfinite_replaced == 0);
    const Image back = read_exr(path_float);
    REQUIRE(back.pixels.size() == img.pixels.size());
    for (const Color& c : back.pixels) REQUIRE(c == Color(1e6f));

    opt.half = true;
    EncodeReport half;
    write_image(img, path_half, opt, &half);
    CAPTURE(half.saturated);
    CHECK(half.saturated > 0);
    CHECK(half.nonfinite_replaced == 0);
    const Image back_half = read_exr(path_half);
    REQUIRE(image_finite(back_half));
    for (const Color& c : back_half.pixels) REQUIRE(c == Color(65504.0f));
    std::remove(path_float.c_str());
    std::remove(path_half.c_str());
}

TEST_CASE("extremes: PBGI knobs at both ends of their range keep the furnace", "[extremes]") {
    // Furnace rho 0.5, emission 1, bounces 1: expected 1 + 0.5 + 0.25 = 1.75. With surfels as
    // area lights all but the emission (0.75 of 1.75) comes through the gather; the sampled mode
    // is used where the surfel mode's per-surfel emitter gather is too slow for a unit test
    // (microbuffer_res 64: 16 s). Metric: image mean within `tol` of 1.75, every pixel finite.
    // Thresholds: 2% (the furnace's own) where the knob refines or keeps the answer; looser, stated
    // per case, where it coarsens to the extreme. Measured: res 1 -12.9%, res 64 -1.2% (the
    // surfel mode loses -4.7% there), max_solid_angle 1e-5 -0.1% and 10 -3.1%, spacing 0.05
    // -0.03% and 100 exact, leaf_size 1 -0.2%.
    struct Case {
        const char* name;
        RenderSettings s;
        double tol;
    };
    auto with = [](AreaLightMode mode, auto edit) {
        RenderSettings s = small_settings(1, 3000);
        s.area_lights = mode;
        edit(s);
        return s;
    };
    const AreaLightMode surfels = AreaLightMode::Surfels, sampled = AreaLightMode::Sampled;
    const Case cases[] = {
        {"microbuffer_res 1", with(surfels, [](RenderSettings& s) { s.microbuffer_res = 1; }), 0.2},
        {"microbuffer_res 64", with(sampled, [](RenderSettings& s) { s.microbuffer_res = 64; }),
         0.02},
        {"max_solid_angle 1e-5", with(surfels, [](RenderSettings& s) { s.max_solid_angle = 1e-5; }),
         0.02},
        {"max_solid_angle 10", with(surfels, [](RenderSettings& s) { s.max_solid_angle = 10.0; }),
         0.05},
        {"surfel_spacing 0.05 (triangle legs 2)",
         with(sampled, [](RenderSettings& s) { s.surfel_spacing = 0.05; }), 0.02},
        {"surfel_spacing 100 (one surfel per triangle)",
         with(surfels, [](RenderSettings& s) { s.surfel_spacing = 100.0; }), 0.05},
        {"leaf_size 1", with(surfels, [](RenderSettings& s) { s.leaf_size = 1; }), 0.02},
    };
    const double expected = furnace_expected(0.5, 1);
    const Scene scene = furnace_box(0.5f, 1.0f);
    for (const Case& c : cases) {
        const Image img = render_scene(scene, box_camera(), 12, 12, c.s).image;
        const double mean = image_mean(img).x;
        CAPTURE(c.name, mean, expected);
        REQUIRE(image_finite(img));
        CHECK(mean == Approx(expected).epsilon(c.tol));
    }
}

TEST_CASE("extremes: the same knobs on a lit interior stay finite and near the default",
          "[extremes]") {
    // Lit box, bounces 1, default knobs as the reference. Metric: every pixel finite and >= 0;
    // image mean within `tol` of the default render: 5% where the knob refines, 15% where it
    // coarsens to the extreme (res 1, one surfel per triangle, the whole cloud as one cluster).
    // Measured: res 1 10.8%, res 64 3.8%, max_solid_angle 1e-5 0.2% and 10 4.7%, spacing 100
    // 10.9%, leaf_size 1 0.01%.
    const Scene scene = lit_box();
    const RenderSettings base = small_settings(1, 3000);
    const Image reference = render_scene(scene, box_camera(), 12, 12, base).image;
    REQUIRE(image_finite(reference));
    auto check = [&](const char* name, RenderSettings s, double tol) {
        const Image img = render_scene(scene, box_camera(), 12, 12, s).image;
        const double err = relative(image_mean(img).x, image_mean(reference).x);
        CAPTURE(name, err);
        REQUIRE(image_finite(img));
        for (const Color& c : img.pixels) REQUIRE(c.x >= 0.0f);
        CHECK(err < tol);
    };
    RenderSettings s = base;
    s.microbuffer_res = 1;
    check("microbuffer_res 1", s, 0.15);
    s = base;
    s.microbuffer_res = 64;
    check("microbuffer_res 64", s, 0.05);
    s = base;
    s.max_solid_angle = 1e-5;
    check("max_solid_angle 1e-5", s, 0.05);
    s = base;
    s.max_solid_angle = 10.0;
    check("max_solid_angle 10", s, 0.15);
    s = base;
    s.surfel_spacing = 100.0;
    check("surfel_spacing 100", s, 0.15);
    s = base;
    s.leaf_size = 1;
    check("leaf_size 1", s, 0.05);
}

TEST_CASE("extremes: an absurd surfel_spacing is refused naming surfel_spacing", "[extremes]") {
    // 1e-6 units on a 10 x 10 plane asks for ~1e14 surfels: the bake must refuse with
    // LimitExceeded (where = surfel_spacing, the limit in the message) before allocating.
    Scene scene = plane_scene(0.5f);
    scene.finalize();
    PunctualLight light;
    light.position = Vec3(0, 0, 2);
    scene.lights.push_back(light);
    RenderSettings s = small_settings(1);
    s.surfel_spacing = 1e-6;
    try {
        render_scene(scene, top_down_camera(5.0f, 5.0f), 4, 4, s);
        FAIL("no LimitExceeded");
    } catch (const LimitExceeded& e) {
        CAPTURE(e.what());
        REQUIRE(e.where() == "surfel_spacing");
        REQUIRE(std::string(e.what()).find("surfel_spacing") != std::string::npos);
        REQUIRE(std::string(e.what()).find("50000000") != std::string::npos);
    }
}

TEST_CASE("extremes: receivers on a crease, a corner and exactly on a surfel", "[extremes]") {
    // Furnace rho 0.5, emission 1, surfels as area lights, bounces 1: every surfel carries
    // 1 + 0.5 = 1.5, so a receiver inside sees a uniform hemisphere, E = pi x 1.5 = E0.
    // Exactly on a crease or corner the receiver is on the box's boundary: taken literally, the
    // part of its hemisphere beyond the adjacent wall's plane is the (black) outside and E / E0
    // is the cosine-weighted interior fraction f (1/2 for either wall's normal, 1/sqrt(2) for the
    // bisector, 1/4 at a corner with the floor's normal); seen from just inside, E / E0 = 1.
    // Metrics: on the crease, E / E0 in [f - 2%, 1 + 3%] (either reading, nothing else); 1e-5 to
    // 1e-2 inside the crease, and exactly on a surfel, within 3% of 1; one float step (1e-7)
    // inside within 8% (near-field loss, measured -3.2% crease, -7.1% corner). Measured on the
    // crease: 0.4999, 0.4999, 0.7015, 0.2487 (the literal reading); inside 1e-5 to 1e-2: -1.1% to
    // -2.3%; on surfels -0.3% to -0.5%.
    Scene scene = furnace_box(0.5f, 1.0f);
    PreparedScene prepared(scene);
    RenderSettings s = small_settings(1, 3000);
    s.area_lights = AreaLightMode::Surfels;
    auto baked = bake_point_cloud(prepared, s);
    Gatherer g(baked->octree, baked->cloud, gather_options(s));
    const double e0 = M_PI * 1.5;
    auto fraction = [&](Vec3 p, Vec3 n) {
        const Color e = g.irradiance(p, glm::normalize(n));
        REQUIRE(all_finite(e));
        return double(e.x) / e0;
    };
    const Vec3 wx(1, 0, 0), wy(0, 1, 0), up(0, 0, 1), bisector(1, 1, 0);
    auto between = [](double v, double f) { return v > f - 0.02 && v < 1.03; };
    const double on_x = fraction(Vec3(-1, -1, 0.3f), wx), on_y = fraction(Vec3(-1, -1, 0.3f), wy);
    const double on_b = fraction(Vec3(-1, -1, 0.3f), bisector);
    const double on_c = fraction(Vec3(-1, -1, -1), up);
    CAPTURE(on_x, on_y, on_b, on_c);
    CHECK(between(on_x, 0.5));
    CHECK(between(on_y, 0.5));
    CHECK(between(on_b, std::sqrt(0.5)));
    CHECK(between(on_c, 0.25));
    for (float eps : {1e-7f, 1e-5f, 1e-3f, 1e-2f}) {
        const double tol = eps < 1e-6f ? 0.08 : 0.03;
        CAPTURE(eps);
        CHECK(fraction(Vec3(-1, -1 + eps, 0.3f), wx) == Approx(1.0).epsilon(tol));
        CHECK(fraction(Vec3(-1 + eps, -1, 0.3f), wy) == Approx(1.0).epsilon(tol));
        CHECK(fraction(Vec3(-1 + eps, -1 + eps, 0.3f), bisector) == Approx(1.0).epsilon(tol));
        CHECK(fraction(Vec3(-1 + eps, -1 + eps, -1), up) == Approx(1.0).epsilon(tol));
    }
    for (size_t i : {size_t(0), size_t(1000), baked->cloud.size() - 1}) {
        CAPTURE(i);
        CHECK(fraction(baked->cloud.positions[i], baked->cloud.normals[i]) ==
              Approx(1.0).epsilon(0.03));
    }
}

TEST_CASE("extremes: grazing light", "[extremes]") {
    // Directional light of irradiance 2 on a plane of albedo 0.8, bounces 1. Metric: the pixel is
    // rho/pi x 2 cos(theta) within 0.5% at theta = 80, 89 and 89.9 degrees; exactly 0 at 90 degrees
    // (in the plane) and below the horizon. A point light in the plane gives 0 too.
    const float rho = 0.8f;
    for (double deg : {80.0, 89.0, 89.9, 90.0, 90.5}) {
        Scene scene = plane_scene(rho);
        scene.finalize();
        const double th = deg * M_PI / 180.0;
        PunctualLight light;
        light.type = LightType::Directional;
        light.direction = -Vec3(float(std::sin(th)), 0.0f, float(std::cos(th)));
        light.intensity = Color(2.0f);
        scene.lights.push_back(light);
        const Image img =
            render_scene(scene, top_down_camera(5.0f, 0.01f), 1, 1, small_settings(1, 2000)).image;
        REQUIRE(image_finite(img));
        const double expected = std::max(0.0, rho / M_PI * 2.0 * std::cos(th));
        CAPTURE(deg, img.pixels[0].x, expected);
        if (deg >= 90.0)
            REQUIRE(img.pixels[0].x == Approx(expected).margin(1e-6));
        else
            REQUIRE(img.pixels[0].x == Approx(expected).epsilon(0.005));
    }
    Scene scene = plane_scene(rho);
    scene.finalize();
    PunctualLight light;
    light.position = Vec3(2, 0, 0);
    light.intensity = Color(5.0f);
    scene.lights.push_back(light);
    const Image img =
        render_scene(scene, top_down_camera(5.0f, 4.0f), 8, 8, small_settings(1, 2000)).image;
    REQUIRE(image_finite(img));
    for (const Color& c : img.pixels) REQUIRE(c.x == Approx(0.0).margin(1e-6));
}

TEST_CASE("extremes: coincident coplanar triangles", "[extremes]") {
    // Two copies of the same 10 x 10 quad on top of each other under a point light (I = 3 at
    // height 2), bounces 1. Same albedo: the centre pixel within 0.5% of rho I/(pi d^2). Albedos
    // 0.3 and 0.7: every pixel is one of the two single-layer values within 0.5% (z-fighting
    // picks one; it must not mix, add or go dark).
    for (float second : {0.5f, 0.7f}) {
        const float first = second == 0.5f ? 0.5f : 0.3f;
        Scene scene;
        const uint32_t m0 = scene.add_material(grey(first)), m1 = scene.add_material(grey(second));
        for (uint32_t m : {m0, m1})
            scene.add_quad({-5, -5, 0}, {5, -5, 0}, {5, 5, 0}, {-5, 5, 0}, m);
        scene.finalize();
        PunctualLight light;
        light.position = Vec3(0, 0, 2);
        light.intensity = Color(3.0f);
        scene.lights.push_back(light);
        const Image img =
            render_scene(scene, top_down_camera(5.0f, 1.0f), 8, 8, small_settings(1, 2000)).image;
        REQUIRE(image_finite(img));
        for (int y = 0; y < 8; ++y)
            for (int x = 0; x < 8; ++x) {
                const float px = (float(x) + 0.5f) / 4.0f - 1.0f,
                            py = 1.0f - (float(y) + 0.5f) / 4.0f;
                const double d2 = 4.0 + px * px + py * py;
                const double e = 3.0 * (2.0 / std::sqrt(d2)) / d2;  // I cos / d^2
                const double v = img.at(x, y).x;
                CAPTURE(first, second, x, y, v, first * e / M_PI, second * e / M_PI);
                const bool a = std::abs(v - first * e / M_PI) < 0.005 * first * e / M_PI;
                const bool b = std::abs(v - second * e / M_PI) < 0.005 * second * e / M_PI;
                REQUIRE((a || b));
            }
    }
}

TEST_CASE("extremes: a one-triangle scene", "[extremes]") {
    // One triangle (legs 4 in z = 0, albedo 0.5) under a point light I = 3 at height 2, bounces 1
    // (the gather runs on a cloud of one triangle). Metric: every pixel finite; a pixel at
    // (0.5, 0.5) within 0.5% of rho I cos/(pi d^2); a pixel off the triangle exactly 0.
    Scene scene;
    scene.add_triangle({0, 0, 0}, {4, 0, 0}, {0, 4, 0}, scene.add_material(grey(0.5f)));
    scene.finalize();
    PunctualLight light;
    light.position = Vec3(0, 0, 2);
    light.intensity = Color(3.0f);
    scene.lights.push_back(light);
    // 8 x 8 pixels over [-4, 4]^2: pixel (4, 3) is centred on (0.5, 0.5); pixel (0, 0) on
    // (-3.5, 3.5), off the triangle.
    const Image img =
        render_scene(scene, top_down_camera(5.0f, 4.0f), 8, 8, small_settings(1, 2000)).image;
    REQUIRE(image_finite(img));
    const double d2 = 4.0 + 0.5;
    const double expected = 0.5 / M_PI * 3.0 * (2.0 / std::sqrt(d2)) / d2;
    CAPTURE(img.at(4, 3).x, expected);
    REQUIRE(img.at(4, 3).x == Approx(expected).epsilon(0.005));
    REQUIRE(img.at(0, 0).x == 0.0f);
}

TEST_CASE("extremes: an empty scene renders black", "[extremes]") {
    // No triangles (with and without a light), PBGI bounces 0/1/3 and the path tracer: every
    // pixel exactly 0, no crash.
    for (bool with_light : {false, true}) {
        Scene scene;
        scene.finalize();
        if (with_light) scene.lights.push_back(PunctualLight{});
        for (int bounces : {0, 1, 3}) {
            RenderSettings s = small_settings(bounces);
            const Image img = render_scene(scene, box_camera(), 8, 8, s).image;
            CAPTURE(with_light, bounces);
            REQUIRE(image_finite(img));
            REQUIRE(all_black(img));
        }
        RenderSettings pt = small_settings(2);
        pt.method = RenderMethod::PathTrace;
        const Image img = render_scene(scene, box_camera(), 8, 8, pt).image;
        REQUIRE(image_finite(img));
        REQUIRE(all_black(img));
    }
}

TEST_CASE("extremes: a 1x1 image", "[extremes]") {
    // Furnace rho 0.5, bounces 1, one pixel: within 2% of 1 + 0.5 + 0.25, AOVs finite.
    const Image img =
        render_scene(furnace_box(0.5f, 1.0f), box_camera(), 1, 1, small_settings(1)).image;
    REQUIRE(img.pixels.size() == 1);
    REQUIRE(image_finite(img));
    REQUIRE(img.pixels[0].x == Approx(furnace_expected(0.5, 1)).epsilon(0.02));
}

TEST_CASE("extremes: a very large image is refused with the limit in the message", "[extremes]") {
    // check_job_limits runs before any work: 65536 x 65536 x 1 = 4.3e9 samples against the
    // default limit of 64Mi, and a configured limit of 1000 against 64 x 64 x 1; each throws
    // LimitExceeded whose message names the limit. Sizes outside 1..65536 are InvalidSettings.
    RenderJob job;
    job.width = job.height = 65536;
    try {
        check_job_limits(job);
        FAIL("no LimitExceeded");
    } catch (const LimitExceeded& e) {
        CAPTURE(e.what());
        REQUIRE(std::string(e.what()).find(std::to_string(64ll << 20)) != std::string::npos);
    }
    job.width = job.height = 64;
    job.max_pixels = 1000;
    try {
        check_job_limits(job);
        FAIL("no LimitExceeded");
    } catch (const LimitExceeded& e) {
        CAPTURE(e.what());
        REQUIRE(std::string(e.what()).find("1000") != std::string::npos);
    }
    // render() refuses too, before building anything.
    Scene scene;
    scene.finalize();
    PreparedScene prepared(scene);
    REQUIRE_THROWS_AS(render(prepared, job), LimitExceeded);
    job.max_pixels = 64ll << 20;
    job.width = 0;
    REQUIRE_THROWS_AS(check_job_limits(job), InvalidSettings);
    job.width = 70000;
    REQUIRE_THROWS_AS(check_job_limits(job), InvalidSettings);
}
