// Known-answer tests for direct lighting: punctual lights over a plane, an emitter seen directly,
// and the view factor of a square area light. Metric: relative error per pixel.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "lighting/direct.h"
#include "lighting/triangle_irradiance.h"
#include "math/spherical_polygon.h"
#include "support/scenes.h"
#include "util/parallel.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// World position on the z = 0 plane of pixel (x, y) for top_down_camera(h, half).
Vec3 pixel_world(int x, int y, int w, int h, float half) {
    return Vec3((2.0f * (x + 0.5f) / w - 1.0f) * half, (1.0f - 2.0f * (y + 0.5f) / h) * half, 0.0f);
}

RenderSettings direct_only() {
    RenderSettings s;
    s.bounces = 0;
    s.spp = 1;
    return s;
}

}  // namespace

TEST_CASE("point light over a diffuse plane: rho/pi I cos / d^2 within 0.5%", "[direct]") {
    const float rho = 0.6f, intensity = 50.0f;
    Scene scene = plane_scene(rho);
    PunctualLight light;
    light.type = LightType::Point;
    light.position = Vec3(0.7f, -0.3f, 2.0f);
    light.intensity = Color(intensity);
    scene.lights.push_back(light);
    scene.finalize();
    const int w = 32, h = 32;
    const float half = 4.0f;
    RenderResult r = render_scene(scene, top_down_camera(5.0f, half), w, h, direct_only());
    for (auto [x, y] : {std::pair{0, 0}, {16, 16}, {5, 27}, {31, 2}, {20, 9}}) {
        Vec3 p = pixel_world(x, y, w, h, half);
        Vec3 d = light.position - p;
        float dist2 = glm::dot(d, d);
        float cos_t = d.z / std::sqrt(dist2);
        float expected = rho / kPi * intensity * cos_t / dist2;
        CAPTURE(x, y, expected);
        REQUIRE(r.image.at(x, y).x == Approx(expected).epsilon(0.005));
    }
}

TEST_CASE("directional light: rho/pi E cos", "[direct]") {
    Scene scene = plane_scene(0.5f);
    PunctualLight sun;
    sun.type = LightType::Directional;
    sun.direction = glm::normalize(Vec3(1.0f, 0.0f, -1.0f));
    sun.intensity = Color(3.0f);
    scene.lights.push_back(sun);
    scene.finalize();
    RenderResult r = render_scene(scene, top_down_camera(5.0f, 4.0f), 8, 8, direct_only());
    float expected = 0.5f / kPi * 3.0f * std::cos(kPi / 4);
    REQUIRE(r.image.at(3, 3).x == Approx(expected).epsilon(0.005));
    REQUIRE(r.image.at(7, 0).y == Approx(expected).epsilon(0.005));
}

TEST_CASE("spot light: full inside the inner cone, zero outside the outer", "[direct]") {
    Scene scene = plane_scene(1.0f, 20.0f);
    PunctualLight spot;
    spot.type = LightType::Spot;
    spot.position = Vec3(0, 0, 1);
    spot.direction = Vec3(0, 0, -1);
    spot.intensity = Color(10.0f);
    spot.inner_cone = 0.3f;
    spot.outer_cone = 0.5f;
    scene.lights.push_back(spot);
    scene.finalize();
    const int w = 64, h = 64;
    const float half = 2.0f;
    RenderResult r = render_scene(scene, top_down_camera(5.0f, half), w, h, direct_only());
    int inside = 0, outside = 0, between = 0;
    for (int y = 0; y < h; y += 3) {
        for (int x = 0; x < w; x += 3) {
            Vec3 p = pixel_world(x, y, w, h, half);
            Vec3 d = spot.position - p;
            float dist2 = glm::dot(d, d);
            float angle = std::acos(d.z / std::sqrt(dist2));
            float full = 1.0f / kPi * 10.0f * (d.z / std::sqrt(dist2)) / dist2;
            float v = r.image.at(x, y).x;
            if (angle < spot.inner_cone - 0.01f) {
                REQUIRE(v == Approx(full).epsilon(0.005));
                ++inside;
            } else if (angle > spot.outer_cone + 0.01f) {
                REQUIRE(v == 0.0f);
                ++outside;
            } else {
                // The spec's smooth falloff in between.
                float att = spot_falloff(spot, std::cos(angle));
                REQUIRE(v == Approx(full * att).epsilon(0.01).margin(1e-5));
                ++between;
            }
        }
    }
    REQUIRE(inside > 10);
    REQUIRE(outside > 10);
    REQUIRE(between > 3);
}

TEST_CASE("an emitter seen directly equals its radiance", "[direct]") {
    Scene scene;
    Material m;
    m.base_color = Color(0.3f);
    m.emissive = Color(2.5f, 1.0f, 0.25f);
    m.metallic = 0.0f;
    uint32_t mat = scene.add_material(m);
    scene.add_quad({-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, mat);
    scene.finalize();
    RenderResult r = render_scene(scene, top_down_camera(3.0f, 0.5f), 4, 4, direct_only());
    for (const Color& c : r.image.pixels) {
        REQUIRE(c.x == Approx(2.5f).epsilon(1e-6));
        REQUIRE(c.y == Approx(1.0f).epsilon(1e-6));
        REQUIRE(c.z == Approx(0.25f).epsilon(1e-6));
    }
}

TEST_CASE("square area light over a point: rho Le F within 1%", "[direct]") {
    for (float d : {0.05f, 0.25f, 1.0f, 4.0f}) {
        const float rho = 0.8f, le = 5.0f, s = 1.0f;
        Scene scene = parallel_squares(s, d, rho, le);
        // The emitter hides the receiver from any camera above it, so query the receiver's
        // centre directly with the code camera points use.
        PreparedScene prepared(scene);
        DirectOptions opt;
        Color e = prepared.lights().irradiance(Vec3(0.0f), Vec3(0, 0, 1), opt, 7);
        double expected = rho * le * view_factor_point_square(s, d);
        CAPTURE(d);
        REQUIRE(rho / kPi * e.x == Approx(expected).epsilon(0.01));
    }
}

TEST_CASE("an emitter across the receiver's horizon, one point: the clipped irradiance",
          "[direct]") {
    // The emitter square (side 1, radiance 5, facing -z) at height 1 spans x in [-0.5, 0.5];
    // the receiver at the origin faces +x, so its horizon (x = 0) halves the emitter. Nothing
    // occludes, so every estimate must be the analytic irradiance of the half with x > 0, even
    // with one point per triangle, most of which land below the horizon (they once read 0).
    const float le = 5.0f;
    Scene scene = parallel_squares(1.0f, 1.0f, 0.8f, le);
    // The receiver lies on the face (x = 0) of a block under the emitter, as in the Cornell box:
    // a shadow ray to a point below the horizon meets the block's top from inside.
    Material wall;
    wall.base_color = Color(0.5f);
    wall.metallic = 0.0f;
    const uint32_t w = scene.add_material(wall);
    scene.add_quad({0, -1, 0}, {0, 1, 0}, {0, 1, 0.9f}, {0, -1, 0.9f}, w);                // face
    scene.add_quad({0, -1, 0.9f}, {0, 1, 0.9f}, {-0.3f, 1, 0.9f}, {-0.3f, -1, 0.9f}, w);  // top
    scene.finalize();
    PreparedScene prepared(scene);
    DirectOptions opt;
    opt.samples = 1;
    Vec3 half[4] = {{0, -0.5f, 1}, {0.5f, -0.5f, 1}, {0.5f, 0.5f, 1}, {0, 0.5f, 1}};
    const Vec3 p(0.0f, 0.0f, 0.5f), n(1.0f, 0.0f, 0.0f);
    const float expected = le * polygon_irradiance(p, n, half, 4);
    REQUIRE(expected > 0.1f);
    for (uint32_t stream = 0; stream < 64; ++stream) {
        CAPTURE(stream);
        REQUIRE(prepared.lights().irradiance(p, n, opt, stream).x ==
                Approx(expected).epsilon(1e-4));
        REQUIRE(prepared.lights().irradiance(p, n, opt, SequenceSample{7u, stream}).x ==
                Approx(expected).epsilon(1e-4));
    }
}

TEST_CASE("Lambert polygon formula: known view factors", "[direct]") {
    // Howell: point under the centre of a unit square at height 1 -> F = 0.2395 (4 x 0.05987).
    Vec3 quad[4] = {{-0.5f, -0.5f, 1}, {0.5f, -0.5f, 1}, {0.5f, 0.5f, 1}, {-0.5f, 0.5f, 1}};
    float e = polygon_irradiance(Vec3(0), Vec3(0, 0, 1), quad, 4);
    REQUIRE(e / kPi == Approx(view_factor_point_square(1.0, 1.0)).epsilon(1e-5));
    REQUIRE(view_factor_point_square(1.0, 1.0) == Approx(0.2395).epsilon(1e-3));
    // A polygon half below the horizon is clipped: the upper half of a vertical square.
    Vec3 wall[4] = {{-1, 1, -1}, {1, 1, -1}, {1, 1, 1}, {-1, 1, 1}};
    Vec3 top[4] = {{-1, 1, 0}, {1, 1, 0}, {1, 1, 1}, {-1, 1, 1}};
    REQUIRE(polygon_irradiance(Vec3(0), Vec3(0, 0, 1), wall, 4) ==
            Approx(polygon_irradiance(Vec3(0), Vec3(0, 0, 1), top, 4)).epsilon(1e-5));
}

TEST_CASE("atan2_upper: within 2e-15 relative of std::atan2 over the upper half-plane",
          "[direct]") {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    double worst = 0.0;
    for (int i = 0; i < 200000; ++i) {
        // Angles over (0, pi], a third of them tiny (down to 1e-9 rad, the far-emitter edges).
        const double theta = i % 3 == 0 ? std::pow(10.0, -9.0 * unit(rng)) : kPi * unit(rng);
        const double scale = std::pow(10.0, 6.0 * unit(rng) - 3.0);  // any length, not just unit
        const double y = scale * std::sin(theta), x = scale * std::cos(theta);
        if (!(y > 0.0)) continue;
        const double exact = std::atan2(y, x);
        worst = std::max(worst, std::abs(atan2_upper(y, x) - exact) / exact);
    }
    REQUIRE(worst < 2e-15);
    const double pi = std::acos(-1.0);
    REQUIRE(atan2_upper(1.0, 0.0) == Approx(pi / 2).epsilon(1e-15));
    REQUIRE(atan2_upper(0.0, -1.0) == Approx(pi).epsilon(1e-15));
    REQUIRE(atan2_upper(0.0, 1.0) == 0.0);
}

TEST_CASE("triangle_irradiance: within 1e-6 relative of polygon_irradiance, clipped or not",
          "[direct]") {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    auto point = [&] { return Vec3(u(rng), u(rng), u(rng)); };
    int compared = 0, clipped = 0;
    for (int i = 0; i < 20000; ++i) {
        // Triangles of every size, from 2 m across to 2 mm seen from about 1 m.
        const float size = std::pow(10.0f, -3.0f * (0.5f + 0.5f * u(rng)));
        const Vec3 centre = point(), p = point();
        const Vec3 n = glm::normalize(point() + Vec3(0.0f, 0.0f, 1e-3f));
        const Vec3 v[3] = {centre + size * point(), centre + size * point(),
                           centre + size * point()};
        const float exact = polygon_irradiance(p, n, v, 3);
        const float fast = triangle_irradiance(p, n, v[0], v[1], v[2]);
        if (!(exact > 0.0f)) {
            REQUIRE(!(fast > 1e-12f));
            continue;
        }
        ++compared;
        if (glm::dot(n, v[0] - p) < 0 || glm::dot(n, v[1] - p) < 0 || glm::dot(n, v[2] - p) < 0)
            ++clipped;
        REQUIRE(std::abs(fast - exact) <= 1e-6f * exact + 1e-12f);
    }
    // Both branches were exercised.
    REQUIRE(compared > 5000);
    REQUIRE(clipped > 1000);
}

TEST_CASE("renders are deterministic and identical for 1 and 2 threads", "[direct][determinism]") {
    Scene scene = furnace_box(0.7f, 1.0f);
    PunctualLight light;
    light.position = Vec3(0.2f, 0.3f, 0.1f);
    light.intensity = Color(1.0f);
    scene.lights.push_back(light);
    Camera cam;
    cam.position = Vec3(0, 0, 0.5f);
    cam.forward = glm::normalize(Vec3(0.3f, 0.2f, -1));
    cam.up = glm::normalize(glm::cross(glm::cross(cam.forward, Vec3(0, 1, 0)), cam.forward));
    RenderSettings s;
    s.spp = 2;
    s.surfel_count = 3000;
    s.bounces = 2;
    Image a, b, c;
    {
        ThreadLimit one(1);
        a = render_scene(scene, cam, 24, 24, s).image;
    }
    {
        ThreadLimit two(2);
        b = render_scene(scene, cam, 24, 24, s).image;
        c = render_scene(scene, cam, 24, 24, s).image;
    }
    REQUIRE(a.pixels == b.pixels);
    REQUIRE(b.pixels == c.pixels);
    REQUIRE(image_finite(a));
}
