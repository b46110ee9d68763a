// The glossy-receiver figures quoted in docs/materials.md, printed, not asserted (the
// asserted versions are tests/unit/test_glossy.cpp's): PBGI's panel error against the path
// tracer by microbuffer_res and roughness, and the per-gather cost of the convolution.
// Usage: pbgi_glossy_measure [error|cost]   (both when no argument)
#include <cstdio>
#include <string>

#include "gather/gather.h"
#include "material/bsdf.h"
#include "render/bake.h"
#include "support/crop_metrics.h"
#include "support/scenes.h"
#include "util/timer.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

// Glossy receiver error vs microbuffer_res and roughness, on the glossy panel at 32x32.
void measure_error() {
    const int size = 32;
    for (float roughness : {0.1f, 0.3f, 0.6f}) {
        const Scene scene = glossy_panel_scene(1.0f, roughness);
        const Camera camera = glossy_panel_camera();
        const Image ref =
            render_scene(scene, camera, size, size, glossy_reference_settings(1024, 0)).image;
        const Image ref2 =
            render_scene(scene, camera, size, size, glossy_reference_settings(1024, 1)).image;
        std::printf("roughness %.1f: two path-traced references differ by pixel rms %.1f%%\n",
                    roughness, 100 * crop_rms(ref2, ref));
        for (int res : {8, 16, 32}) {
            Timer t;
            const Image img =
                render_scene(scene, camera, size, size, glossy_pbgi_settings(res)).image;
            const double ms = t.ms();
            const double indirect = crop_mean(img, "indirect") / crop_mean(ref, "indirect") - 1.0;
            const double beauty = crop_mean(img) / crop_mean(ref) - 1.0;
            std::printf(
                "roughness %.1f res %2d: indirect %+6.2f%% beauty %+6.2f%% pixel rms %5.1f%% "
                "(%.0f ms)\n",
                roughness, res, 100 * indirect, 100 * beauty, 100 * crop_rms(img, ref), ms);
        }
    }
}

// Per-gather time of reflected() (the glossy convolution) against irradiance().
void measure_cost() {
    const Scene scene = glossy_panel_scene(1.0f, 0.3f);
    PreparedScene prepared(scene);
    RenderSettings s;
    s.surfel_count = 20000;
    auto baked = bake_point_cloud(prepared, s, nullptr);
    const Vec3 p(0.1f, 0.05f, 1e-4f), n(0, 0, 1), wo = glm::normalize(Vec3(0, -0.85f, 0.53f));
    for (int res : {8, 16, 32}) {
        s.microbuffer_res = res;
        Gatherer g(baked->octree, baked->cloud, gather_options(s));
        for (float roughness : {0.3f, 0.6f}) {
            const Bsdf b(Color(0.9f), 1.0f, roughness);
            const int n_calls = 200;
            Timer t0;
            Color acc(0.0f);
            for (int k = 0; k < n_calls; ++k) acc += g.irradiance(p, n);
            const double ms_e = t0.ms() / n_calls;
            Timer t1;
            for (int k = 0; k < n_calls; ++k) acc += g.reflected(p, n, wo, b);
            const double ms_r = t1.ms() / n_calls;
            Timer t2;
            for (int k = 0; k < n_calls; ++k) acc += g.convolve(Vec3(0, -0.85f, 0.53f), b, false);
            const double ms_c = t2.ms() / n_calls;
            // acc is printed so that the calls are not optimised away.
            std::printf(
                "res %2d roughness %.1f: irradiance %.3f ms, reflected %.3f ms "
                "(convolution alone %.3f ms) %g\n",
                res, roughness, ms_e, ms_r, ms_c, double(acc.x > 0));
        }
    }
}

}  // namespace

int main(int argc, char** argv) {
    const std::string what = argc > 1 ? argv[1] : "";
    if (what != "" && what != "error" && what != "cost") {
        std::fprintf(stderr, "usage: pbgi_glossy_measure [error|cost]\n");
        return 2;
    }
    if (what != "cost") measure_error();
    if (what != "error") measure_cost();
    return 0;
}
