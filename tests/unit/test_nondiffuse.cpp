// NDPBGI through the pipeline: glossy surfels' lobes reach receivers through the gather, against
// an independent numerical integral over the glossy surface with the BRDF itself; black surfels
// send nothing; the sparse glossy table survives reordering; diffuse scenes pay nothing.
#include <catch2/catch.hpp>
#include <cmath>

#include "gather/gather.h"
#include "image/metrics.h"
#include "material/bsdf.h"
#include "pointcloud/glossy_radiance.h"
#include "render/bake.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// A square metal panel (side 1, z = 0, facing +z, base 0.9, roughness `rough`) lit by a point
// light of intensity 4 W/sr at (-1, 0, 1).
constexpr float kLightX = -1.0f, kLightZ = 1.0f, kIntensity = 4.0f;
Scene metal_panel(float rough) {
    Scene s;
    Material m;
    m.base_color = Color(0.9f, 0.8f, 0.6f);
    m.metallic = 1.0f;
    m.roughness = rough;
    const uint32_t mat = s.add_material(m);
    s.add_quad({-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0.5f, 0.5f, 0}, {-0.5f, 0.5f, 0}, mat);
    PunctualLight l;
    l.type = LightType::Point;
    l.position = Vec3(kLightX, 0.0f, kLightZ);
    l.intensity = Color(kIntensity);
    s.lights.push_back(l);
    s.finalize();
    return s;
}

// Irradiance at p (normal n) of the light the panel reflects, by a g x g midpoint rule over the
// panel with the BRDF (material/bsdf.h) evaluated exactly: E = int L_o cos_p cos_x / r^2 dA.
Color reference_irradiance(float rough, const Vec3& p, const Vec3& n, int g = 600) {
    const Bsdf bsdf(Color(0.9f, 0.8f, 0.6f), 1.0f, rough);
    glm::dvec3 sum(0.0);
    const double da = 1.0 / (double(g) * g);
    for (int i = 0; i < g; ++i) {
        for (int j = 0; j < g; ++j) {
            const Vec3 x(-0.5f + (float(i) + 0.5f) / float(g), -0.5f + (float(j) + 0.5f) / float(g),
                         0.0f);
            const Vec3 dl = Vec3(kLightX, 0.0f, kLightZ) - x;
            const float dl2 = glm::dot(dl, dl);
            const Vec3 wi = dl / std::sqrt(dl2);
            const Vec3 dp = p - x;
            const float r2 = glm::dot(dp, dp);
            const Vec3 wo = dp / std::sqrt(r2);
            const float cos_x = wo.z, cos_p = -glm::dot(n, wo);
            if (cos_x <= 0.0f || cos_p <= 0.0f) continue;
            // Local frame of the panel is the world frame (normal +z).
            const Color lo = bsdf.eval(wo, wi) * (kIntensity / dl2) * wi.z;
            sum += glm::dvec3(lo) * double(cos_p * cos_x / r2) * da;
        }
    }
    return Color(sum);
}

Color gathered(const BakedCloud& baked, const RenderSettings& s, const Vec3& p, const Vec3& n) {
    Gatherer g(baked.octree, baked.cloud, gather_options(s));
    return g.irradiance(p, n);
}

}  // namespace

TEST_CASE("nondiffuse: glossy-to-diffuse light through the gather matches the BRDF integral",
          "[vmf][nondiffuse]") {
    // Receivers around the panel's mirror direction of the light, at distance ~1.4 to 2: the
    // gathered irradiance of the panel's reflected light against the numerical integral above.
    // Metric: relative error of the irradiance (luminance); thresholds from measured values
    // (worst given in the CAPTURE) with margin; black surfels must give exactly 0.
    double sum_rel = 0.0;
    int count = 0;
    for (float rough : {0.3f, 0.5f, 0.8f}) {
        const PreparedScene prepared(metal_panel(rough));
        RenderSettings s;
        s.surfel_count = 20000;
        s.microbuffer_res = 16;
        auto vmf = bake_point_cloud(prepared, s);
        RenderSettings sb = s;
        sb.nondiffuse = NonDiffuseMode::Black;
        auto black = bake_point_cloud(prepared, sb);
        REQUIRE(vmf->stats.counts.at("nondiffuse") == 2.0);
        REQUIRE(black->stats.counts.at("nondiffuse") == 1.0);
        REQUIRE(vmf->stats.counts.at("glossy_surfels") == double(vmf->cloud.size()));
        REQUIRE(vmf->cloud.glossy.size() == vmf->cloud.size());
        REQUIRE(black->cloud.glossy.empty());
        for (const Vec3& p : {Vec3(1.0f, 0.0f, 1.0f), Vec3(1.2f, 0.4f, 1.3f),
                              Vec3(0.6f, -0.3f, 1.5f), Vec3(1.5f, 0.0f, 0.6f)}) {
            const Vec3 n = glm::normalize(-p);
            const Color ref = reference_irradiance(rough, p, n);
            const Color got = gathered(*vmf, s, p, n);
            const Color none = gathered(*black, sb, p, n);
            glm::dvec3 hra(0.0);
            const PointCloud& c = vmf->cloud;
            for (size_t g = 0; g < c.glossy.size(); ++g) {
                const uint32_t i = c.glossy[g];
                const Vec3 d = p - c.positions[i];
                const float r2 = glm::dot(d, d);
                const Vec3 wo = d / std::sqrt(r2);
                hra += glm::dvec3(c.lobe_radiance(g, wo)) *
                       double(c.areas[i] * wo.z * -glm::dot(n, wo) / r2);
            }

            const double rel = std::abs(luminance(got) / luminance(ref) - 1.0);
            const double rel_hra = std::abs(luminance(Color(hra)) / luminance(ref) - 1.0);
            CAPTURE(rough, p.x, p.y, p.z, luminance(ref), luminance(got), rel, rel_hra);
            REQUIRE(all_finite(got));
            // The HRA alone (exact surfel sum of the lobes, no gather): within 35% (measured
            // worst 33%, rough 0.5 seen at 22 degrees elevation: one vMF lobe per light lacks
            // GGX's Smith fall-off at grazing angles). Through the gather: within 50% per
            // receiver (worst 47%), 20% on average (13%); black gives 100% error.
            REQUIRE(rel_hra < 0.35);
            REQUIRE(rel < 0.5);
            sum_rel += rel;
            ++count;
            REQUIRE(luminance(ref) > 0.0f);
            REQUIRE(none == Color(0.0f));
            // Colour follows the metal's Fresnel tint.
            REQUIRE(got.x > got.z);
        }
    }
    REQUIRE(sum_rel / count < 0.2);
}

TEST_CASE("nondiffuse: the glossy table follows its surfels through reordering", "[vmf]") {
    PointCloud c;
    c.resize(6);
    for (uint32_t i = 0; i < 6; ++i) c.positions[i] = Vec3(float(i));
    c.glossy = {1, 4};
    c.lobe_offset = {0, 2, 3};
    c.lobes = {VmfLobe{Color(1.0f), Vec3(0, 0, 1), 1.0f}, VmfLobe{Color(2.0f), Vec3(0, 0, 1), 2.0f},
               VmfLobe{Color(4.0f), Vec3(0, 1, 0), 4.0f}};
    c.reorder({5, 4, 3, 2, 1, 0});
    // Old surfel 4 is now 1, old 1 is now 4; each keeps its own lobes.
    REQUIRE(c.glossy == std::vector<uint32_t>{1, 4});
    REQUIRE(c.positions[1] == Vec3(4.0f));
    REQUIRE(c.lobe_offset == std::vector<uint32_t>{0, 1, 3});
    REQUIRE(c.lobes[0].sharpness == 4.0f);
    REQUIRE(c.lobes[1].sharpness == 1.0f);
    REQUIRE(c.lobes[2].sharpness == 2.0f);
    REQUIRE(c.first_glossy_at(2) == 1);
    REQUIRE(c.first_glossy_at(5) == 2);
}

TEST_CASE("nondiffuse: octree lobe sets conserve the glossy power", "[vmf]") {
    // Metric: at every node with lobes, the sum of its lobes' amplitudes equals the area-weighted
    // sum of its surfels' lobe amplitudes, 1e-4 relative (merging conserves energy exactly; the
    // tolerance is float summation order).
    const PreparedScene prepared(metal_panel(0.4f));
    RenderSettings s;
    s.surfel_count = 4000;
    auto baked = bake_point_cloud(prepared, s);
    const Octree& t = baked->octree;
    const PointCloud& c = baked->cloud;
    REQUIRE(t.node_lobes.size() == t.nodes.size());
    int64_t checked = 0;
    for (size_t k = 0; k < t.nodes.size(); ++k) {
        const int32_t set = t.node_lobes[k];
        REQUIRE(set >= 0);  // every surfel of the panel is glossy
        const LobeSet& ls = t.lobe_sets[size_t(set)];
        REQUIRE(int(ls.count) <= s.vmf_lobes);
        glm::dvec3 want(0.0), have(0.0);
        for (size_t g = c.first_glossy_at(t.nodes[k].begin);
             g < c.glossy.size() && c.glossy[g] < t.nodes[k].end; ++g)
            for (uint32_t j = c.lobe_offset[g]; j < c.lobe_offset[g + 1]; ++j)
                want += glm::dvec3(c.lobes[j].amplitude) * double(c.areas[c.glossy[g]]);
        for (uint32_t j = ls.first; j < ls.first + ls.count; ++j)
            have += glm::dvec3(t.cluster_lobes[j].amplitude);
        for (int ch = 0; ch < 3; ++ch) REQUIRE(have[ch] == Approx(want[ch]).epsilon(1e-4));
        // SH band 0 carries the same power.
        REQUIRE(t.lobe_sh[size_t(set)][1][0] * std::sqrt(4.0 * M_PI) ==
                Approx(want.y).epsilon(1e-3));
        ++checked;
    }
    REQUIRE(checked > 100);
    REQUIRE(t.stats().lobe_nodes + t.stats().lobe_sh_fallbacks == checked);
}

TEST_CASE("nondiffuse: a diffuse scene pays nothing and ignores the setting", "[vmf]") {
    // Every material diffuse: nondiffuse is off, no glossy table or node lobes exist, and
    // nondiffuse=black and =vmf give bit-identical images and clouds of the same size.
    const Scene scene = furnace_box(0.7f, 1.0f);
    Image first;
    size_t bytes = 0;
    for (NonDiffuseMode mode : {NonDiffuseMode::Vmf, NonDiffuseMode::Black}) {
        RenderSettings s;
        s.surfel_count = 3000;
        s.bounces = 2;
        s.nondiffuse = mode;
        const PreparedScene prepared(scene);
        auto baked = bake_point_cloud(prepared, s);
        REQUIRE(baked->stats.counts.at("nondiffuse") == 0.0);
        REQUIRE(baked->stats.counts.at("glossy_surfels") == 0.0);
        REQUIRE(baked->cloud.glossy.empty());
        REQUIRE(baked->cloud.lobe_offset.empty());
        REQUIRE(baked->octree.node_lobes.empty());
        REQUIRE(baked->cloud.bytes() == baked->cloud.size() * PointCloud::kBytesPerSurfel);
        RenderResult r = render_scene(scene, inside_box_camera(), 16, 16, s);
        if (mode == NonDiffuseMode::Vmf) {
            first = r.image;
            bytes = baked->bytes();
        } else {
            REQUIRE(r.image.pixels == first.pixels);
            REQUIRE(baked->bytes() == bytes);
        }
    }
}

namespace {

// relMSE (compare_images) of PBGI with `mode` against `reference`, on a view of diffuse surfaces
// only (the camera-side glossy shading is not what this measures).
double pbgi_error(const Scene& scene, const Camera& cam, int res, NonDiffuseMode mode,
                  const Image& reference, RenderStats* stats = nullptr) {
    RenderSettings s;
    s.nondiffuse = mode;
    s.spp = 4;
    s.surfel_count = 30000;
    s.microbuffer_res = 12;
    RenderResult r = render_scene(scene, cam, res, res, s);
    REQUIRE(image_finite(r.image));
    if (stats) *stats = r.stats;
    return compare_images(r.image, reference).rel_mse;
}

Image path_traced(const Scene& scene, const Camera& cam, int res, int spp) {
    RenderSettings s;
    s.method = RenderMethod::PathTrace;
    s.spp = spp;
    return render_scene(scene, cam, res, res, s).image;
}

}  // namespace

TEST_CASE("nondiffuse: vmf lowers the error against the path tracer on the glossy scenes",
          "[vmf][nondiffuse][pathtracer]") {
    // Views of the diffuse walls only, lit (besides directly) by the glossy surface's reflection:
    // the panel's spot reflection on the back wall; the rough metal floor's reflection of the
    // area light on the back wall. Metric: relMSE against a 4096-spp path-traced reference
    // (24 x 24; at 8192 spp the vmf errors move by < 1e-4 on the box). Measured: panel black
    // 5.2e-2, vmf 2.6e-3 (ratio 0.05); box black 7.3e-3, vmf 1.8e-4 (ratio 0.02). Thresholds: vmf
    // at least 5x below black, and below an absolute bound per scene.
    const int res = 24;
    struct Case {
        const char* name;
        Scene scene;
        Camera cam;
        double max_vmf;
    };
    Camera wall;
    wall.position = Vec3(0.0f, -1.5f, 1.3f);  // the view ends just below the wall's top
    wall.forward = Vec3(0.0f, 1.0f, 0.0f);
    wall.up = Vec3(0.0f, 0.0f, 1.0f);
    wall.yfov = 0.5f;
    // Inside the box, low, tilted up at the back wall: neither the floor nor the lamp in view.
    Camera box = glossy_floor_camera();
    box.position = Vec3(0.0f, -0.9f, 0.5f);
    box.forward = glm::normalize(Vec3(0.0f, std::cos(0.32f), std::sin(0.32f)));
    box.yfov = 0.6f;
    box.up = glm::normalize(glm::cross(glm::cross(box.forward, Vec3(0, 0, 1)), box.forward));
    std::vector<Case> cases;
    cases.push_back({"glossy panel", glossy_panel_scene(1.0f, 0.3f), wall, 6e-3});
    cases.push_back({"glossy floor box", glossy_floor_box(1.0f, 0.3f), box, 5e-4});
    for (const Case& c : cases) {
        const Image ref = path_traced(c.scene, c.cam, res, 4096);
        const double e_black = pbgi_error(c.scene, c.cam, res, NonDiffuseMode::Black, ref);
        RenderStats st;
        const double e_vmf = pbgi_error(c.scene, c.cam, res, NonDiffuseMode::Vmf, ref, &st);
        CAPTURE(c.name, e_black, e_vmf, e_vmf / e_black);
        REQUIRE(st.counts.at("nondiffuse") == 2.0);
        REQUIRE(e_vmf < 0.2 * e_black);
        REQUIRE(e_vmf < c.max_vmf);
    }
}

TEST_CASE("nondiffuse: bounces refit glossy lobes to the gathered light", "[vmf][nondiffuse]") {
    // With bounces = 2 each glossy surfel's lobes also reflect what its own gather sees (the
    // lit walls around the panel), so the panel's total lobe energy grows; it stays finite, at
    // most vmf_lobes lobes per surfel, and the cloud's direct lobes are kept (energy only added).
    const PreparedScene prepared(glossy_panel_scene(1.0f, 0.3f));
    double energy[2] = {0, 0};
    for (int bounces : {1, 2}) {
        RenderSettings s;
        s.surfel_count = 8000;
        s.bounces = bounces;
        auto baked = bake_point_cloud(prepared, s);
        const PointCloud& c = baked->cloud;
        REQUIRE(!c.glossy.empty());
        for (size_t g = 0; g < c.glossy.size(); ++g) {
            REQUIRE(c.lobe_offset[g + 1] - c.lobe_offset[g] <= uint32_t(s.vmf_lobes));
            for (uint32_t j = c.lobe_offset[g]; j < c.lobe_offset[g + 1]; ++j) {
                REQUIRE(all_finite(c.lobes[j].amplitude));
                REQUIRE(std::isfinite(c.lobes[j].sharpness));
                energy[bounces - 1] +=
                    double(c.areas[c.glossy[g]]) * luminance(c.lobes[j].amplitude);
            }
        }
    }
    CAPTURE(energy[0], energy[1]);
    REQUIRE(energy[1] > 1.02 * energy[0]);
}

TEST_CASE("nondiffuse: a sharp lobe over a tiled panel of surfels sends its integral",
          "[vmf][nondiffuse]") {
    // A 1 x 1 panel (z = 0, normal +z) tiled by n x n square surfels, every one with the same
    // sharp lobe whose mean points from x0 on the panel to the receiver p: the highlight at x0.
    // The receiver's irradiance, sum over surfels of L(w_i) cos_i cos_p / r_i^2 h^2 (what the
    // gather splats), against the continuous integral over the panel on a 1600^2 grid around
    // x0. Metric: relative error, worst over highlights on a surfel centre, a quarter and half a
    // surfel off it, at 24 and 40 surfels per side. Threshold 2% for PointCloud::lobe_radiance
    // over the footprint (vmf_disk_spread; measured 0.5%); the centres alone were 355% off.
    const Vec3 p(0.3f, 0.1f, 1.0f);
    for (float kappa : {2.0e4f, 5.0e3f}) {
        double worst = 0.0, worst_centre = 0.0;
        for (int n : {40, 24}) {
            const float h = 1.0f / float(n);
            PointCloud cloud;
            cloud.glossy = {0};
            cloud.lobe_offset = {0, 1};
            cloud.lobes.resize(1);
            for (float ox : {0.0f, 0.25f, 0.5f}) {
                for (float oy : {0.0f, 0.5f}) {
                    const Vec3 x0(-0.5f + h * (10.5f + ox), -0.5f + h * (12.5f + oy), 0.0f);
                    VmfLobe& lobe = cloud.lobes[0];
                    lobe.amplitude = Color(1.0f);
                    lobe.mean = glm::normalize(p - x0);
                    lobe.sharpness = kappa;
                    const int m = 1600;
                    const double win = 0.12, dx = 2.0 * win / m;
                    double ref = 0.0;
                    for (int i = 0; i < m; ++i)
                        for (int j = 0; j < m; ++j) {
                            const Vec3 x(float(x0.x - win + (i + 0.5) * dx),
                                         float(x0.y - win + (j + 0.5) * dx), 0.0f);
                            const Vec3 d = p - x;
                            const float r2 = glm::dot(d, d);
                            const Vec3 w = d / std::sqrt(r2);
                            ref += double(vmf_eval(lobe, w).x * w.z * w.z / r2) * dx * dx;
                        }
                    double spread = 0.0, centre = 0.0;
                    for (int i = 0; i < n; ++i)
                        for (int j = 0; j < n; ++j) {
                            const Vec3 c(-0.5f + h * (float(i) + 0.5f),
                                         -0.5f + h * (float(j) + 0.5f), 0.0f);
                            const Vec3 d = p - c;
                            const float r2 = glm::dot(d, d);
                            const Vec3 w = d / std::sqrt(r2);
                            const double g = double(w.z * w.z / r2 * h * h);
                            spread +=
                                cloud.lobe_radiance(0, w, vmf_disk_spread(h * h, r2, w.z)).x * g;
                            centre += cloud.lobe_radiance(0, w).x * g;
                        }
                    CAPTURE(kappa, n, ox, oy, ref, spread, centre);
                    REQUIRE(ref > 0.5);  // the highlight lies inside the window
                    worst = std::max(worst, std::abs(spread / ref - 1.0));
                    worst_centre = std::max(worst_centre, std::abs(centre / ref - 1.0));
                }
            }
        }
        CAPTURE(kappa, worst, worst_centre);
        REQUIRE(worst < 0.02);
        if (kappa > 1.0e4f) REQUIRE(worst_centre > 0.5);  // what the footprint fixes
    }
}

TEST_CASE("nondiffuse: a glossy dielectric surfel's diffuse direct light carries the Fresnel terms",
          "[vmf][nondiffuse]") {
    // The dielectric floor (roughness 0.3) of glossy_floor_box under its lamp, bounces 1, so a
    // surfel's reflected radiance is its direct light. Reference, independent of area_light: on
    // 100 floor surfels, 24 x 24 uniform points per emitter triangle with shadow rays of
    // c_diff (1 - f0) / pi x (1 - (1 - n.l)^5) x 20/21 x L cos_r cos_e / d^2. Metric: relative
    // difference of the sums, 2%. Measured -0.0%; the old c_diff (1 - f0) / pi x E read +5.0%.
    const Scene scene = glossy_floor_box(0.0f, 0.3f);
    PreparedScene prepared(scene);
    RenderSettings s;
    s.surfel_count = 4000;
    s.direct_samples = 16;
    s.bounces = 1;
    auto baked = bake_point_cloud(prepared, s, nullptr);
    const PointCloud& cloud = baked->cloud;
    REQUIRE(cloud.glossy.size() > 200);
    double sum = 0.0, ref = 0.0;
    const size_t stride = cloud.glossy.size() / 100;
    for (size_t g = 0; g < cloud.glossy.size(); g += stride) {
        const uint32_t i = cloud.glossy[g];
        const Vec3 p = cloud.positions[i], n = cloud.normals[i];
        const Bsdf bsdf(glossy_surfel_material(scene, cloud, i));
        const double kd = double(bsdf.diffuse_color().x) * (1.0 - double(bsdf.f0().x)) / M_PI;
        double e = 0.0;
        for (const Emitter& em : prepared.light_set().emitters()) {
            const int m = 24;
            for (int a = 0; a < m; ++a)
                for (int b = 0; b < m; ++b) {
                    const float su = std::sqrt((a + 0.5f) / m), v = (b + 0.5f) / m;
                    const Vec3 x = LightSet::point_on(em, 1.0f - su, v * su, (1.0f - v) * su);
                    const Vec3 d = x - p;
                    const float d2 = glm::dot(d, d);
                    const Vec3 l = d / std::sqrt(d2);
                    const float cr = glm::dot(n, l), ce = -glm::dot(em.normal, l);
                    if (cr <= 0.0f || ce <= 0.0f || prepared.tracer().occluded(p, n, x)) continue;
                    const double fres = 1.0 - std::pow(1.0 - double(cr), 5.0);
                    e += fres * double(em.radiance.x) * cr * ce / d2 * em.area / (m * m);
                }
        }
        ref += kd * e * 20.0 / 21.0;
        sum += cloud.reflected[i].x;
    }
    CAPTURE(sum, ref);
    REQUIRE(ref > 0.0);
    REQUIRE(sum == Approx(ref).epsilon(0.02));
}

TEST_CASE("nondiffuse: a glossy dielectric surfel's indirect diffuse light carries Fresnel",
          "[vmf][nondiffuse]") {
    // The dielectric floor of glossy_floor_box at bounces 2: a floor surfel's second bounce is
    // the diffusely lit walls' and ceiling's light. Reference, independent of the gather and the
    // photon map: over 100 floor surfels away from the walls, the sum over every other surfel j of
    // c_diff (1 - f0) / pi x 20/21 x (1 - (1 - cos_r)^5) x L_j cos_r cos_e A_j / d^2, shadow
    // tested, with L_j the surfels' direct light (the bounces-1 bake). The bake's part is its
    // bounces-2 radiance minus its bounces-1 radiance. Metric: relative difference of the sums;
    // gather route within 3%, photon route within 5%. Measured +2.7% and -0.2%; albedo / pi x E
    // (before) read +12.3% on the gather route.
    const Scene scene = glossy_floor_box(0.0f, 0.3f);
    PreparedScene prepared(scene);
    RenderSettings s;
    s.surfel_count = 4000;
    s.direct_samples = 16;
    s.bounces = 1;
    auto one = bake_point_cloud(prepared, s, nullptr);
    const PointCloud& cloud = one->cloud;
    std::vector<size_t> floor;
    for (uint32_t i : cloud.glossy)
        if (std::abs(cloud.positions[i].x) < 0.6f && std::abs(cloud.positions[i].y) < 0.6f)
            floor.push_back(i);
    REQUIRE(floor.size() > 200);
    const size_t stride = floor.size() / 100;
    double ref = 0.0;
    for (size_t f = 0; f < floor.size(); f += stride) {
        const uint32_t i = uint32_t(floor[f]);
        const Vec3 p = cloud.positions[i], n = cloud.normals[i];
        const Bsdf bsdf(glossy_surfel_material(scene, cloud, i));
        const double kd = double(bsdf.diffuse_color().x) * (1.0 - double(bsdf.f0().x)) / M_PI;
        double e = 0.0;
        for (size_t j = 0; j < cloud.size(); ++j) {
            const Vec3 d = cloud.positions[j] - p;
            const float d2 = glm::dot(d, d);
            if (!(d2 > 1e-6f)) continue;
            const Vec3 l = d / std::sqrt(d2);
            const float cr = glm::dot(n, l), ce = -glm::dot(cloud.normals[j], l);
            if (cr <= 0.0f || ce <= 0.0f) continue;
            if (prepared.tracer().occluded(p, n, cloud.positions[j] + 1e-4f * cloud.normals[j]))
                continue;
            const double fres = 1.0 - std::pow(1.0 - double(cr), 5.0);
            e += fres * double(cloud.reflected[j].x) * cr * ce * cloud.areas[j] / d2;
        }
        ref += kd * e * 20.0 / 21.0;
    }
    for (CloudLight route : {CloudLight::Gather, CloudLight::Photons}) {
        RenderSettings s2 = s;
        s2.bounces = 2;
        s2.bounce_spacing = 1.0;
        s2.cloud_light = route;
        s2.photon_count = 400'000;
        auto two = bake_point_cloud(prepared, s2, nullptr);
        REQUIRE(two->cloud.size() == cloud.size());
        double sum = 0.0;
        for (size_t f = 0; f < floor.size(); f += stride) {
            const size_t i = floor[f];
            sum += two->cloud.reflected[i].x - cloud.reflected[i].x;
        }
        CAPTURE(int(route), sum, ref);
        REQUIRE(ref > 0.0);
        REQUIRE(sum == Approx(ref).epsilon(route == CloudLight::Gather ? 0.03 : 0.05));
    }
}

TEST_CASE("nondiffuse: on the photon route glossy surfels' lobes carry indirect light",
          "[vmf][nondiffuse][photons]") {
    // The metal floor (roughness 0.3) of glossy_floor_box at bounces 2. Photons light the
    // surfels' diffuse part only, so the floor's lobes (its only outgoing light) must take their
    // indirect light from a gather of the direct-lit cloud, as the gather route's first bounce
    // does. Metric: the lobes' energy (sum of luminance x area over the glossy surfels), photon
    // route against gather route, within 1% (the same refit of the same cloud: measured 0.0%);
    // without the refit the photon route kept the direct lobes only, 24.6% less.
    const Scene scene = glossy_floor_box(1.0f, 0.3f);
    PreparedScene prepared(scene);
    auto lobe_energy = [&](int bounces, CloudLight route) {
        RenderSettings s;
        s.surfel_count = 4000;
        s.bounces = bounces;
        s.cloud_light = route;
        s.bounce_spacing = 1.0;
        auto baked = bake_point_cloud(prepared, s, nullptr);
        const PointCloud& c = baked->cloud;
        double sum = 0.0;
        for (size_t g = 0; g < c.glossy.size(); ++g)
            for (uint32_t j = c.lobe_offset[g]; j < c.lobe_offset[g + 1]; ++j)
                sum += double(luminance(c.lobes[j].amplitude)) * c.areas[c.glossy[g]];
        return sum;
    };
    const double direct = lobe_energy(1, CloudLight::Gather);
    const double gather = lobe_energy(2, CloudLight::Gather);
    const double photons = lobe_energy(2, CloudLight::Photons);
    CAPTURE(direct, gather, photons);
    REQUIRE(gather > 1.05 * direct);
    REQUIRE(photons == Approx(gather).epsilon(0.01));
}
