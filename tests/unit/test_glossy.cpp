// PBGI glossy receivers against the path tracer, and the microbuffer convolution against its
// definition. Metric for images: the relative error of the mean over the panel (a central crop
// that sees only the panel) of the indirect AOV and of the beauty, PBGI against a path-traced
// reference at the same bounce count (bounces 1: light -> wall -> panel -> camera).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "gather/gather.h"
#include "image/metrics.h"
#include "material/bsdf.h"
#include "microbuffer/microbuffer.h"
#include "render/bake.h"
#include "render/camera.h"
#include "render/glossy_shading.h"
#include "render/settings.h"
#include "scene/gltf_loader.h"
#include "support/bsdf_quadrature.h"
#include "support/crop_metrics.h"
#include "support/scenes.h"
#include "util/parallel.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

struct Errors {
    double indirect, beauty;
};

Errors panel_errors(float metallic, float roughness, int res, int size, const Image& reference) {
    const Scene scene = glossy_panel_scene(metallic, roughness);
    const RenderResult r =
        render_scene(scene, glossy_panel_camera(), size, size, glossy_pbgi_settings(res));
    REQUIRE(image_finite(r.image));
    Errors e;
    e.indirect = crop_mean(r.image, "indirect") / crop_mean(reference, "indirect") - 1.0;
    e.beauty = crop_mean(r.image) / crop_mean(reference) - 1.0;
    return e;
}

}  // namespace

TEST_CASE("gather: a Lambertian lobe through reflected() is albedo / pi x irradiance",
          "[bsdf][gather]") {
    // Metric: relative difference, 1e-5. The convolution's per-pixel weight is cos_weight x the
    // cosine-weighted mean of a constant, so only float rounding may differ.
    const Scene scene = furnace_box(0.5f, 1.0f);
    PreparedScene prepared(scene);
    RenderSettings s;
    s.surfel_count = 4000;
    auto baked = bake_point_cloud(prepared, s, nullptr);
    Gatherer g(baked->octree, baked->cloud, gather_options(s));
    const Vec3 p(0.2f, -0.3f, -1.0f + 1e-4f), n(0, 0, 1);
    const Color e = g.irradiance(p, n);
    const Bsdf lambert(Color(0.6f, 0.3f, 0.1f), 0.0f, 1.0f);
    const Color l = g.reflected(p, n, glm::normalize(Vec3(0.3f, 0.1f, 1.0f)), lambert);
    REQUIRE(e.x > 1.0f);
    for (int c = 0; c < 3; ++c)
        REQUIRE(l[c] == Approx(lambert.base()[c] * kInvPi * e[c]).epsilon(1e-5));
    // In the furnace the cloud's radiance is near uniform (L = E / pi), so a glossy lobe
    // reflects albedo(wo) x L: the convolution's weights integrate f cos to the directional
    // albedo (quadrature of eval) within 2% at res 8, 16, 32 and roughness 0.3 to 0.85
    // (measured worst: +0.8% at res 8, +1.3% at res 32 from the buffer's own non-uniformity;
    // 3 x 3 weights without the fine subsamples gave +2.1% at res 8, roughness 0.3).
    for (int res : {8, 16, 32}) {
        RenderSettings sr = s;
        sr.microbuffer_res = res;
        Gatherer gr(baked->octree, baked->cloud, gather_options(sr));
        const Color er = gr.irradiance(p, n);
        for (float roughness : {0.3f, 0.6f, 0.85f}) {
            for (float c : {1.0f, 0.5f}) {
                const Bsdf metal(Color(0.9f), 1.0f, roughness);
                const Vec3 wo = hemisphere_direction(c, 0.7f);
                const double albedo = quadrature_albedo(metal, wo).x;
                const Color r = gr.reflected(p, n, wo, metal);
                CAPTURE(res, roughness, c, albedo, r.x, er.x);
                REQUIRE(r.x / (albedo * er.x / M_PI) == Approx(1.0).epsilon(0.02));
            }
        }
    }
}

TEST_CASE("pbgi glossy panel against the path tracer: mean over the panel within 5%",
          "[bsdf][pbgi][glossy]") {
    // Rough metal (roughness 0.6, alpha 0.36: convolved) and glossy ones (0.3 and 0.15, alpha
    // 0.09 and 0.023 < kTracedAlpha: traced). Threshold 5% on the panel's mean indirect and
    // beauty; measured figures are in docs/glossy.md.
    struct Case {
        float roughness;
        int res;
    };
    for (Case c : {Case{0.6f, 8}, Case{0.3f, 16}, Case{0.15f, 8}}) {
        const Scene scene = glossy_panel_scene(1.0f, c.roughness);
        const Image ref =
            render_scene(scene, glossy_panel_camera(), 24, 24, glossy_reference_settings(512))
                .image;
        const Errors e = panel_errors(1.0f, c.roughness, c.res, 24, ref);
        CAPTURE(c.roughness, c.res, e.indirect, e.beauty);
        REQUIRE(crop_mean(ref, "indirect") > 0.05 * crop_mean(ref));  // indirect matters here
        REQUIRE(std::abs(e.indirect) < 0.05);
        REQUIRE(std::abs(e.beauty) < 0.05);
    }
}

TEST_CASE("pbgi glossy floor under an area light against the path tracer: lower half within 5%",
          "[bsdf][pbgi][glossy]") {
    // The box's floor fills the lower half of the image. Roughness 0.5 (alpha 0.25) is
    // convolved; 0.3 and 0.1 (alpha 0.09, 0.01 < kTracedAlpha) are traced, and their rays meet
    // the emitter, so emitter handling is checked too (direct AOV = emitter via the rays and
    // light points by MIS, plus its diffuse part).
    REQUIRE(0.25f > traced_alpha(8));
    REQUIRE(0.09f < traced_alpha(8));
    for (float roughness : {0.5f, 0.3f, 0.1f}) {
        for (float metallic : {1.0f, 0.0f}) {
            const Scene scene = glossy_floor_box(metallic, roughness);
            const int size = 24;
            const Image ref = render_scene(scene, glossy_floor_camera(), size, size,
                                           glossy_reference_settings(512))
                                  .image;
            const Image img =
                render_scene(scene, glossy_floor_camera(), size, size, glossy_pbgi_settings(8))
                    .image;
            REQUIRE(image_finite(img));
            auto lower = [&](const Image& im) {
                double s = 0.0;
                for (int y = size / 2 + 2; y < size; ++y)
                    for (int x = size / 4; x < 3 * size / 4; ++x) {
                        const Color c = im.at(x, y);
                        s += double(c.x) + c.y + c.z;
                    }
                return s;
            };
            CAPTURE(roughness, metallic, lower(img), lower(ref));
            // 5%, except 7% for the mirror-like metal floor: the blocks' pixels there gather the
            // floor's glossy surfels, whose roughness-0.1 vMF lobes are far narrower than the
            // surfel spacing seen from a block, so point evaluation at surfel centres misses
            // some of their energy (measured -5.1%; +0.8% when glossy surfels were Lambertian).
            const double tol = roughness < 0.2f && metallic > 0.5f ? 0.07 : 0.05;
            REQUIRE(lower(img) / lower(ref) == Approx(1.0).epsilon(tol));
        }
    }
}

TEST_CASE("pbgi smooth metal floor under an area light: no fireflies, bounded pixel error",
          "[bsdf][pbgi][glossy]") {
    // Roughness 0.3 (alpha 0.09) at microbuffer_res 6 is a smooth receiver, as at preset=preview:
    // its specular part is traced, and the lamp it mirrors is small (0.5 x 0.5 m) and bright.
    // Metric, against a 1024-spp path-traced reference: fireflies (image/metrics.h) over the
    // image, the floor's (lower rows) pixel RMS relative to its reference mean, and the worst 8x8
    // block's relative error. Measured with one GGX ray per camera sample and no MIS (the code
    // before): 3 fireflies, RMS 1.11, worst block 35%; with 4 stratified rays, MIS with the light
    // points and regularised hits: 0, 0.065, 2.7%.
    const int size = 32;
    const Scene scene = glossy_floor_box(1.0f, 0.3f);
    const Image ref =
        render_scene(scene, glossy_floor_camera(), size, size, glossy_reference_settings(1024))
            .image;
    RenderSettings s = glossy_pbgi_settings(6);
    s.spp = 8;
    s.direct_samples = 1;
    REQUIRE(0.09f < traced_alpha(6));  // the floor is traced, not convolved
    const Image img = render_scene(scene, glossy_floor_camera(), size, size, s).image;
    REQUIRE(image_finite(img));
    double sum_sq = 0.0, sum_ref = 0.0;
    int count = 0;
    for (int y = size / 2 + 2; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const Color a = img.at(x, y), b = ref.at(x, y);
            const double d = double(a.x + a.y + a.z) - double(b.x + b.y + b.z);
            sum_sq += d * d;
            sum_ref += double(b.x + b.y + b.z);
            ++count;
        }
    const double rms = std::sqrt(sum_sq / count) / (sum_ref / count);
    const int64_t fireflies = count_fireflies(img, ref);
    const BlockMetrics blocks = block_metrics(img, ref, 8);
    CAPTURE(fireflies, rms, blocks.worst, blocks.worst_x, blocks.worst_y, blocks.p90);
    REQUIRE(fireflies == 0);
    REQUIRE(rms < 0.25);
    REQUIRE(blocks.worst < 0.08);
}

TEST_CASE("pbgi glossy floor at microbuffer_res 8 (final) and 4: traced, no grain, no fireflies",
          "[bsdf][pbgi][glossy]") {
    // The roughness-0.3 metal floor (alpha 0.09) under the box's small bright lamp, at res 8
    // (preset final; convolved by a full gather per camera sample before kTracedAlpha) and res 4
    // (draft's until it moved to res 6), 16 spp: specular_rays_for(0.09) = 16 Sobol rays per
    // sample. Metric against a 1024-spp path-traced reference: the floor's (rows below the middle)
    // mean, the worst 8x8 block's relative error, fireflies (image/metrics.h); and bit-identical
    // images at 1 and 2 threads. Thresholds from the measured values with margin: res 8 mean -0.5%,
    // worst block 3.2% (p90 2.8%); res 4 -0.9%, 2.5%; no fireflies.
    const int size = 32;
    const Scene scene = glossy_floor_box(1.0f, 0.3f);
    const Image ref =
        render_scene(scene, glossy_floor_camera(), size, size, glossy_reference_settings(1024))
            .image;
    REQUIRE(specular_rays_for(0.09f) == 16);
    auto floor_mean = [&](const Image& im) {
        double sum = 0.0;
        for (int y = size / 2 + 2; y < size; ++y)
            for (int x = 0; x < size; ++x) sum += double(luminance(im.at(x, y)));
        return sum;
    };
    for (int res : {8, 4}) {
        RenderSettings s = glossy_pbgi_settings(res);
        s.spp = 16;
        s.direct_samples = 1;
        REQUIRE(0.09f < traced_alpha(res));
        Image one, two;
        {
            ThreadLimit limit(1);
            one = render_scene(scene, glossy_floor_camera(), size, size, s).image;
        }
        {
            ThreadLimit limit(2);
            two = render_scene(scene, glossy_floor_camera(), size, size, s).image;
        }
        REQUIRE(image_finite(one));
        REQUIRE(one.pixels == two.pixels);
        const double mean = floor_mean(one) / floor_mean(ref) - 1.0;
        const BlockMetrics blocks = block_metrics(one, ref, 8);
        const int64_t fireflies = count_fireflies(one, ref);
        CAPTURE(res, mean, blocks.worst, blocks.worst_x, blocks.worst_y, blocks.p90, fireflies);
        REQUIRE(fireflies == 0);
        REQUIRE(std::abs(mean) < 0.03);
        REQUIRE(blocks.worst < 0.06);
    }
}

TEST_CASE("glossy direct light by MIS: light points plus a GGX ray average to the exact value",
          "[bsdf][direct][glossy]") {
    // A metal point under a 1 x 1 m emitter (two triangles) at height 1, its mirror direction
    // meeting the emitter's edge, so that both strategies carry a share. glossy_direct (one point
    // per triangle and one GGX ray, power heuristic) averaged over 40000 streams against
    // area_reflected with 256 x 256 points per triangle (no occluders: converged to ~0.1%; at
    // 64 x 64 the narrowest lobe was still 0.9% off). Metric: relative difference of the mean,
    // 2%; measured within 1.0% over two seed sets (the narrow lobe's mean spreads by ~0.5%).
    const Scene scene = parallel_squares(1.0f, 1.0f, 0.8f, 5.0f);
    PreparedScene prepared(scene);
    DirectOptions direct;
    direct.samples = 1;
    const GlossyShading glossy{scene, prepared.tracer(), prepared.lights(), direct, nullptr, 0.0f,
                               1};
    SurfaceHit hit;
    hit.position = Vec3(0.2f, -0.1f, 0.0f);
    hit.geometric_normal = hit.shading_normal = Vec3(0, 0, 1);
    const Vec3 wo = glm::normalize(Vec3(-0.3f, 0.25f, 1.0f));  // mirror dir. meets the edge
    for (float roughness : {0.15f, 0.3f, 0.6f}) {
        const Bsdf metal(Color(0.9f), 1.0f, roughness);
        const Color exact = prepared.lights().area_reflected(hit.position, hit.shading_normal, wo,
                                                             metal, 256 * 256, 3);
        const int trials = 40000;
        double sum = 0.0, points = 0.0;
        for (int t = 0; t < trials; ++t) {
            const uint32_t stream = uint32_t(t) * 0x9E3779B9u + 12345u;
            sum += glossy.glossy_direct(hit, wo, metal, stream).x;
            points +=
                prepared.lights()
                    .area_reflected_mis(hit.position, hit.shading_normal, wo, metal, 1, stream, 1)
                    .x;
        }
        const double mean = sum / trials, share = points / sum;
        CAPTURE(roughness, mean, exact.x, share);
        // Each strategy carries more than the tolerance (measured: the points 12%, 42%, 97% at
        // roughness 0.15, 0.3, 0.6), so dropping or double counting either one fails.
        REQUIRE(std::min(share, 1.0 - share) > 0.025);
        REQUIRE(exact.x > 0.05f);
        REQUIRE(mean == Approx(exact.x).epsilon(0.02));
    }
}

TEST_CASE("glossy direct light at one point per emitter: grazing incidence is not dark",
          "[bsdf][direct][glossy]") {
    // A near-vertical glossy dielectric face under a 1 x 1 m emitter 2.7 m up that straddles its
    // horizon, lit at grazing incidence (the Cornell tall block's face under the lamp): the
    // diffuse lobe's Fresnel weight 1 - F(n.l) varies over the emitter. One point per triangle
    // (every preset's direct_samples) averaged over 40000 streams against 256 x 256 points.
    // Metric: relative difference of the mean, 2%. Measured: the ratio estimator alone (the
    // response averaged by area, not by the geometry term) -16.0% on the diffuse part; with the
    // centroid control variate -0.1% diffuse, +0.1% with the specular lobe.
    const Scene scene = parallel_squares(1.0f, 3.0f, 0.8f, 5.0f);
    PreparedScene prepared(scene);
    const Vec3 p(0.0f, 0.0f, 0.3f), n = glm::normalize(Vec3(-1.0f, 0.0f, 0.1f));
    const Vec3 wo = glm::normalize(Vec3(-1.0f, 0.2f, -0.3f));
    const Bsdf glossy(Color(0.8f), 0.0f, 0.2f);
    for (bool diffuse_only : {true, false}) {
        const Color exact =
            prepared.lights().area_reflected(p, n, wo, glossy, 256 * 256, 3, diffuse_only);
        const int trials = 40000;
        double sum = 0.0;
        for (int t = 0; t < trials; ++t)
            sum += prepared.lights()
                       .area_reflected(p, n, wo, glossy, 1, uint32_t(t) * 0x9E3779B9u + 777u,
                                       diffuse_only)
                       .x;
        const double mean = sum / trials;
        CAPTURE(diffuse_only, mean, exact.x);
        REQUIRE(exact.x > 0.005f);
        REQUIRE(mean == Approx(exact.x).epsilon(0.02));
    }
}

TEST_CASE("examples/glossy.gltf at preview: the glossy tall block's face against the path tracer",
          "[bsdf][pbgi][glossy]") {
    // The bundled glossy Cornell box at 32x32, bounces 1, preset preview (direct_samples 1), and
    // the path tracer at 512 spp. Metric: the direct AOV's mean over the tall block's face (a
    // glossy dielectric lit at grazing incidence by the lamp; crop x 10-15, y 16-25), relative
    // error; 6%. Measured before the control variate in area_light: -18.6%; with it -2.6%. (The
    // beauty there, +4.0%, carries the indirect part's own error at this size.)
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/glossy.gltf");
    const Camera camera = select_camera(scene, 0);
    const int size = 32;
    const Image ref = render_scene(scene, camera, size, size, glossy_reference_settings(512)).image;
    RenderSettings s;
    apply_preset(s, "preview");
    s.bounces = 1;
    const Image img = render_scene(scene, camera, size, size, s).image;
    REQUIRE(image_finite(img));
    auto face = [&](const Image& im, const char* aov) {  // channel sums over the crop
        const Aov* a = aov ? im.find_aov(aov) : nullptr;
        double sum = 0.0;
        for (int y = 16; y < 26; ++y)
            for (int x = 10; x < 16; ++x) {
                const size_t i = size_t(y) * size_t(size) + size_t(x);
                sum += a ? double(a->data[3 * i]) + a->data[3 * i + 1] + a->data[3 * i + 2]
                         : double(im.pixels[i].x) + im.pixels[i].y + im.pixels[i].z;
            }
        return sum;
    };
    const double direct = face(img, "direct") / face(ref, "direct") - 1.0;
    CAPTURE(direct, face(img, nullptr) / face(ref, nullptr) - 1.0);
    REQUIRE(std::abs(direct) < 0.06);
}

TEST_CASE("the Lambert rule in both renderers: roughness >= 0.9 dielectrics render bit-identical",
          "[bsdf][pbgi][pathtrace]") {
    // Diffuse scenes must not change: a dielectric at roughness 0.95 is the same Lambertian
    // surface as at roughness 1 (identical images, every AOV), while 0.85 (below the threshold)
    // adds the specular lobe and changes the image.
    auto render_with = [](float roughness, RenderMethod method) {
        Scene scene = glossy_floor_box(0.0f, roughness);
        RenderSettings s = method == RenderMethod::PathTrace ? glossy_reference_settings(8)
                                                             : glossy_pbgi_settings(8);
        s.spp = method == RenderMethod::PathTrace ? 8 : 1;
        s.surfel_count = 4000;
        return render_scene(scene, glossy_floor_camera(), 16, 16, s).image;
    };
    for (RenderMethod method : {RenderMethod::Pbgi, RenderMethod::PathTrace}) {
        const Image one = render_with(1.0f, method);
        const Image rule = render_with(0.95f, method);
        const Image glossy = render_with(0.85f, method);
        CAPTURE(int(method));
        REQUIRE(one.pixels == rule.pixels);
        REQUIRE(one.aovs.size() == rule.aovs.size());
        for (size_t i = 0; i < one.aovs.size(); ++i) REQUIRE(one.aovs[i].data == rule.aovs[i].data);
        REQUIRE(one.pixels != glossy.pixels);
    }
}

TEST_CASE("pbgi glossy floor at 1 spp: a pixel traces an adaptive first round's rays",
          "[bsdf][pbgi][glossy]") {
    // The defaults take 1 spp without adaptive sampling, so a traced pixel had only
    // specular_rays_for(alpha) rays (16 on the roughness-0.3 floor), where the presets' first
    // round takes kFirstRound samples of them: on examples/glossy.gltf one of 16 rays in the tall
    // block's grazing reflection of the lamp made 2 fireflies per 128x128 frame. Metric: the
    // floor's pixel noise at 1 spp, the RMS of (a - b) / (a + b) over two seeds (the same primary
    // hits: one spp is the pixel centre), which halves with 4x the rays.
    const int size = 32;
    const Scene scene = glossy_floor_box(1.0f, 0.3f);
    REQUIRE(specular_rays_per_sample(0.09f, 1) == 64);
    REQUIRE(specular_rays_per_sample(0.09f, 2) == 32);
    REQUIRE(specular_rays_per_sample(0.09f, AdaptiveSchedule::kFirstRound) == 16);
    RenderSettings s = glossy_pbgi_settings(8);
    s.spp = 1;
    s.direct_samples = 1;
    Image im[2];
    for (int k = 0; k < 2; ++k) {
        s.seed = uint32_t(5 + k);
        im[k] = render_scene(scene, glossy_floor_camera(), size, size, s).image;
        REQUIRE(image_finite(im[k]));
    }
    double sum = 0.0;
    int n = 0;
    for (int y = size / 2 + 2; y < size; ++y)
        for (int x = 0; x < size; ++x, ++n) {
            const double a = luminance(im[0].at(x, y)), b = luminance(im[1].at(x, y));
            sum += (a - b) * (a - b) / ((a + b) * (a + b) + 1e-12);
        }
    const double noise = std::sqrt(sum / n);
    CAPTURE(noise);
    REQUIRE(noise < 0.018);
}

TEST_CASE("pbgi traced glossy floor at bounces 2 and 3: as many bounces as the path tracer",
          "[pbgi][glossy][bounces]") {
    // The roughness-0.3 metal floor (traced at res 6) of the test box: its traced rays meet the
    // walls, whose hit gather must see the cloud one bounce back (B - 2), not the cloud's B - 1,
    // or the floor carries B + 1 bounces. Metric: the floor's (rows below the middle) indirect
    // AOV mean against the path tracer at the same bounces, 512 spp, both routes. Measured,
    // gather / photon route: bounces 2 -0.8% / -1.4% (+3.9% / +3.0% with the B - 1 cloud at the
    // hits), bounces 3 -2.3% / -4.9% (-0.4% / -3.8%).
    const int size = 32;
    const Scene scene = glossy_floor_box(1.0f, 0.3f);
    REQUIRE(0.09f < traced_alpha(6));
    auto floor_indirect = [&](const Image& im) {
        const Aov* a = im.find_aov("indirect");
        REQUIRE(a);
        double sum = 0.0;
        for (int y = size / 2 + 2; y < size; ++y)
            for (int x = 0; x < size; ++x) {
                const size_t i = size_t(y) * size_t(size) + size_t(x);
                sum += double(a->data[3 * i]) + a->data[3 * i + 1] + a->data[3 * i + 2];
            }
        return sum;
    };
    for (int bounces : {2, 3}) {
        RenderSettings r = glossy_reference_settings(512);
        r.bounces = bounces;
        const double ref =
            floor_indirect(render_scene(scene, glossy_floor_camera(), size, size, r).image);
        for (CloudLight route : {CloudLight::Gather, CloudLight::Photons}) {
            RenderSettings s = glossy_pbgi_settings(6);
            s.bounces = bounces;
            s.cloud_light = route;
            s.spp = 8;
            const Image img = render_scene(scene, glossy_floor_camera(), size, size, s).image;
            REQUIRE(image_finite(img));
            const double err = floor_indirect(img) / ref - 1.0;
            CAPTURE(bounces, int(route), err);
            CHECK(std::abs(err) < (bounces == 2 ? 0.025 : 0.07));
        }
    }
}
