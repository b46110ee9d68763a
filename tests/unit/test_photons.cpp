// Step I's photon route (cloud_light=photons): power balance, the furnace, determinism, and the
// path tracer as reference on a Cornell box and on a caustic. Each states its metric and threshold.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "lighting/direct.h"
#include "render/bake.h"
#include "render/photon_trace.h"
#include "support/scenes.h"
#include "util/parallel.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

RenderSettings photon_settings(int bounces, int64_t photons) {
    RenderSettings s;
    s.bounces = bounces;
    s.cloud_light = CloudLight::Photons;
    s.photon_count = photons;
    return s;
}

// The furnace cloud's expected surfel radiance: rho^1 + ... + rho^bounces (x Le).
double furnace_surfel(double rho, int bounces) {
    double sum = 0.0, term = 1.0;
    for (int k = 1; k <= bounces; ++k) sum += (term *= rho);
    return sum;
}

// Relative RMS and mean of the surfels' red radiance against `expected`.
struct CloudError {
    double mean = 0.0, rms = 0.0, worst = 0.0;
};
CloudError cloud_error(const PointCloud& cloud, double expected) {
    CloudError e;
    for (const Color& c : cloud.reflected) {
        const double d = double(c.x) / expected - 1.0;
        e.mean += double(c.x);
        e.rms += d * d;
        e.worst = std::max(e.worst, std::abs(d));
    }
    e.mean /= double(cloud.size()) * expected;
    e.rms = std::sqrt(e.rms / double(cloud.size()));
    return e;
}

}  // namespace

TEST_CASE("photons: emitted power equals the emitters' power", "[photons]") {
    Scene scene = plane_scene(0.5f, 4.0f);
    PunctualLight point;
    point.position = Vec3(0.0f, 0.0f, 2.0f);
    point.intensity = Color(1.0f, 2.0f, 3.0f);
    PunctualLight spot = point;
    spot.type = LightType::Spot;
    spot.intensity = Color(3.0f, 2.0f, 1.0f);
    spot.inner_cone = 0.2f;
    spot.outer_cone = 0.6f;
    scene.lights = {point, spot};
    Material one_face;
    one_face.emissive = Color(2.0f, 1.0f, 0.5f);
    one_face.metallic = 0.0f;
    Material two_faces = one_face;
    two_faces.double_sided = true;
    const uint32_t m1 = scene.add_material(one_face), m2 = scene.add_material(two_faces);
    scene.add_quad(Vec3(-0.25f, -0.25f, 1.0f), Vec3(-0.25f, 0.25f, 1.0f), Vec3(0.25f, 0.25f, 1.0f),
                   Vec3(0.25f, -0.25f, 1.0f), m1);                        // area 0.25, one face
    scene.add_triangle(Vec3(1, 1, 1), Vec3(2, 1, 1), Vec3(1, 2, 1), m2);  // area 0.5, two faces
    scene.finalize();
    // Independent of photon_trace.cpp: the spot's falloff integrated over cos by the midpoint
    // rule (1e6 steps, exact to ~1e-9 here).
    double spot_integral = 0.0;
    const double co = std::cos(0.6), steps = 1e6;
    for (int i = 0; i < int(steps); ++i) {
        const double c = co + (1.0 - co) * (i + 0.5) / steps;
        spot_integral += double(spot_falloff(spot, float(c))) * (1.0 - co) / steps;
    }
    const double expected = 4.0 * M_PI * luminance(point.intensity) +
                            2.0 * M_PI * spot_integral * luminance(spot.intensity) +
                            M_PI * luminance(one_face.emissive) * (0.25 + 2.0 * 0.5);
    RayTracer tracer(scene);
    for (int64_t photons : {1000, 4099, 100000}) {
        PhotonOptions options;
        options.photons = photons;
        options.max_hits = 1;  // the emission alone
        PhotonTraceStats stats;
        trace_photons(scene, tracer, options, &stats);
        CAPTURE(photons);
        REQUIRE(stats.emitters == 5);  // the quad is two triangles
        REQUIRE(stats.emitted == photons);
        // Analytic power to 1e-5 (the quadrature's float falloff), photons to float precision.
        REQUIRE(stats.emitter_power == Approx(expected).epsilon(1e-5));
        REQUIRE(stats.emitted_power == Approx(stats.emitter_power).epsilon(1e-6));
    }
}

TEST_CASE("photons: furnace cloud = sum of rho^k, error falls with photons", "[photons][furnace]") {
    // A closed box of albedo rho emitting Le = 1: every surfel reflects rho + ... + rho^B. Metric:
    // the cloud's mean within 1% (measured -0.4% to 0), its relative RMS error over surfels below
    // 1.5% (measured 0.9-1.1%); B = 100 is "until absorbed" (Russian roulette ends the paths).
    struct Case {
        double rho;
        int bounces;
        int64_t photons;
        double max_rms;
    };
    for (const Case& c :
         {Case{0.5, 2, 200000, 0.015}, Case{0.9, 5, 200000, 0.015}, Case{0.99, 5, 200000, 0.015},
          Case{0.9, 100, 100000, 0.015}, Case{0.99, 100, 20000, 0.015}}) {
        Scene scene = furnace_box(float(c.rho), 1.0f);
        PreparedScene prepared(scene);
        RenderSettings s = photon_settings(c.bounces, c.photons);
        s.surfel_count = 6000;
        auto baked = bake_point_cloud(prepared, s);
        const double expected = furnace_surfel(c.rho, c.bounces);
        const CloudError e = cloud_error(baked->cloud, expected);
        CAPTURE(c.rho, c.bounces, c.photons, expected, e.mean, e.rms, e.worst);
        REQUIRE(e.mean == Approx(1.0).epsilon(0.01));
        REQUIRE(e.rms < c.max_rms);
    }
    // The error falls as the photon count grows (rho 0.9, B = 5; measured RMS 5.2%, 2.1%, 0.8%).
    Scene scene = furnace_box(0.9f, 1.0f);
    PreparedScene prepared(scene);
    double previous = 1e30;
    for (int64_t photons : {5000, 40000, 320000}) {
        RenderSettings s = photon_settings(5, photons);
        s.surfel_count = 6000;
        const CloudError e =
            cloud_error(bake_point_cloud(prepared, s)->cloud, furnace_surfel(0.9, 5));
        CAPTURE(photons, e.rms, previous);
        REQUIRE(e.rms < 0.8 * previous);
        previous = e.rms;
    }
}

TEST_CASE("photons: bit-identical for any thread count", "[photons]") {
    const Scene scene = glossy_floor_box(0.5f, 0.3f);
    RenderSettings s = photon_settings(3, 50000);
    s.surfel_count = 8000;
    s.spp = 2;
    Image one, two;
    {
        ThreadLimit limit(1);
        one = render_scene(scene, glossy_floor_camera(), 16, 16, s).image;
    }
    {
        ThreadLimit limit(2);
        two = render_scene(scene, glossy_floor_camera(), 16, 16, s).image;
    }
    REQUIRE(image_finite(one));
    REQUIRE(one.pixels == two.pixels);
}

TEST_CASE("photons: a Cornell box at bounces 4 against the path tracer", "[photons][pathtracer]") {
    // The diffuse Cornell-like box (area light, red and green walls) at bounces 4. Metric: image
    // mean within 3% and each 4 x 4 block's mean within 8% of a 2048-spp path-traced reference
    // (measured: gather +1.3% / 4.3%, photons +1.2% / 4.4%).
    const Scene scene = glossy_floor_box(0.0f, 1.0f);
    const int w = 24, h = 24;
    RenderSettings ref;
    ref.method = RenderMethod::PathTrace;
    ref.bounces = 4;
    ref.spp = 2048;
    const Image reference = render_scene(scene, glossy_floor_camera(), w, h, ref).image;
    for (CloudLight route : {CloudLight::Gather, CloudLight::Photons}) {
        RenderSettings s = photon_settings(4, 200000);
        s.cloud_light = route;
        s.surfel_count = 20000;
        s.spp = 16;
        const Image image = render_scene(scene, glossy_floor_camera(), w, h, s).image;
        REQUIRE(image_finite(image));
        const double mean = luminance(image_mean(image)),
                     ref_mean = luminance(image_mean(reference));
        double worst = 0.0;
        for (int by = 0; by < h; by += 4)
            for (int bx = 0; bx < w; bx += 4) {
                double a = 0.0, b = 0.0;
                for (int y = by; y < by + 4; ++y)
                    for (int x = bx; x < bx + 4; ++x) {
                        a += luminance(image.pixels[size_t(y * w + x)]);
                        b += luminance(reference.pixels[size_t(y * w + x)]);
                    }
                worst = std::max(worst, std::abs(a / b - 1.0));
            }
        CAPTURE(int(route), mean, ref_mean, worst);
        REQUIRE(mean == Approx(ref_mean).epsilon(0.03));
        REQUIRE(worst < 0.08);
    }
}

TEST_CASE("photons: the caustic of a metal panel on the wall, where the path tracer puts it",
          "[photons][caustic]") {
    // A spot light aimed at a metal panel (roughness 0.3) whose reflection lights the back wall;
    // the fill light removed, so the wall is lit by the caustic alone. The photon-lit cloud's
    // back-wall surfels (bounces 2: spot -> panel -> wall) against the wall's radiance path-traced
    // at bounces 1 through an orthographic camera, per 0.25 x 0.25 cell. Metric: the lit cells'
    // (above 20% of the peak) total within 10% (measured -3.5%), and the peak within one cell.
    Scene scene = glossy_panel_scene(1.0f, 0.3f);
    scene.lights.erase(
        std::remove_if(scene.lights.begin(), scene.lights.end(),
                       [](const PunctualLight& l) { return l.type != LightType::Spot; }),
        scene.lights.end());
    REQUIRE(scene.lights.size() == 1);
    const int w = 11, h = 8;  // cells over x in [-1.375, 1.375], z in [0, 2]; x = 0 a centre
    Camera cam;
    cam.orthographic = true;
    cam.position = Vec3(0.0f, -0.5f, 1.0f);
    cam.forward = Vec3(0.0f, 1.0f, 0.0f);
    cam.up = Vec3(0.0f, 0.0f, 1.0f);
    cam.xmag = 1.375f;
    cam.ymag = 1.0f;
    RenderSettings ref;
    ref.method = RenderMethod::PathTrace;
    ref.bounces = 1;
    ref.spp = 4096;
    const Image reference = render_scene(scene, cam, w, h, ref).image;

    PreparedScene prepared(scene);
    RenderSettings s = photon_settings(2, 400000);
    s.surfel_count = 30000;
    auto baked = bake_point_cloud(prepared, s);
    const PointCloud& cloud = baked->cloud;
    std::vector<double> sum(size_t(w * h), 0.0), area(size_t(w * h), 0.0);
    for (size_t i = 0; i < cloud.size(); ++i) {
        if (!(cloud.normals[i].y < -0.9f) || !(cloud.positions[i].y > 0.99f)) continue;
        const int cx = int(std::floor((cloud.positions[i].x + 1.375f) / 0.25f));
        const int cy = int(std::floor((2.0f - cloud.positions[i].z) / 0.25f));  // row 0 at the top
        if (cx < 0 || cx >= w || cy < 0 || cy >= h) continue;
        sum[size_t(cy * w + cx)] += double(luminance(cloud.reflected[i])) * cloud.areas[i];
        area[size_t(cy * w + cx)] += cloud.areas[i];
    }
    double peak = 0.0;
    size_t peak_ref = 0, peak_photons = 0;
    double best = 0.0;
    for (size_t c = 0; c < sum.size(); ++c) {
        sum[c] = area[c] > 0.0 ? sum[c] / area[c] : 0.0;
        const double r = luminance(reference.pixels[c]);
        if (r > peak) peak = r, peak_ref = c;
        if (sum[c] > best) best = sum[c], peak_photons = c;
    }
    double lit_ref = 0.0, lit_photons = 0.0;
    for (size_t c = 0; c < sum.size(); ++c)
        if (luminance(reference.pixels[c]) > 0.2 * peak) {
            lit_ref += luminance(reference.pixels[c]);
            lit_photons += sum[c];
        }
    CAPTURE(peak_ref, peak_photons, lit_ref, lit_photons);
    REQUIRE(peak > 0.0);
    // The peak within one cell of the reference's (a lobe's peak can sit on a cell edge).
    REQUIRE(std::abs(int(peak_photons % w) - int(peak_ref % w)) <= 1);
    REQUIRE(std::abs(int(peak_photons / w) - int(peak_ref / w)) <= 1);
    REQUIRE(lit_photons == Approx(lit_ref).epsilon(0.1));
}
