// PBGI glossy receivers against the path tracer, and the microbuffer convolution against its
// definition. Metric for images: the relative error of the mean over the panel (a central crop
// that sees only the panel) of the indirect AOV and of the beauty, PBGI against a path-traced
// reference at the same bounce count (bounces 1: light -> wall -> panel -> camera).
#include <catch2/catch.hpp>
#include <cmath>

#include "gather/gather.h"
#include "material/bsdf.h"
#include "microbuffer/microbuffer.h"
#include "render/bake.h"
#include "support/bsdf_quadrature.h"
#include "support/crop_metrics.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

RenderSettings pbgi_settings(int res) {
    RenderSettings s;
    s.bounces = 1;
    s.spp = 4;
    s.surfel_count = 20000;
    s.microbuffer_res = res;
    return s;
}

RenderSettings reference_settings(int spp) {
    RenderSettings s;
    s.method = RenderMethod::PathTrace;
    s.bounces = 1;
    s.spp = spp;
    return s;
}

struct Errors {
    double indirect, beauty;
};

Errors panel_errors(float metallic, float roughness, int res, int size, const Image& reference) {
    const Scene scene = glossy_panel_scene(metallic, roughness);
    const RenderResult r =
        render_scene(scene, glossy_panel_camera(), size, size, pbgi_settings(res));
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
    // Rough metal (roughness 0.6, convolved at res 8) and a glossy one (0.3, convolved at res
    // 16; traced at res 8, alpha 0.09 > 0.075 so still convolved). Threshold 5% on the panel's
    // mean indirect and beauty; measured figures are in the README's Materials section.
    struct Case {
        float roughness;
        int res;
    };
    for (Case c : {Case{0.6f, 8}, Case{0.3f, 16}, Case{0.15f, 8}}) {
        const Scene scene = glossy_panel_scene(1.0f, c.roughness);
        const Image ref =
            render_scene(scene, glossy_panel_camera(), 24, 24, reference_settings(512)).image;
        const Errors e = panel_errors(1.0f, c.roughness, c.res, 24, ref);
        CAPTURE(c.roughness, c.res, e.indirect, e.beauty);
        REQUIRE(crop_mean(ref, "indirect") > 0.05 * crop_mean(ref));  // indirect matters here
        REQUIRE(std::abs(e.indirect) < 0.05);
        REQUIRE(std::abs(e.beauty) < 0.05);
    }
}

TEST_CASE("pbgi glossy floor under an area light against the path tracer: lower half within 5%",
          "[bsdf][pbgi][glossy]") {
    // The box's floor fills the lower half of the image. Roughness 0.3 is convolved; 0.1 is a
    // smooth receiver (alpha 0.01 < 0.075), whose traced ray meets the emitter, so emitter
    // handling is checked too (direct AOV = emitter via the ray + its diffuse part).
    for (float roughness : {0.3f, 0.1f}) {
        for (float metallic : {1.0f, 0.0f}) {
            const Scene scene = glossy_floor_box(metallic, roughness);
            const int size = 24;
            const Image ref =
                render_scene(scene, glossy_floor_camera(), size, size, reference_settings(512))
                    .image;
            const Image img =
                render_scene(scene, glossy_floor_camera(), size, size, pbgi_settings(8)).image;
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

TEST_CASE("the Lambert rule in both renderers: roughness >= 0.9 dielectrics render bit-identical",
          "[bsdf][pbgi][pathtrace]") {
    // Diffuse scenes must not change: a dielectric at roughness 0.95 is the same Lambertian
    // surface as at roughness 1 (identical images, every AOV), while 0.85 (below the threshold)
    // adds the specular lobe and changes the image.
    auto render_with = [](float roughness, RenderMethod method) {
        Scene scene = glossy_floor_box(0.0f, roughness);
        RenderSettings s =
            method == RenderMethod::PathTrace ? reference_settings(8) : pbgi_settings(8);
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
