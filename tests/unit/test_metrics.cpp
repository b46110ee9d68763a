// Image metrics on images with known answers: RMSE, relMSE, mean absolute relative error, max
// error and its pixel, NaN/Inf counting, and the false-colour error image. Metric: the value
// worked out by hand, to 1e-9 relative (double sums of float inputs that are exact in binary).
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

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
