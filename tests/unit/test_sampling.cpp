// Camera sampling: the Owen-scrambled Sobol points stratify any prefix and decorrelate pixels;
// adaptive sampling spends samples where the error is and leaves converged pixels alone.
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "math/sobol.h"
#include "render/adaptive_sampling.h"
#include "render/camera.h"
#include "render/renderer.h"
#include "scene/gltf_loader.h"
#include "support/scenes.h"
#include "util/parallel.h"

using namespace pbgi;
using namespace pbgi::test;

TEST_CASE("sobol: every power-of-two prefix is a (0, m, 2)-net", "[sampling]") {
    // In base 2 a (0, m, 2)-net has exactly one point in each of the 2^m elementary intervals of
    // every shape 2^-a x 2^-(m-a); Owen scrambling and the index shuffle both keep that.
    for (uint32_t seed : {0u, 1u, 12345u}) {
        for (uint32_t dim : {0u, 1u, 17u}) {
            for (int m = 1; m <= 8; ++m) {
                const int n = 1 << m;
                for (int a = 0; a <= m; ++a) {
                    const int cx = 1 << a, cy = 1 << (m - a);
                    std::set<int> cells;
                    for (int i = 0; i < n; ++i) {
                        const Vec2 u = sobol_2d(uint32_t(i), seed, dim);
                        REQUIRE((u.x >= 0.0f && u.x < 1.0f && u.y >= 0.0f && u.y < 1.0f));
                        cells.insert(int(u.x * float(cx)) * cy + int(u.y * float(cy)));
                    }
                    CAPTURE(seed, dim, m, a);
                    REQUIRE(int(cells.size()) == n);
                }
            }
        }
    }
}

TEST_CASE("sobol: seeds and dimensions decorrelate, and the error falls faster than 1/sqrt(N)",
          "[sampling]") {
    // Two seeds give different points; the integral of a smooth function (x y, exact 1/4) over
    // 256 points of 64 seeds has an RMS error far below Monte Carlo's sqrt(var / N) = 0.0136.
    REQUIRE(sobol_2d(3, 1, 0).x != sobol_2d(3, 2, 0).x);
    REQUIRE(sobol_2d(3, 1, 0).x != sobol_2d(3, 1, 1).x);
    double sq = 0.0;
    for (uint32_t seed = 0; seed < 64; ++seed) {
        double sum = 0.0;
        for (uint32_t i = 0; i < 256; ++i) {
            const Vec2 u = sobol_2d(i, seed, 16);
            sum += double(u.x) * double(u.y);
        }
        const double e = sum / 256.0 - 0.25;
        sq += e * e;
    }
    const double rms = std::sqrt(sq / 64.0);
    CAPTURE(rms);
    REQUIRE(rms < 0.0136 / 10.0);
}

TEST_CASE("adaptive sampling: the variance criterion and the dilation", "[sampling]") {
    PixelVariance flat;
    for (int i = 0; i < 8; ++i) flat.add(0.7);
    const AdaptiveSchedule schedule{256, 0.01};
    REQUIRE(schedule.adaptive());
    REQUIRE(schedule.first_round() == AdaptiveSchedule::kFirstRound);
    REQUIRE(schedule.converged(flat));
    PixelVariance edge;  // half the samples see a bright emitter
    for (int i = 0; i < 8; ++i) edge.add(i % 2 ? 10.0 : 0.5);
    REQUIRE_FALSE(schedule.converged(edge));
    // relative_error2 = var / n / (mean^2 + 0.01): 8 samples of 0 and 2 give var 8/7, mean 1.
    PixelVariance two;
    for (int i = 0; i < 8; ++i) two.add(i % 2 ? 2.0 : 0.0);
    REQUIRE(two.relative_error2() == Approx((8.0 / 7.0) / 8.0 / 1.01));
    REQUIRE_FALSE(AdaptiveSchedule{256, 0.0}.adaptive());
    REQUIRE(AdaptiveSchedule{256, 0.0}.first_round() == 256);

    // One unconverged pixel in a 4 x 3 tile activates its 8-neighbourhood only.
    std::vector<uint8_t> unconverged(12, 0), active;
    unconverged[1 * 4 + 0] = 1;  // (0, 1)
    REQUIRE(dilate_active(unconverged, 4, 3, active) == 6);
    REQUIRE(active[0 * 4 + 1]);
    REQUIRE_FALSE(active[1 * 4 + 2]);
}

TEST_CASE("adaptive sampling: Cornell box, samples go to edges, error stays at fixed spp",
          "[sampling][pbgi]") {
    // Metric: against 64 samples everywhere (the same maximum), the adaptive render at threshold
    // 0.05 spends under half the samples and its per-pixel relative RMS difference stays below
    // 3% (a 32 x 32 view, where edges and penumbras are a large share of the pixels).
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/cornell.gltf");
    const Camera camera = select_camera(scene, 0);
    RenderSettings s;
    s.spp = 64;
    s.surfel_count = 5000;
    s.direct_samples = 1;
    const RenderResult fixed = render_scene(scene, camera, 32, 32, s);
    s.noise_threshold = 0.05;
    const RenderResult adaptive = render_scene(scene, camera, 32, 32, s);
    REQUIRE(image_finite(adaptive.image));
    const double mean_spp = adaptive.stats.counts.at("mean_spp");
    CAPTURE(mean_spp);
    REQUIRE(fixed.stats.counts.at("mean_spp") == 64.0);
    REQUIRE(mean_spp < 32.0);
    REQUIRE(mean_spp >= double(AdaptiveSchedule::kFirstRound));
    double sq = 0.0;
    for (size_t i = 0; i < fixed.image.pixels.size(); ++i) {
        const double a = luminance(adaptive.image.pixels[i]), b = luminance(fixed.image.pixels[i]);
        sq += (a - b) * (a - b) / (b * b + 0.01);
    }
    const double rel_rms = std::sqrt(sq / double(fixed.image.pixels.size()));
    CAPTURE(rel_rms);
    REQUIRE(rel_rms < 0.03);
}

TEST_CASE("camera sampling is deterministic for any thread count", "[sampling][pbgi]") {
    const Scene scene = load_gltf_file(std::string(PBGI_SOURCE_DIR) + "/examples/cornell.gltf");
    const Camera camera = select_camera(scene, 0);
    RenderSettings s;
    s.spp = 32;
    s.noise_threshold = 0.02;
    s.surfel_count = 3000;
    s.gather_spacing = 8;
    RenderResult one, two;
    {
        ThreadLimit limit(1);
        one = render_scene(scene, camera, 48, 40, s);
    }
    {
        ThreadLimit limit(2);
        two = render_scene(scene, camera, 48, 40, s);
    }
    REQUIRE(one.image.pixels == two.image.pixels);
}

TEST_CASE("sobol: the five-step second dimension equals the generator-matrix loop", "[sampling]") {
    using namespace sobol_detail;
    // The loop over the index's set bits, as the generator matrix defines the dimension.
    auto by_loop = [](uint32_t i) {
        uint32_t y = 0;
        for (uint32_t bits = i, k = 0; bits; bits >>= 1, ++k)
            if (bits & 1u) y ^= kSecond.v[k];
        return y;
    };
    // Both are linear over GF(2), so agreeing on every basis vector means agreeing everywhere.
    for (int k = 0; k < 32; ++k) {
        const uint32_t i = 1u << k;
        REQUIRE(second_dimension(reverse_bits(i)) == by_loop(i));
    }
    uint32_t i = 12345u;
    for (int n = 0; n < 10000; ++n) {
        i = hash_u32(i + 1u);
        REQUIRE(second_dimension(reverse_bits(i)) == by_loop(i));
    }
}
