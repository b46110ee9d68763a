// vMF lobes (the NDPBGI HRA): normalisation, moment-matching merges, the GGX fit, SH projection.
// Each states its metric and threshold; integrals are independent quadratures written here.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "math/vmf.h"
#include "octree/spherical_harmonics.h"

using namespace pbgi;

namespace {

// int_sphere lobe by a (theta, phi) midpoint grid around the world z axis, luminance-free (per
// channel); `n` theta rows, 2n phi columns.
Color integrate_sphere(const std::vector<VmfLobe>& lobes, int n) {
    glm::dvec3 sum(0.0);
    const double dt = M_PI / n, dp = M_PI / n;
    for (int i = 0; i < n; ++i) {
        const double t = (i + 0.5) * dt;
        for (int j = 0; j < 2 * n; ++j) {
            const double p = (j + 0.5) * dp;
            const Vec3 w(float(std::sin(t) * std::cos(p)), float(std::sin(t) * std::sin(p)),
                         float(std::cos(t)));
            Color v(0.0f);
            for (const VmfLobe& l : lobes) v += vmf_eval(l, w);
            sum += glm::dvec3(v) * (std::sin(t) * dt * dp);
        }
    }
    return Color(sum);
}

// int_sphere of the density alone, as 2 pi int_{-1}^{1} density dt in the angle to the mean,
// on a grid fine enough for kappa = 2e4 (lobe width ~ 0.007 rad).
double integrate_density(float kappa) {
    const int n = 400000;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        const double t = (i + 0.5) * M_PI / n;
        sum += vmf_density(kappa, float(std::cos(t))) * std::sin(t) * (M_PI / n);
    }
    return 2.0 * M_PI * sum;
}

}  // namespace

TEST_CASE("vmf: a lobe integrates to its amplitude over the sphere", "[vmf]") {
    // Metric: the density's integral, 1e-4 absolute, for kappa from 0 (uniform) to the clamp.
    for (float kappa : {0.0f, 1e-6f, 1e-4f, 1e-3f, 0.1f, 1.0f, 10.0f, 100.0f, 1000.0f, 2e4f}) {
        CAPTURE(kappa);
        REQUIRE(integrate_density(kappa) == Approx(1.0).margin(1e-4));
    }
    // A coloured lobe with an arbitrary mean, on a world grid: its amplitude per channel, 0.2%.
    VmfLobe l{Color(0.3f, 1.5f, 2.0f), glm::normalize(Vec3(0.4f, -0.7f, 0.2f)), 30.0f};
    const Color total = integrate_sphere({l}, 800);
    for (int c = 0; c < 3; ++c) REQUIRE(total[c] == Approx(l.amplitude[c]).epsilon(2e-3));
    // kappa -> 0 is continuous: the density at 1e-5 and at 0 agree to 1e-5 relative.
    REQUIRE(vmf_density(1e-5f, 0.3f) == Approx(vmf_density(0.0f, 0.3f)).epsilon(1e-5));
    REQUIRE(vmf_density(0.0f, -1.0f) == Approx(1.0 / (4.0 * M_PI)).epsilon(1e-6));
}

TEST_CASE("vmf: Banerjee's inverse of the mean resultant length", "[vmf]") {
    // Metric: A(kappa(A(k))) vs A(k), 2% absolute in r (Banerjee's approximation is within a few
    // percent in kappa for r in [0, 1); r is what moment matching preserves).
    for (float k : {0.01f, 0.5f, 1.0f, 3.0f, 10.0f, 100.0f, 5000.0f}) {
        const float r = vmf_mean_resultant(k);
        CAPTURE(k, r);
        REQUIRE(r >= 0.0f);
        REQUIRE(r < 1.0f);
        REQUIRE(vmf_mean_resultant(vmf_sharpness_from_resultant(r)) == Approx(r).margin(0.02));
    }
}

TEST_CASE("vmf: merged lobes conserve energy", "[vmf]") {
    const VmfLobe a{Color(1.0f, 0.5f, 0.2f), glm::normalize(Vec3(0.2f, 0.1f, 1.0f)), 40.0f};
    const VmfLobe b{Color(0.3f, 0.9f, 0.4f), glm::normalize(Vec3(-0.3f, 0.2f, 1.0f)), 15.0f};
    const VmfLobe m = vmf_merge(a, b);
    // Amplitudes add exactly (float addition).
    REQUIRE(m.amplitude == a.amplitude + b.amplitude);
    // The merged lobe's integral over the sphere equals the parts' total, 0.2% per channel.
    const Color total = integrate_sphere({m}, 600), parts = integrate_sphere({a, b}, 600);
    for (int c = 0; c < 3; ++c) REQUIRE(total[c] == Approx(parts[c]).epsilon(2e-3));
    // Its mean lies between the two, and it is wider than the sharper of them.
    REQUIRE(glm::dot(m.mean, a.mean) > glm::dot(b.mean, a.mean));
    REQUIRE(glm::dot(m.mean, b.mean) > glm::dot(a.mean, b.mean));
    REQUIRE(m.sharpness < a.sharpness);
    // Merging a lobe with a copy of itself keeps its shape: kappa within 10%, mean within 1e-5.
    const VmfLobe aa = vmf_merge(a, a);
    REQUIRE(aa.sharpness == Approx(a.sharpness).epsilon(0.1));
    REQUIRE(glm::dot(aa.mean, a.mean) == Approx(1.0).margin(1e-5));
    REQUIRE(vmf_merge_cost(a, a) == Approx(0.0).margin(1e-6));
    // Opposite equal lobes lose all concentration: cost 1, merged lobe nearly uniform.
    const VmfLobe na{a.amplitude, -a.mean, a.sharpness};
    REQUIRE(vmf_merge_cost(a, na) == Approx(1.0).margin(1e-4));
    REQUIRE(vmf_merge(a, na).sharpness < 1e-3f);

    // Reducing 12 lobes to K keeps the amplitude sum to 1e-5 relative, for every K.
    std::vector<VmfLobe> many;
    Color sum(0.0f);
    for (int i = 0; i < 12; ++i) {
        const float t = 0.4f * float(i);
        VmfLobe l{Color(0.1f + 0.05f * float(i), 0.3f, 0.2f + 0.01f * float(i)),
                  glm::normalize(Vec3(std::cos(t), std::sin(t), 1.5f)), 5.0f + 10.0f * float(i)};
        many.push_back(l);
        sum += l.amplitude;
    }
    for (int k : {1, 2, 3, 5, 8, 12}) {
        std::vector<VmfLobe> r = many;
        vmf_reduce(r, k);
        CAPTURE(k);
        REQUIRE(int(r.size()) == std::min(k, 12));
        Color s(0.0f);
        for (const VmfLobe& l : r) s += l.amplitude;
        for (int c = 0; c < 3; ++c) REQUIRE(s[c] == Approx(sum[c]).epsilon(1e-5));
        const Color integral = integrate_sphere(r, 400);
        for (int c = 0; c < 3; ++c) REQUIRE(integral[c] == Approx(sum[c]).epsilon(3e-3));
    }
}

TEST_CASE("vmf: reducing a long list (a 256-surfel leaf) conserves energy", "[vmf]") {
    // 768 lobes (256 surfels x 3) to 3, through the chunked pre-reduction: the amplitude sum
    // within 1e-4 relative, lobes finite with unit means.
    std::vector<VmfLobe> many;
    glm::dvec3 sum(0.0);
    for (uint32_t i = 0; i < 768; ++i) {
        const float t = 0.01f * float(i);
        VmfLobe l{Color(0.1f + 0.001f * float(i % 7), 0.2f, 0.05f),
                  glm::normalize(Vec3(std::cos(t), std::sin(t), 2.0f)), 3.0f + float(i % 50)};
        many.push_back(l);
        sum += glm::dvec3(l.amplitude);
    }
    vmf_reduce(many, 3);
    REQUIRE(many.size() == 3);
    glm::dvec3 got(0.0);
    for (const VmfLobe& l : many) {
        got += glm::dvec3(l.amplitude);
        REQUIRE(std::isfinite(l.sharpness));
        REQUIRE(glm::length(l.mean) == Approx(1.0f).epsilon(1e-5));
    }
    for (int c = 0; c < 3; ++c) REQUIRE(got[c] == Approx(sum[c]).epsilon(1e-4));
}

TEST_CASE("vmf: fit of a known GGX lobe", "[vmf]") {
    // Metric: over the hemisphere, relative L2 error of the one-lobe fit against the exact GGX
    // reflection (D x height-correlated Smith x Schlick) and the ratio of their integrals.
    // Thresholds: energy within 2%; relative L2 below 0.32 up to 30 degrees incidence and below
    // 0.5 at 60 (measured worst 0.31 and 0.45: one isotropic lobe cannot follow GGX's long tail
    // or its stretch at grazing incidence).
    for (float rough : {0.2f, 0.3f, 0.5f, 0.7f}) {
        for (float theta_deg : {0.0f, 30.0f, 60.0f}) {
            const float t = theta_deg * kPi / 180.0f;
            const Vec3 wi(std::sin(t) * std::cos(0.7f), std::sin(t) * std::sin(0.7f), std::cos(t));
            GgxLobe g;
            g.alpha = rough * rough;
            g.f0 = Color(0.9f, 0.6f, 0.3f);
            const Color e(2.0f);
            const VmfLobe fit = fit_ggx_lobe(g, wi, e);
            const LobeFitError err = ggx_fit_error(g, {{wi, e}}, {fit});
            CAPTURE(rough, theta_deg, err.relative_l2, err.energy_ratio, fit.sharpness);
            REQUIRE(err.energy_ratio == Approx(1.0).margin(0.02));
            REQUIRE(err.relative_l2 < (theta_deg < 45.0f ? 0.32 : 0.5));
            // The lobe points near the mirror direction: within 15 degrees up to roughness 0.5
            // (wider lobes lean towards the normal, as the horizon cuts them).
            const Vec3 mirror(-wi.x, -wi.y, wi.z);
            if (rough <= 0.5f) REQUIRE(glm::dot(fit.mean, mirror) > std::cos(15.0f * kPi / 180.0f));
        }
    }
}

TEST_CASE("vmf: SH projection of a lobe", "[vmf]") {
    // Metric: the order-2 SH of a wide lobe (kappa 0.8, nearly all its energy in bands 0-2)
    // evaluates to the lobe within 2% of its peak; and band 0 holds its integral exactly.
    const VmfLobe l{Color(1.0f, 2.0f, 0.5f), glm::normalize(Vec3(0.3f, -0.5f, 0.8f)), 0.8f};
    float c[3][9] = {};
    vmf_add_sh(l, c);
    for (int ch = 0; ch < 3; ++ch)
        REQUIRE(c[ch][0] * std::sqrt(4.0f * kPi) == Approx(l.amplitude[ch]).epsilon(1e-5));
    const float peak = vmf_eval(l, l.mean).y;
    for (const Vec3& w : {l.mean, -l.mean, Vec3(1, 0, 0), Vec3(0, 0, 1), Vec3(0, -1, 0)}) {
        const Sh9 y = sh_basis(glm::normalize(w));
        CAPTURE(w.x, w.y, w.z);
        REQUIRE(sh_eval(c[1], y) == Approx(vmf_eval(l, glm::normalize(w)).y).margin(0.02 * peak));
    }
}

TEST_CASE("vmf: the fit sharpens with smoothness and scales with Fresnel", "[vmf]") {
    const Vec3 wi = glm::normalize(Vec3(0.3f, 0.0f, 1.0f));
    float last = INFINITY;
    for (float rough : {0.1f, 0.2f, 0.4f, 0.6f, 0.8f, 1.0f}) {
        GgxLobe g;
        g.alpha = rough * rough;
        const VmfLobe l = fit_ggx_lobe(g, wi, Color(1.0f));
        CAPTURE(rough, l.sharpness);
        REQUIRE(l.sharpness < last);
        last = l.sharpness;
        // Fresnel: F0 = 1 reflects more than the default 0.04, and the amplitude is linear in
        // the irradiance.
        GgxLobe white = g;
        white.f0 = Color(1.0f);
        const VmfLobe w = fit_ggx_lobe(white, wi, Color(1.0f));
        REQUIRE(luminance(w.amplitude) > 5.0f * luminance(l.amplitude));
        const VmfLobe twice = fit_ggx_lobe(g, wi, Color(2.0f));
        REQUIRE(twice.amplitude.x == Approx(2.0f * l.amplitude.x).epsilon(1e-6));
    }
}

TEST_CASE("vmf: the shipped GGX fit table matches its recomputation", "[vmf]") {
    // math/vmf_fit_table.inc is compute_ggx_fit_table()'s output printed with 9 significant
    // digits: every value within 1e-6 relative (or 1e-6 absolute near 0).
    const std::vector<float> fresh = compute_ggx_fit_table();
    static const float shipped[] = {
#include "math/vmf_fit_table.inc"
    };
    REQUIRE(fresh.size() == sizeof(shipped) / sizeof(float));
    for (size_t i = 0; i < fresh.size(); ++i) {
        CAPTURE(i);
        REQUIRE(shipped[i] == Approx(fresh[i]).epsilon(1e-6).margin(1e-6));
    }
}
