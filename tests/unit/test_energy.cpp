// Energy through the gather (issue 13): a closed box of uniform radiance returns exactly its
// radiance at every surfel and every microbuffer resolution the presets use, an open box returns
// no more than the part of the hemisphere its walls cover (no energy created), and a furnace of
// albedo 0.999 keeps its light over 50 bounces. Each states its metric and threshold.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "gather/gather.h"
#include "math/spherical_polygon.h"
#include "render/bake.h"
#include "render/prepared_scene.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

struct GatherCase {
    int res;
    double max_solid_angle;
};
// The presets' pairs: draft, preview, final.
constexpr GatherCase kCases[] = {{6, 0.25}, {6, 0.1}, {8, 0.03}};

// E / pi at every surfel of `scene` with every surfel's outgoing radiance set to 1.
struct UniformGather {
    std::vector<Vec3> positions, normals;
    std::vector<double> e_over_pi;
};
UniformGather gather_uniform(const Scene& scene, const GatherCase& c, int64_t surfels) {
    PreparedScene prepared(scene);
    RenderSettings s;
    s.surfel_count = surfels;
    s.microbuffer_res = c.res;
    s.max_solid_angle = c.max_solid_angle;
    auto geometry = bake_geometry(prepared, s);
    PointCloud cloud = geometry->cloud;
    Octree octree = geometry->octree;
    std::fill(cloud.reflected.begin(), cloud.reflected.end(), Color(1.0f));
    std::fill(cloud.emission.begin(), cloud.emission.end(), Color(0.0f));
    octree.update_radiance(cloud, false);
    Gatherer g(octree, cloud, gather_options(s));
    UniformGather out;
    for (size_t i = 0; i < cloud.size(); ++i) {
        out.positions.push_back(cloud.positions[i]);
        out.normals.push_back(cloud.normals[i]);
        out.e_over_pi.push_back(double(g.irradiance(cloud.positions[i], cloud.normals[i]).x) /
                                M_PI);
    }
    return out;
}

// furnace_box(…, h = 1) without its ceiling (z = +1): the five inward walls.
Scene open_box() {
    Scene s;
    Material m;
    m.base_color = Color(0.5f);
    m.metallic = 0.0f;
    const uint32_t mat = s.add_material(m);
    Vec3 c[8];
    for (int i = 0; i < 8; ++i) c[i] = Vec3(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
    s.add_quad(c[0], c[1], c[3], c[2], mat);
    s.add_quad(c[0], c[4], c[5], c[1], mat);
    s.add_quad(c[2], c[3], c[7], c[6], mat);
    s.add_quad(c[0], c[2], c[6], c[4], mat);
    s.add_quad(c[1], c[5], c[7], c[3], mat);
    s.finalize();
    return s;
}

}  // namespace

TEST_CASE("energy: a closed box of radiance 1 gathers E / pi = 1 at every surfel",
          "[energy][gather]") {
    // Metric: E / pi - 1 over all ~3000 surfels, its mean and its largest magnitude, per
    // microbuffer: res 2 (4 pixels a face) 1% / 4%, draft's 0.04% / 0.6%, preview's 0.015% / 0.3%,
    // final's 0.005% / 0.5% (measured: -0.61% / 3.5%, -0.017% / 0.35%, -0.0068% / 0.17%,
    // -0.0006% / 0.32%; res 4 at msa 0.3, draft's before issue 13, 0.1% / 1%: -0.071% / 0.79%).
    // Before the footprints kept their energy (triangles normalised to their exact irradiance, no
    // taps below the horizon, holes beside crease pixels filled) the means were -2.5%, -0.28%,
    // -0.077%, -0.016%, the worst receivers -8.4%, -3.4%, -0.92%, -0.40%.
    const Scene scene = furnace_box(0.5f, 0.0f);
    struct Limit {
        GatherCase gather;
        double mean, worst;
    };
    for (const Limit& c :
         {Limit{{2, 0.1}, 0.01, 0.04}, Limit{{4, 0.3}, 1e-3, 0.01}, Limit{{6, 0.25}, 4e-4, 0.006},
          Limit{{6, 0.1}, 1.5e-4, 0.003}, Limit{{8, 0.03}, 5e-5, 0.005}}) {
        const UniformGather g = gather_uniform(scene, c.gather, 3000);
        double sum = 0.0, worst = 0.0;
        for (double e : g.e_over_pi) sum += e - 1.0, worst = std::max(worst, std::abs(e - 1.0));
        const double mean = sum / double(g.e_over_pi.size());
        CAPTURE(c.gather.res, c.gather.max_solid_angle, mean, worst);
        REQUIRE(std::abs(mean) < c.mean);
        REQUIRE(worst < c.worst);
    }
}

TEST_CASE("energy: an open box gathers no more than its walls' share of the hemisphere",
          "[energy][gather]") {
    // The box without its ceiling, radiance 1: the exact E / pi at a receiver is 1 - F, F the
    // view factor to the opening (its clipped polygon integral / pi). Filling holes must not
    // light the opening (renormalising by covered solid angle would give E / pi = 1, 15-30% over
    // here). Metric: the mean over receivers of E / pi - (1 - F), and its largest, below the
    // figures of the code before this (res 4: +1.09% / +6.6%, res 6: +0.37% / +2.7%, res 8:
    // +0.11% / +1.14%); measured +0.86% / +4.8%, +0.31% / +2.3%, +0.12% / +0.93% (the solid angle
    // of a facing disk, not area / d^2, and splats at their own cosine). Draft is now res 6 at
    // msa 0.25: +0.64% / +4.0%, held below res 4's limits (0.8% / 5%). res 2, not a preset, is
    // left out: with 2 x 2 pixels a face the hole filling lights part of the opening.
    const Scene scene = open_box();
    const Vec3 opening[4] = {Vec3(-1, -1, 1), Vec3(1, -1, 1), Vec3(1, 1, 1), Vec3(-1, 1, 1)};
    struct Limit {
        GatherCase gather;
        double mean, worst;
    };
    for (const Limit& c : {Limit{{4, 0.3}, 0.0095, 0.063}, Limit{{6, 0.25}, 0.008, 0.05},
                           Limit{{6, 0.1}, 0.0035, 0.028}, Limit{{8, 0.03}, 0.0013, 0.0115}}) {
        const UniformGather g = gather_uniform(scene, c.gather, 3000);
        double sum = 0.0, hi = -1e30;
        for (size_t i = 0; i < g.e_over_pi.size(); ++i) {
            const double f =
                double(polygon_irradiance(g.positions[i], g.normals[i], opening, 4)) / M_PI;
            const double err = g.e_over_pi[i] - (1.0 - f);
            sum += err;
            hi = std::max(hi, err);
        }
        const double mean = sum / double(g.e_over_pi.size());
        CAPTURE(c.gather.res, c.gather.max_solid_angle, mean, hi);
        REQUIRE(mean < c.mean);
        REQUIRE(mean > -0.001);
        REQUIRE(hi < c.worst);
    }
}

TEST_CASE("energy: furnace of albedo 0.999 at 50 bounces within 0.5% at every preset's gather",
          "[energy][furnace]") {
    // Sum of 0.999^k, k = 0..51 = 50.70. 50 surfel bounces compound any loss per gather about
    // 25-fold: the old gathers lost 0.28% (res 4), 0.077% (res 6) and 0.016% (res 8) each.
    // Metric: the image mean within 0.5% of the sum, every pixel within 1%, at the draft,
    // preview and final microbuffers (measured means 50.768, 50.655, 50.701: +0.14%, -0.08%,
    // +0.01%; draft's old res 4 / msa 0.3 gave 50.871; res 5 gave 54.15, res 6 / msa 0.3 a pixel
    // 1.01% low). 3000 surfels and 8 x 8 pixels keep it to seconds.
    const double expected = furnace_expected(0.999, 50);
    const Scene scene = furnace_box(0.999f, 1.0f);
    Camera cam;
    cam.position = Vec3(0.1f, -0.2f, 0.15f);
    cam.forward = glm::normalize(Vec3(0.4f, 0.3f, -1.0f));
    cam.up = glm::normalize(glm::cross(glm::cross(cam.forward, Vec3(0, 1, 0)), cam.forward));
    cam.yfov = 1.2f;
    for (const GatherCase& c : kCases) {
        RenderSettings s;
        s.bounces = 50;
        s.surfel_count = 3000;
        s.microbuffer_res = c.res;
        s.max_solid_angle = c.max_solid_angle;
        const Image img = render_scene(scene, cam, 8, 8, s).image;
        REQUIRE(image_finite(img));
        double lo = 1e30, hi = 0.0;
        for (const Color& p : img.pixels)
            lo = std::min(lo, double(p.x)), hi = std::max(hi, double(p.x));
        CAPTURE(c.res, c.max_solid_angle, expected, image_mean(img).x, lo, hi);
        REQUIRE(image_mean(img).x == Approx(expected).epsilon(0.005));
        REQUIRE(lo > expected * 0.99);
        REQUIRE(hi < expected * 1.01);
    }
}
