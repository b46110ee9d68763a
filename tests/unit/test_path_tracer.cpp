// The reference path tracer against known answers: the furnace, a point light over a plane, view
// factors of square emitters (with occlusion and two emitters of unequal power), one-sided
// emission; then invariants: AOVs add up, deterministic for a seed, identical for 1 and 2 threads.
//
// Noise metric: in these scenes every pixel of the image has the same expected value, so pixel
// values are independent estimates of it; the mean over pixels must lie within kSigmas standard
// errors (sample standard deviation / sqrt(pixels)) of the analytic value, and each test also
// requires the standard error to be small, so a pass is not just noise hiding a bias.
#include <catch2/catch.hpp>
#include <cmath>

#include "material/bsdf.h"
#include "render/path_tracer.h"
#include "support/bsdf_quadrature.h"
#include "support/scenes.h"
#include "util/parallel.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

constexpr double kSigmas = 4.0;  // two-sided, about 6e-5 false-alarm rate per check

struct Estimate {
    double mean = 0.0, std_error = 0.0;
};

// Mean and standard error of the red channel over the pixels.
Estimate pixel_estimate(const Image& image) {
    const double n = double(image.pixels.size());
    double sum = 0.0, sum2 = 0.0;
    for (const Color& c : image.pixels) {
        sum += c.x;
        sum2 += double(c.x) * c.x;
    }
    Estimate e;
    e.mean = sum / n;
    const double var = std::max(0.0, (sum2 - n * e.mean * e.mean) / (n - 1.0));
    e.std_error = std::sqrt(var / n);
    return e;
}

RenderSettings path_traced(int spp, int bounces, uint32_t seed = 0) {
    RenderSettings s;
    s.method = RenderMethod::PathTrace;
    s.spp = spp;
    s.bounces = bounces;
    s.seed = seed;
    return s;
}

const float* aov(const Image& image, const char* name) {
    const Aov* a = image.find_aov(name);
    REQUIRE(a != nullptr);
    return a->data.data();
}

bool identical(const Image& a, const Image& b) {
    if (a.pixels != b.pixels || a.aovs.size() != b.aovs.size()) return false;
    for (size_t i = 0; i < a.aovs.size(); ++i)
        if (a.aovs[i].data != b.aovs[i].data) return false;
    return true;
}

// A square of side s at height z, centred on the z axis, emitting le downwards (-z), or upwards
// when `facing_up`; black (albedo 0).
void add_emitting_square(Scene& scene, float s, float z, float le, bool facing_up = false,
                         bool double_sided = false) {
    Material m;
    m.base_color = Color(0.0f);
    m.emissive = Color(le);
    m.metallic = 0.0f;
    m.double_sided = double_sided;
    const uint32_t mat = scene.add_material(m);
    const float h = 0.5f * s;
    if (facing_up)
        scene.add_quad({-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}, mat);
    else
        scene.add_quad({-h, -h, z}, {-h, h, z}, {h, h, z}, {h, -h, z}, mat);
}

// Receiver centre through a narrow orthographic view from `camera_z` down; 16x16 pixels.
Estimate receiver_centre(const Scene& scene, float camera_z, int spp, int bounces) {
    RenderResult r = render_scene(scene, top_down_camera(camera_z, 1e-3f * camera_z), 16, 16,
                                  path_traced(spp, bounces));
    REQUIRE(image_finite(r.image));
    return pixel_estimate(r.image);
}

}  // namespace

TEST_CASE("pathtrace furnace: mean = sum rho^k, k = 0..B+1, within 4 standard errors",
          "[pathtrace][furnace]") {
    struct Case {
        double rho;
        int bounces;
    };
    // B >= 3 runs paths past kRouletteAfter, so roulette must be unbiased to pass; rho 0.999 with
    // 50 bounces is the near-lossless extreme (the sum is 50.7).
    for (Case c : {Case{0.5, 0}, Case{0.5, 1}, Case{0.9, 0}, Case{0.9, 1}, Case{0.9, 3},
                   Case{0.9, 8}, Case{0.99, 20}, Case{0.999, 50}}) {
        Scene scene = furnace_box(float(c.rho), 1.0f);
        RenderResult r =
            render_scene(scene, inside_box_camera(), 16, 16, path_traced(64, c.bounces));
        REQUIRE(image_finite(r.image));
        const double expected = furnace_expected(c.rho, c.bounces);
        const Estimate e = pixel_estimate(r.image);
        CAPTURE(c.rho, c.bounces, expected, e.mean, e.std_error);
        REQUIRE(std::abs(e.mean - expected) < kSigmas * e.std_error);
        REQUIRE(e.std_error < 0.005 * expected);  // the check has power: SE below 0.5%

        // AOVs add up: beauty = emitted (1) + direct + indirect per pixel, to float rounding;
        // direct alone is the first reflection, rho.
        const float* direct = aov(r.image, "direct");
        const float* indirect = aov(r.image, "indirect");
        double direct_sum = 0.0;
        for (size_t i = 0; i < r.image.pixels.size(); ++i) {
            REQUIRE(r.image.pixels[i].x ==
                    Approx(1.0 + direct[3 * i] + indirect[3 * i]).epsilon(1e-5));
            direct_sum += direct[3 * i];
            if (c.bounces == 0) REQUIRE(indirect[3 * i] == 0.0f);
        }
        REQUIRE(direct_sum / double(r.image.pixels.size()) == Approx(c.rho).epsilon(0.01));
    }
}

TEST_CASE("pathtrace point light over a plane: rho/pi I cos / d^2 per pixel within 0.1%",
          "[pathtrace][direct]") {
    const float rho = 0.6f, intensity = 50.0f, half = 4.0f;
    Scene scene = plane_scene(rho);
    PunctualLight light;
    light.position = Vec3(0.7f, -0.3f, 2.0f);
    light.intensity = Color(intensity);
    scene.lights.push_back(light);
    scene.finalize();
    const int w = 24, h = 24;
    // One sample per pixel sits at the pixel centre; a flat plane never lights itself, so bounces
    // add nothing and the answer is exact at any B.
    for (int bounces : {0, 2}) {
        RenderResult r =
            render_scene(scene, top_down_camera(5.0f, half), w, h, path_traced(1, bounces));
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const Vec3 p((2.0f * (x + 0.5f) / w - 1.0f) * half,
                             (1.0f - 2.0f * (y + 0.5f) / h) * half, 0.0f);
                const Vec3 d = light.position - p;
                const double d2 = glm::dot(d, d);
                const double expected = rho / M_PI * intensity * (d.z / std::sqrt(d2)) / d2;
                CAPTURE(bounces, x, y);
                REQUIRE(r.image.at(x, y).x == Approx(expected).epsilon(1e-3));
            }
        }
    }
}

TEST_CASE("pathtrace view factor: receiver centre = rho Le F within 4 standard errors",
          "[pathtrace][viewfactor]") {
    const float rho = 0.8f, le = 4.0f, s = 1.0f;
    // d = 0.1: the emitter fills most of the hemisphere, where BSDF samples carry the MIS weight;
    // d = 3: a small emitter, where light samples do.
    for (float d : {0.1f, 0.3f, 1.0f, 3.0f}) {
        Scene scene = parallel_squares(s, d, rho, le);
        const double expected = rho * le * view_factor_point_square(s, d);
        for (int bounces : {0, 2}) {
            const Estimate e = receiver_centre(scene, 0.5f * d, 64, bounces);
            CAPTURE(d, bounces, expected, e.mean, e.std_error);
            REQUIRE(std::abs(e.mean - expected) < kSigmas * e.std_error);
            REQUIRE(e.std_error < 0.005 * expected);
        }
    }
}

TEST_CASE("pathtrace two emitters, one shading the other: exact sum of view factors",
          "[pathtrace][viewfactor]") {
    // A bright small square (side 0.2, Le 100, z = 0.5) hides the centre of a dim large one
    // (side 1, Le 4, z = 1) from the receiver's centre; it subtends what a 0.4 square at z = 1
    // would, so E / pi = 4 (F(1, 1) - F(0.4, 1)) + 100 F(0.2, 0.5). Power sampling picks the
    // small square 2.5x as often as the large one.
    const float rho = 0.8f;
    Scene scene = parallel_squares(1.0f, 1.0f, rho, 4.0f);
    add_emitting_square(scene, 0.2f, 0.5f, 100.0f);
    scene.finalize();
    const double f_large = view_factor_point_square(1.0, 1.0) - view_factor_point_square(0.4, 1.0);
    const double expected = rho * (4.0 * f_large + 100.0 * view_factor_point_square(0.2, 0.5));
    const Estimate e = receiver_centre(scene, 0.25f, 64, 0);
    CAPTURE(expected, e.mean, e.std_error);
    REQUIRE(std::abs(e.mean - expected) < kSigmas * e.std_error);
    REQUIRE(e.std_error < 0.01 * expected);
}

TEST_CASE("pathtrace emission is one-sided unless double-sided", "[pathtrace][viewfactor]") {
    const float rho = 0.8f, le = 4.0f, d = 0.5f;
    const double expected = rho * le * view_factor_point_square(1.0, d);
    Scene receiver = plane_scene(rho, 1.0f);
    // Facing away from the receiver: exactly dark, at any bounce count (it is the only light).
    Scene away = receiver;
    add_emitting_square(away, 1.0f, d, le, /*facing_up=*/true);
    away.finalize();
    for (int bounces : {0, 3}) {
        RenderResult r =
            render_scene(away, top_down_camera(0.5f * d, 0.4f), 16, 16, path_traced(4, bounces));
        CAPTURE(bounces);
        REQUIRE(image_mean(r.image).x == 0.0f);
    }
    // Facing away but double-sided: the same light as facing the receiver.
    Scene both = receiver;
    add_emitting_square(both, 1.0f, d, le, /*facing_up=*/true, /*double_sided=*/true);
    both.finalize();
    const Estimate e = receiver_centre(both, 0.5f * d, 64, 0);
    CAPTURE(expected, e.mean, e.std_error);
    REQUIRE(std::abs(e.mean - expected) < kSigmas * e.std_error);
}

TEST_CASE("pathtrace occlusion: a plate between the squares leaves the receiver black at B = 0",
          "[pathtrace][occlusion]") {
    // The plate (1.5 s, halfway) cuts every segment between emitter and receiver, so direct light
    // is exactly zero; no noise to allow for.
    Scene scene = parallel_squares(1.0f, 0.5f, 0.8f, 4.0f, /*plate=*/true);
    RenderResult r = render_scene(scene, top_down_camera(0.1f, 0.45f), 16, 16, path_traced(4, 0));
    for (const Color& c : r.image.pixels) REQUIRE(c.x == 0.0f);
}

TEST_CASE("pathtrace is deterministic for a seed and identical for 1 and 2 threads",
          "[pathtrace][determinism]") {
    // Every feature at once: area and point lights, occlusion, six bounces (past roulette),
    // partial tiles (40 x 24).
    Scene scene = parallel_squares(1.0f, 1.0f, 0.8f, 4.0f, /*plate=*/true);
    PunctualLight light;
    light.position = Vec3(0.3f, 0.2f, 0.2f);
    light.intensity = Color(1.0f, 0.5f, 0.25f);
    scene.lights.push_back(light);
    scene.finalize();
    Camera cam;
    cam.position = Vec3(0.0f, -2.5f, 0.6f);
    cam.forward = glm::normalize(Vec3(0.0f, 1.0f, -0.15f));
    cam.up = glm::normalize(glm::cross(glm::cross(cam.forward, Vec3(0, 0, 1)), cam.forward));
    cam.yfov = 0.9f;
    auto render_with = [&](int threads, uint32_t seed) {
        ThreadLimit limit(threads);
        RenderResult r = render_scene(scene, cam, 40, 24, path_traced(4, 6, seed));
        REQUIRE(image_finite(r.image));
        return r.image;
    };
    const Image one = render_with(1, 7);
    const Image two = render_with(2, 7);
    const Image again = render_with(2, 7);
    const Image other = render_with(2, 8);
    REQUIRE(image_mean(one).x > 0.0f);
    REQUIRE(identical(one, two));
    REQUIRE(identical(two, again));
    REQUIRE(!identical(two, other));
}

TEST_CASE("pathtrace honours cancellation and refuses bad settings", "[pathtrace]") {
    Scene scene = furnace_box(0.5f, 1.0f);
    PreparedScene prepared(scene);
    RenderJob job;
    job.width = job.height = 8;
    job.camera = inside_box_camera();
    job.settings = path_traced(1, 1);
    Progress progress;
    progress.cancel();
    REQUIRE_THROWS_AS(render_path_traced(prepared, job, &progress), Canceled);
    job.settings.bounces = -1;
    REQUIRE_THROWS_AS(render_path_traced(prepared, job, nullptr), InvalidSettings);
    // An empty scene renders black, not NaN.
    Scene empty;
    empty.finalize();
    PreparedScene prepared_empty(empty);
    job.settings = path_traced(2, 2);
    RenderResult r = render_path_traced(prepared_empty, job, nullptr);
    REQUIRE(image_finite(r.image));
    REQUIRE(image_mean(r.image).x == 0.0f);
}

namespace {

// The furnace box with black, emitting (Le = 1) walls, except the floor (z = -1), which is
// `floor` and does not emit. The floor sees only walls, so its radiance towards any wo is its
// directional albedo for wo, at every bounce count.
Scene glossy_furnace(const Material& floor) {
    Scene s = furnace_box(0.0f, 1.0f);
    const uint32_t mat = s.add_material(floor);
    s.triangle_material[0] = s.triangle_material[1] = mat;  // the z = -h face
    s.finalize();
    return s;
}

// A narrow orthographic view of the floor's centre from direction wo (unit, z > 0).
Camera floor_view(const Vec3& wo) {
    Camera c;
    c.orthographic = true;
    c.position = Vec3(0.0f, 0.0f, -1.0f) + 0.5f * wo;
    c.forward = -wo;
    c.up = glm::normalize(glm::cross(glm::cross(c.forward, Vec3(0, 1, 0)), c.forward));
    c.xmag = c.ymag = 1e-3f;
    return c;
}

}  // namespace

TEST_CASE("pathtrace glossy furnace: floor = directional albedo by quadrature, 4 std errors",
          "[pathtrace][furnace][bsdf]") {
    struct Case {
        float metallic, roughness, base, cos_view;
    };
    // Rough and fairly smooth metals, a glossy dielectric (both lobes), normal and oblique views.
    for (Case c : {Case{1.0f, 0.3f, 0.9f, 1.0f}, Case{1.0f, 0.3f, 0.9f, 0.4f},
                   Case{1.0f, 0.6f, 0.7f, 0.7f}, Case{1.0f, 0.15f, 0.9f, 0.6f},
                   Case{0.0f, 0.3f, 0.5f, 0.5f}, Case{0.5f, 0.45f, 0.8f, 0.3f}}) {
        Material m;
        m.base_color = Color(c.base);
        m.metallic = c.metallic;
        m.roughness = c.roughness;
        const Scene scene = glossy_furnace(m);
        const Vec3 wo = hemisphere_direction(c.cos_view, 0.4f);
        const double expected = quadrature_albedo(Bsdf(m.base_color, c.metallic, c.roughness),
                                                  Vec3(0.0f, 0.0f, 1.0f) * wo.z +
                                                      Vec3(std::sqrt(1.0f - wo.z * wo.z), 0, 0))
                                    .x;
        for (int bounces : {0, 2}) {
            RenderResult r = render_scene(scene, floor_view(wo), 16, 16, path_traced(64, bounces));
            REQUIRE(image_finite(r.image));
            const Estimate e = pixel_estimate(r.image);
            CAPTURE(c.metallic, c.roughness, c.cos_view, bounces, expected, e.mean, e.std_error);
            REQUIRE(std::abs(e.mean - expected) < kSigmas * e.std_error);
            REQUIRE(e.std_error < 0.005 * expected);
        }
    }
}

TEST_CASE("pathtrace point light over a glossy plane: f cos I / d^2 per pixel within 0.1%",
          "[pathtrace][direct][bsdf]") {
    const float intensity = 50.0f, half = 2.0f;
    for (float roughness : {0.2f, 0.5f}) {
        Scene scene;
        Material m;
        m.base_color = Color(0.9f, 0.6f, 0.3f);
        m.metallic = 1.0f;
        m.roughness = roughness;
        const uint32_t mat = scene.add_material(m);
        scene.add_quad({-5, -5, 0}, {5, -5, 0}, {5, 5, 0}, {-5, 5, 0}, mat);
        PunctualLight light;
        light.position = Vec3(0.4f, -0.3f, 1.5f);
        light.intensity = Color(intensity);
        scene.lights.push_back(light);
        scene.finalize();
        const Bsdf bsdf(m.base_color, m.metallic, m.roughness);
        const int w = 24, h = 24;
        RenderResult r = render_scene(scene, top_down_camera(5.0f, half), w, h, path_traced(1, 0));
        double peak = 0.0;
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const Vec3 p((2.0f * (x + 0.5f) / w - 1.0f) * half,
                             (1.0f - 2.0f * (y + 0.5f) / h) * half, 0.0f);
                const Vec3 d = light.position - p;
                const double d2 = glm::dot(d, d);
                const Vec3 l = d / float(std::sqrt(d2));
                const Color f = bsdf.eval(Vec3(0, 0, 1), l);
                for (int ch = 0; ch < 3; ++ch) {
                    const double expected = f[ch] * intensity * l.z / d2;
                    CAPTURE(roughness, x, y, ch);
                    REQUIRE(r.image.at(x, y)[ch] == Approx(expected).epsilon(1e-3));
                    peak = std::max(peak, expected);
                }
            }
        }
        // The highlight is there: far brighter than a Lambertian plane of the same albedo.
        REQUIRE(peak > 3.0 * 0.9 / M_PI * intensity / (1.5 * 1.5));
    }
}
