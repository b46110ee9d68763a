// PBGI known answers: the microbuffer integral, the furnace, view factors through the gather,
// occlusion, and convergence. Each states its metric and threshold.
#include <catch2/catch.hpp>
#include <cmath>

#include "gather/gather.h"
#include "microbuffer/microbuffer.h"
#include "render/bake.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {}  // namespace

TEST_CASE("microbuffer: a uniform sky integrates to pi Le at every resolution", "[microbuffer]") {
    for (int res : {1, 2, 3, 4, 5, 8, 13, 16, 32, 64}) {
        Microbuffer mb(res);
        mb.fill(Color(2.0f));
        CAPTURE(res);
        REQUIRE(mb.irradiance().x == Approx(2.0 * M_PI).epsilon(0.005));
    }
}

TEST_CASE("microbuffer: an isolated small splat carries its solid angle", "[microbuffer]") {
    // Metric: sum of coverage x pixel solid angle against omega, 1e-4 relative. Splats below a
    // pixel keep fractional coverage; larger ones are checked through the furnace.
    for (int res : {1, 2, 8, 32}) {
        const MicrobufferLayout& L = MicrobufferLayout::get(res);
        const Vec3 dir = glm::normalize(Vec3(0.3f, -0.2f, 0.9f));
        for (float fraction : {0.01f, 0.2f}) {
            const float omega = fraction * L.solid_angle[size_t(L.pixel_of(dir))];
            Microbuffer mb(res);
            mb.splat_solid_angle(dir, omega, Color(1.0f), SplatDepth{dir, -dir, 1.0f, 0.0f, true});
            double total = 0.0;
            for (int px = 0; px < L.pixel_count; ++px)
                total += double(mb.coverage(px)) * L.solid_angle[size_t(px)];
            CAPTURE(res, fraction);
            REQUIRE(total == Approx(omega).epsilon(1e-4));
        }
    }
}

TEST_CASE("furnace: image = sum of rho^k, k = 0..B+1, within 2%", "[pbgi][furnace]") {
    for (AreaLightMode mode : {AreaLightMode::Sampled, AreaLightMode::Surfels}) {
        for (double rho : {0.5, 0.9, 0.99}) {
            Scene scene = furnace_box(float(rho), 1.0f);
            for (int bounces : {0, 1, 2, 5}) {
                RenderSettings s;
                s.bounces = bounces;
                s.surfel_count = 6000;
                s.area_lights = mode;
                RenderResult r = render_scene(scene, inside_box_camera(), 12, 12, s);
                REQUIRE(image_finite(r.image));
                double expected = furnace_expected(rho, bounces);
                CAPTURE(int(mode), rho, bounces, expected);
                // The image within 2%; any single pixel within 2.5%: receivers within a surfel of
                // a crease lose up to 2.3% at 5 bounces of albedo 0.9-0.99 (measured).
                REQUIRE(image_mean(r.image).x == Approx(expected).epsilon(0.02));
                for (const Color& c : r.image.pixels)
                    REQUIRE(c.x == Approx(expected).epsilon(0.025));
            }
        }
    }
}

TEST_CASE("view factors through the gather: receiver = rho Le F within 3%", "[pbgi][viewfactor]") {
    const float rho = 0.8f, le = 4.0f, s = 1.0f;
    for (float d : {0.1f, 0.3f, 1.0f, 3.0f}) {
        Scene scene = parallel_squares(s, d, rho, le);
        PreparedScene prepared(scene);
        for (AreaLightMode mode : {AreaLightMode::Sampled, AreaLightMode::Surfels}) {
            RenderSettings settings;
            settings.area_lights = mode;
            settings.surfel_count = 20000;
            auto baked = bake_point_cloud(prepared, settings);
            // Receiver centre: direct (sampled) or gathered (surfels) light from the emitter.
            Color e(0.0f);
            if (mode == AreaLightMode::Sampled) {
                e = prepared.lights().irradiance(Vec3(0.0f), Vec3(0, 0, 1), DirectOptions{}, 1);
            } else {
                Gatherer g(baked->octree, baked->cloud, gather_options(settings));
                e = g.irradiance(Vec3(0.0f), Vec3(0, 0, 1));
            }
            double expected = rho * le * view_factor_point_square(s, d);
            CAPTURE(d, int(mode));
            REQUIRE(rho / kPi * e.x == Approx(expected).epsilon(0.03));
        }
    }
}

TEST_CASE("occlusion: a plate between emitter and receiver leaves it dark", "[pbgi][occlusion]") {
    const float s = 1.0f, d = 0.5f;
    Scene open_scene = parallel_squares(s, d, 0.8f, 4.0f, false);
    Scene blocked = parallel_squares(s, d, 0.8f, 4.0f, true);
    RenderSettings settings;
    settings.area_lights = AreaLightMode::Surfels;
    settings.surfel_count = 20000;
    PreparedScene po(open_scene), pb(blocked);
    auto bo = bake_point_cloud(po, settings);
    auto bb = bake_point_cloud(pb, settings);
    Gatherer go(bo->octree, bo->cloud, gather_options(settings));
    Gatherer gb(bb->octree, bb->cloud, gather_options(settings));
    for (Vec3 p : {Vec3(0.0f), Vec3(0.3f, -0.2f, 0.0f), Vec3(0.45f, 0.45f, 0.0f)}) {
        float lit = go.irradiance(p, Vec3(0, 0, 1)).x;
        float dark = gb.irradiance(p, Vec3(0, 0, 1)).x;
        CAPTURE(p.x, p.y, lit, dark);
        REQUIRE(lit > 1.0f);
        // The plate's underside is unlit (its top's light reaches it only through a bounce the
        // plate's own surfels carry), so anything above 1% of the open value is a leak.
        REQUIRE(dark < 0.01f * lit);
    }
}

TEST_CASE("convergence: error falls as surfels and the cut refine; never NaN",
          "[pbgi][convergence]") {
    Scene scene = furnace_box(0.6f, 0.0f);
    // An interior lit by a point light: indirect varies across the walls.
    PunctualLight light;
    light.position = Vec3(0.3f, 0.5f, 0.2f);
    light.intensity = Color(2.0f);
    scene.lights.push_back(light);
    const Camera cam = inside_box_camera();
    auto render_with = [&](int64_t surfels, double msa) {
        RenderSettings s;
        s.surfel_count = surfels;
        s.max_solid_angle = msa;
        s.bounces = 1;
        RenderResult r = render_scene(scene, cam, 16, 16, s);
        REQUIRE(image_finite(r.image));
        return r.image;
    };
    Image reference = render_with(60000, 0.003);
    auto rmse = [&](const Image& img) {
        double sum = 0.0;
        for (size_t i = 0; i < img.pixels.size(); ++i) {
            Color d = img.pixels[i] - reference.pixels[i];
            sum += glm::dot(d, d) / 3.0;
        }
        return std::sqrt(sum / double(img.pixels.size()));
    };
    double coarse = rmse(render_with(1000, 0.3));
    double medium = rmse(render_with(6000, 0.06));
    double fine = rmse(render_with(25000, 0.015));
    CAPTURE(coarse, medium, fine);
    REQUIRE(medium < coarse);
    REQUIRE(fine < medium);
}

TEST_CASE("batched gather: each receiver's irradiance equals its single gather exactly",
          "[pbgi][gather]") {
    // Metric: bit-identical colours and summed stats (the batch is the backend's entry point;
    // it may share work between receivers, never change an answer).
    Scene scene = furnace_box(0.6f, 0.0f);
    PunctualLight light;
    light.position = Vec3(0.3f, 0.5f, 0.2f);
    light.intensity = Color(2.0f);
    scene.lights.push_back(light);
    PreparedScene prepared(scene);
    RenderSettings settings;
    settings.surfel_count = 4000;
    auto baked = bake_point_cloud(prepared, settings);
    std::vector<GatherReceiver> receivers;
    for (size_t i = 0; i < baked->cloud.size(); i += 37)
        receivers.push_back({baked->cloud.positions[i], baked->cloud.normals[i]});
    REQUIRE(receivers.size() > 50);
    Gatherer g(baked->octree, baked->cloud, gather_options(settings));
    std::vector<Color> batch(receivers.size());
    GatherStats batch_stats, single_stats;
    g.irradiance(receivers.data(), receivers.size(), batch.data(), &batch_stats);
    bool lit = false;
    for (size_t k = 0; k < receivers.size(); ++k) {
        const Color e = g.irradiance(receivers[k].position, receivers[k].normal, &single_stats);
        CAPTURE(k);
        REQUIRE(batch[k].x == e.x);
        REQUIRE(batch[k].y == e.y);
        REQUIRE(batch[k].z == e.z);
        lit |= e.x > 0.0f;
    }
    REQUIRE(lit);
    REQUIRE(batch_stats.gathers == int64_t(receivers.size()));
    REQUIRE(batch_stats.nodes_visited == single_stats.nodes_visited);
}
