// Image metrics on images with known answers: RMSE, relMSE, mean absolute relative error, max
// error and its pixel, NaN/Inf counting, and the false-colour error image. Metric: the value
// worked out by hand, to 1e-9 relative (double sums of float inputs that are exact in binary).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "image/metrics.h"
#include "util/error.h"

using namespace pbgi;

namespace {

Image filled(int w, int h, Color c) {
    Image img(w, h);
    for (Color& p : img.pixels) p = c;
    return img;
}

}  // namespace

TEST_CASE("metrics: an image against itself has zero error", "[metrics]") {
    Image a(3, 2);
    for (size_t i = 0; i < a.pixels.size(); ++i) a.pixels[i] = Color(float(i), 0.5f, 2.0f);
    const ImageMetrics m = compare_images(a, a);
    REQUIRE(m.values == 18);
    REQUIRE(m.rmse == 0.0);
    REQUIRE(m.rel_mse == 0.0);
    REQUIRE(m.mean_abs_rel_error == 0.0);
    REQUIRE(m.max_abs_error == 0.0);
    REQUIRE(m.nonfinite() == 0);
    REQUIRE(m.mean_image == Approx(m.mean_reference));
}

TEST_CASE("metrics: a constant offset gives the closed forms", "[metrics]") {
    // b = 1 everywhere, a = 1.5: rmse 0.5, relMSE 0.25 / 1.01, MARE 0.5 / 1.01, max 0.5.
    const Image b = filled(4, 4, Color(1.0f));
    const Image a = filled(4, 4, Color(1.5f));
    const ImageMetrics m = compare_images(a, b);
    REQUIRE(m.values == 48);
    REQUIRE(m.rmse == Approx(0.5).epsilon(1e-9));
    REQUIRE(m.rel_mse == Approx(0.25 / 1.01).epsilon(1e-9));
    REQUIRE(m.mean_abs_rel_error == Approx(0.5 / 1.01).epsilon(1e-9));
    REQUIRE(m.max_abs_error == Approx(0.5).epsilon(1e-9));
    REQUIRE(m.mean_image - m.mean_reference == Approx(0.5).epsilon(1e-9));
}

TEST_CASE("metrics: mixed pixels, worked by hand; the reference is the denominator", "[metrics]") {
    // Two pixels. Channel pairs (a, b): (0,0) (0,0) (0,0) | (2,1) (0,0.5) (0.25,0).
    Image a(2, 1), b(2, 1);
    a.pixels[1] = Color(2.0f, 0.0f, 0.25f);
    b.pixels[1] = Color(1.0f, 0.5f, 0.0f);
    const ImageMetrics m = compare_images(a, b);
    const double sq = 1.0 + 0.25 + 0.0625;
    const double rel = 1.0 / 1.01 + 0.25 / 0.26 + 0.0625 / 0.01;
    const double abs_rel = 1.0 / 1.01 + 0.5 / 0.51 + 0.25 / 0.01;
    REQUIRE(m.rmse == Approx(std::sqrt(sq / 6.0)).epsilon(1e-9));
    REQUIRE(m.rel_mse == Approx(rel / 6.0).epsilon(1e-9));
    REQUIRE(m.mean_abs_rel_error == Approx(abs_rel / 6.0).epsilon(1e-9));
    REQUIRE(m.max_abs_error == Approx(1.0));
    REQUIRE(m.max_x == 1);
    REQUIRE(m.max_y == 0);
    // Swapping the roles changes the relative metrics (denominator) but not RMSE.
    const ImageMetrics s = compare_images(b, a);
    REQUIRE(s.rmse == Approx(m.rmse).epsilon(1e-12));
    REQUIRE(s.rel_mse != Approx(m.rel_mse));
}

TEST_CASE("metrics: NaN and Inf are counted per image and left out of the sums", "[metrics]") {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    Image a = filled(2, 2, Color(1.0f));
    Image b = filled(2, 2, Color(1.0f));
    a.at(0, 0) = Color(nan, 1.0f, 1.0f);
    a.at(1, 0) = Color(1.0f, inf, -inf);
    b.at(0, 1) = Color(1.0f, 1.0f, nan);
    b.at(1, 1) = Color(3.0f, 1.0f, 1.0f);  // the one finite error: 2
    const ImageMetrics m = compare_images(a, b);
    REQUIRE(m.nan_image == 1);
    REQUIRE(m.inf_image == 2);
    REQUIRE(m.nan_reference == 1);
    REQUIRE(m.inf_reference == 0);
    REQUIRE(m.nonfinite() == 4);
    REQUIRE(m.values == 12 - 4);
    REQUIRE(std::isfinite(m.rmse));
    REQUIRE(m.rmse == Approx(std::sqrt(4.0 / 8.0)).epsilon(1e-9));
    REQUIRE(m.rel_mse == Approx(4.0 / 9.01 / 8.0).epsilon(1e-9));
    REQUIRE(m.max_abs_error == Approx(2.0));
    REQUIRE(m.max_x == 1);
    REQUIRE(m.max_y == 1);
}

TEST_CASE("metrics: images of different sizes are refused", "[metrics]") {
    REQUIRE_THROWS_AS(compare_images(Image(2, 2), Image(2, 3)), InvalidSettings);
    REQUIRE_THROWS_AS(error_image(Image(4, 1), Image(1, 4)), InvalidSettings);
}

TEST_CASE("metrics: the error image is black at zero error, bright at large, magenta at NaN",
          "[metrics]") {
    Image b = filled(3, 1, Color(1.0f));
    Image a = b;
    a.at(1, 0) = Color(3.0f, 1.0f, 1.0f);  // relative error 2 / 1.01: above max_error, saturates
    a.at(2, 0) = Color(1.0f, std::numeric_limits<float>::quiet_NaN(), 1.0f);
    const Image e = error_image(a, b);
    REQUIRE(e.width == 3);
    REQUIRE(e.height == 1);
    REQUIRE(max_component(e.at(0, 0)) < 2e-3f);  // the map's black end
    REQUIRE(e.at(1, 0).x > 0.9f);                // the map's pale-yellow end
    REQUIRE(e.at(1, 0).y > 0.9f);
    REQUIRE(e.at(2, 0) == Color(1.0f, 0.0f, 1.0f));
    // Errors between the ends rise monotonically in luminance.
    float previous = -1.0f;
    for (float err : {0.002f, 0.01f, 0.05f, 0.2f, 0.9f}) {
        Image x = filled(1, 1, Color(1.0f + err * 1.01f));
        const float lum = luminance(error_image(x, filled(1, 1, Color(1.0f))).at(0, 0));
        CAPTURE(err, lum);
        REQUIRE(lum > previous);
        previous = lum;
    }
}

// Block metrics and fireflies. Metric: the closed-form block error of a known bias, the nearest-
// rank percentile worked by hand, exact counts.

TEST_CASE("metrics: a block with +10% bias is the worst block, at its place", "[metrics][blocks]") {
    // Reference 1 everywhere; the 8x8 block at (8, 16) is 1.1 in the image: block error
    // 0.1 / (1 + 0.01). Every other pixel carries a +-20% checkerboard whose block means are
    // exact, so per-pixel noise must average out of every other block.
    const Image b = filled(32, 32, Color(1.0f));
    Image a = b;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) a.at(x, y) = Color((x + y) % 2 ? 1.25f : 0.75f);
    for (int y = 16; y < 24; ++y)
        for (int x = 8; x < 16; ++x) a.at(x, y) = Color(1.1f);
    REQUIRE(compare_images(a, b).rel_mse > 0.05);  // the noise is there per pixel
    const BlockMetrics m8 = block_metrics(a, b, 8);
    REQUIRE(m8.size == 8);
    REQUIRE(m8.blocks == 16);
    REQUIRE(m8.edge_blocks == 0);
    REQUIRE(m8.worst == Approx(0.1 / 1.01).epsilon(1e-5));
    REQUIRE(m8.worst_x == 8);
    REQUIRE(m8.worst_y == 16);
    REQUIRE(m8.ranked.size() == 16);
    REQUIRE(m8.ranked[1].error < 1e-6);
    REQUIRE(m8.p90 < 1e-6);  // one block in 16 is above the 90th percentile
    // At 16x16 the biased block is a quarter of the block at (0, 16).
    const BlockMetrics m16 = block_metrics(a, b, 16);
    REQUIRE(m16.blocks == 4);
    REQUIRE(m16.worst == Approx(0.025 / 1.01).epsilon(1e-5));
    REQUIRE(m16.worst_x == 0);
    REQUIRE(m16.worst_y == 16);
}

TEST_CASE("metrics: p90 is the nearest-rank 90th percentile; partial blocks are left out",
          "[metrics][blocks]") {
    // 84x10: ten whole 8x8 blocks in the top row (the 4-pixel column and 2-pixel row left over
    // carry a huge error that must not count). Block k is biased by k%: errors k * 0.01 / 1.01,
    // and the 9th of 10 ascending is k = 8.
    const Image b = filled(84, 10, Color(1.0f));
    Image a = b;
    for (int y = 0; y < 10; ++y)
        for (int x = 0; x < 84; ++x)
            a.at(x, y) = (x >= 80 || y >= 8) ? Color(9.0f) : Color(1.0f + 0.01f * float(x / 8));
    const BlockMetrics m = block_metrics(a, b, 8);
    REQUIRE(m.blocks == 10);
    REQUIRE(m.worst == Approx(0.09 / 1.01).epsilon(1e-4));
    REQUIRE(m.worst_x == 72);
    REQUIRE(m.p90 == Approx(0.08 / 1.01).epsilon(1e-4));
    // Blocks larger than the image: none, and the worst says so.
    const BlockMetrics none = block_metrics(a, b, 16);
    REQUIRE(none.blocks == 0);
    REQUIRE(none.worst == 0.0);
    REQUIRE(none.worst_x == -1);
    REQUIRE_THROWS_AS(block_metrics(a, b, 0), InvalidSettings);
    REQUIRE_THROWS_AS(block_metrics(Image(8, 8), Image(8, 16), 8), InvalidSettings);
}

TEST_CASE("metrics: light-edge blocks are decided from the reference and reported apart",
          "[metrics][blocks]") {
    // 24x8, three blocks. Block 0: an emitter edge (20 beside 0.5, ratio 20.01 / 0.51 = 39 > 20)
    // with a 50% error. Block 1: a penumbra from 0.05 to 0.5 (ratio 0.51 / 0.06 = 8.5) with a 5%
    // error, which stays in. Block 2: exact.
    Image b = filled(24, 8, Color(0.5f));
    for (int y = 0; y < 8; ++y) {
        for (int x = 0; x < 4; ++x) b.at(x, y) = Color(20.0f);
        for (int x = 8; x < 12; ++x) b.at(x, y) = Color(0.05f);
    }
    Image a = b;
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 16; ++x) a.at(x, y) = b.at(x, y) * (x < 8 ? 1.5f : 1.05f);
    const BlockMetrics m = block_metrics(a, b, 8);
    REQUIRE(m.blocks == 3);
    REQUIRE(m.edge_blocks == 1);
    REQUIRE(m.edge_worst_x == 0);
    const double mean0 = (20.0 + 0.5) / 2.0, mean1 = (0.05 + 0.5) / 2.0;
    REQUIRE(m.edge_worst == Approx(0.5 * mean0 / (mean0 + 0.01)).epsilon(1e-5));
    REQUIRE(m.worst == Approx(0.05 * mean1 / (mean1 + 0.01)).epsilon(1e-4));
    REQUIRE(m.worst_x == 8);
    REQUIRE(m.ranked.size() == 2);
    // The rule looks at the reference only: the same emitter edge in the image alone is no edge.
    const BlockMetrics swapped = block_metrics(b, filled(24, 8, Color(0.5f)), 8);
    REQUIRE(swapped.edge_blocks == 0);
    REQUIRE(swapped.worst_x == 0);
}

TEST_CASE("metrics: a hot pixel is one firefly unless the reference has it too",
          "[metrics][fireflies]") {
    const Image b = filled(16, 16, Color(0.5f));
    REQUIRE(count_fireflies(b, b) == 0);
    Image a = b;
    a.at(5, 7) = Color(5.0f);  // 10x its neighbourhood's median
    REQUIRE(count_fireflies(a, b) == 1);
    a.at(0, 15) = Color(5.0f);  // in a corner, the clipped 2x2 neighbourhood still finds it
    REQUIRE(count_fireflies(a, b) == 2);
    // The reference has the same hot pixels (a small highlight): none count.
    REQUIRE(count_fireflies(a, a) == 0);
    Image b_hot = b;
    b_hot.at(5, 7) = Color(3.0f);  // hot in the reference too, if dimmer
    REQUIRE(count_fireflies(a, b_hot) == 1);
    // An emitter's edge pixel, hot against its own neighbours but not brighter than the
    // reference's pixel (whose neighbours there cover more of the emitter): no firefly.
    Image edge_ref = b, edge = b;
    edge_ref.at(9, 9) = Color(8.0f);
    for (int x = 8; x <= 10; ++x) edge_ref.at(x, 8) = Color(8.0f);
    for (int x = 8; x <= 10; ++x) edge_ref.at(x, 10) = Color(8.0f);
    edge.at(9, 9) = Color(7.5f);
    REQUIRE(count_fireflies(edge_ref, edge_ref) == 0);
    REQUIRE(count_fireflies(edge, edge_ref) == 0);
    edge.at(9, 9) = Color(20.0f);  // far brighter than the reference's pixel: a firefly
    REQUIRE(count_fireflies(edge, edge_ref) == 1);
    // 3x the median is not a firefly; neither is a speck on black below the epsilon.
    Image c = b;
    c.at(8, 8) = Color(1.5f);
    REQUIRE(count_fireflies(c, b) == 0);
    const Image black = filled(16, 16, Color(0.0f));
    Image speck = black;
    speck.at(3, 3) = Color(0.005f);
    REQUIRE(count_fireflies(speck, black) == 0);
    speck.at(3, 3) = Color(0.05f);
    REQUIRE(count_fireflies(speck, black) == 1);
    // A NaN pixel is counted by compare_images, not here; its neighbours are judged without it.
    Image n = a;
    n.at(5, 8) = Color(std::numeric_limits<float>::quiet_NaN());
    REQUIRE(count_fireflies(n, b) == 2);
}

TEST_CASE("metrics: outline_blocks draws the block border only", "[metrics][blocks]") {
    Image img = filled(16, 16, Color(0.0f));
    outline_blocks(img, {BlockError{8, 0, 1.0, false}}, 8, Color(0.0f, 1.0f, 0.0f));
    int green = 0;
    for (const Color& c : img.pixels) green += (c == Color(0.0f, 1.0f, 0.0f));
    REQUIRE(green == 28);  // 8x8 border
    REQUIRE(img.at(8, 0) == Color(0.0f, 1.0f, 0.0f));
    REQUIRE(img.at(15, 7) == Color(0.0f, 1.0f, 0.0f));
    REQUIRE(img.at(11, 4) == Color(0.0f));
    REQUIRE(img.at(7, 0) == Color(0.0f));
}

TEST_CASE("metrics: read_exr says when a file is sRGB-encoded", "[metrics]") {
    const Image img = filled(4, 4, Color(0.25f));
    const std::string exr = "test_metrics_linear.exr", png = "test_metrics_srgb.png";
    EncodeOptions opt;
    write_image(img, exr, opt);
    opt.format = ImageFormat::Png;
    write_image(img, png, opt);
    bool srgb = true;
    const Image e = read_exr(exr, &srgb);
    REQUIRE_FALSE(srgb);
    REQUIRE(e.at(0, 0) == Color(0.25f));
    const Image p = read_exr(png, &srgb);
    REQUIRE(srgb);
    // Stored values, not linearised: 0.25 linear is about 0.537 in sRGB.
    REQUIRE(p.at(0, 0).x == Approx(0.537).margin(0.005));
    std::remove(exr.c_str());
    std::remove(png.c_str());
}
