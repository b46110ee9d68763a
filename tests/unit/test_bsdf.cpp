// The glTF metallic-roughness BRDF (material/bsdf) against its own definition and invariants:
// the Lambert rule is bit-exact, no energy is created, eval is reciprocal, sample() and pdf()
// agree with eval (an MC albedo against deterministic quadrature of eval, pdf against the
// histogram of sampled directions), and metallicRoughness texels are honoured.
//
// Reference integrals: tests/support/bsdf_quadrature (deterministic, independent of sample()).
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "material/bsdf.h"
#include "render/sampling.h"
#include "support/bsdf_quadrature.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

Vec3 direction(float cos_theta, float phi) { return hemisphere_direction(cos_theta, phi); }

template <class V>
void quadrature(const Bsdf& bsdf, const Vec3& wo, V visit) {
    hemisphere_quadrature(bsdf.alpha(), wo, visit);
}

template <class G>
glm::dvec3 integrate(const Bsdf& bsdf, const Vec3& wo, G g) {
    glm::dvec3 total(0.0);
    quadrature(bsdf, wo, [&](const Vec3& wi, double w) { total += glm::dvec3(g(wi)) * w; });
    return total;
}

glm::dvec3 sampled_albedo(const Bsdf& bsdf, const Vec3& wo, int samples, uint64_t seed) {
    Pcg32 rng(seed, 7);
    glm::dvec3 sum(0.0);
    for (int k = 0; k < samples; ++k) {
        const float ul = rng.next_float();
        const BsdfSample s = bsdf.sample(wo, ul, rng.next_2d());
        if (s.pdf > 0.0f) sum += glm::dvec3(s.weight);
    }
    return sum / double(samples);
}

const float kRoughness[] = {0.05f, 0.1f, 0.3f, 0.6f, 0.85f};
const float kCosView[] = {1.0f, 0.7f, 0.3f, 0.1f, 0.02f};

}  // namespace

TEST_CASE("bsdf: metallic 0, roughness 1 is pure Lambert, bit-exact", "[bsdf]") {
    const Color base(0.7f, 0.35f, 0.1f);
    const Bsdf b(base, 0.0f, 1.0f);
    REQUIRE(b.lambert_only());
    Pcg32 rng(3, 1);
    for (int k = 0; k < 1000; ++k) {
        const Vec3 wo = cosine_hemisphere(rng.next_2d());
        const Vec3 wi = cosine_hemisphere(rng.next_2d());
        if (!(wi.z > 0.0f)) continue;
        const Color f = b.eval(wo, wi);
        REQUIRE(f.x == base.x * kInvPi);
        REQUIRE(f.y == base.y * kInvPi);
        REQUIRE(f.z == base.z * kInvPi);
        const Vec2 u = rng.next_2d();
        const BsdfSample s = b.sample(wo, 0.5f, u);
        const Vec3 expected = cosine_hemisphere(u);
        REQUIRE(s.wi == expected);
        REQUIRE(s.pdf == expected.z * kInvPi);
        REQUIRE(s.weight == base);
        REQUIRE(b.pdf(wo, wi) == wi.z * kInvPi);
    }
    REQUIRE(b.eval(Vec3(0, 0, 1), Vec3(0.6f, 0.0f, -0.8f)) == Color(0.0f));

    // The same through a material: the rule holds at roughness >= kDiffuseRoughness only.
    Material m;
    m.base_color = base;
    m.metallic = 0.0f;
    m.roughness = 1.0f;
    REQUIRE_FALSE(is_nondiffuse(m));
    m.roughness = kDiffuseRoughness;
    REQUIRE_FALSE(is_nondiffuse(m));
    m.roughness = 0.89f;
    REQUIRE(is_nondiffuse(m));
    REQUIRE_FALSE(Bsdf(base, 0.0f, 0.89f).lambert_only());
    m.roughness = 1.0f;
    m.metallic = 0.01f;
    REQUIRE(is_nondiffuse(m));
    m.metallic = 0.0f;
    m.metallic_roughness_texture = 0;
    REQUIRE(is_nondiffuse(m));
    // glTF's (and Material's) default metallic is 1: a default material is a rough metal.
    REQUIRE(is_nondiffuse(Material{}));
    REQUIRE_FALSE(Bsdf(Color(1.0f), Material{}.metallic, Material{}.roughness).lambert_only());
}

TEST_CASE("bsdf: parameters follow glTF Appendix B", "[bsdf]") {
    const Color base(0.8f, 0.4f, 0.2f);
    const Bsdf half(base, 0.5f, 0.5f);
    REQUIRE(half.diffuse_color().x == Approx(0.4f));
    REQUIRE(half.f0().x == Approx(0.5f * 0.04f + 0.5f * 0.8f));
    REQUIRE(half.f0().z == Approx(0.5f * 0.04f + 0.5f * 0.2f));
    REQUIRE(half.alpha() == Approx(0.25f));
    REQUIRE(Bsdf(base, 1.0f, 0.0f).alpha() == kMinAlpha);
    // At normal incidence and reflection (h = n) a metal's f is f0 D(1) V(1, 1), D(1) =
    // 1 / (pi alpha^2), V(1, 1) = 1 / 4.
    const float alpha = 0.09f;
    const Bsdf metal(base, 1.0f, 0.3f);
    const Color f = metal.eval(Vec3(0, 0, 1), Vec3(0, 0, 1));
    REQUIRE(f.x == Approx(0.8 / (M_PI * alpha * alpha) / 4.0).epsilon(1e-4));
    // A dielectric's diffuse part at normal incidence: (1 - 0.04) base / pi plus the lobe.
    const Bsdf plastic(base, 0.0f, 0.3f);
    const Color g = plastic.eval(Vec3(0, 0, 1), Vec3(0, 0, 1));
    REQUIRE(g.x == Approx(0.96 * 0.8 / M_PI + 0.04 / (M_PI * alpha * alpha) / 4.0).epsilon(1e-4));
}

TEST_CASE("bsdf: reciprocal, f(wo, wi) = f(wi, wo)", "[bsdf]") {
    Pcg32 rng(11, 2);
    for (float metallic : {0.0f, 0.4f, 1.0f}) {
        for (float r : kRoughness) {
            const Bsdf b(Color(0.9f, 0.6f, 0.3f), metallic, r);
            for (int k = 0; k < 500; ++k) {
                const Vec3 a =
                    direction(0.05f + 0.95f * rng.next_float(), 2 * kPi * rng.next_float());
                const Vec3 c =
                    direction(0.05f + 0.95f * rng.next_float(), 2 * kPi * rng.next_float());
                const Color f1 = b.eval(a, c), f2 = b.eval(c, a);
                CAPTURE(metallic, r, a.x, a.y, a.z, c.x, c.y, c.z);
                for (int ch = 0; ch < 3; ++ch)
                    REQUIRE(f1[ch] == Approx(f2[ch]).epsilon(1e-4).margin(1e-7));
            }
        }
    }
}

TEST_CASE("bsdf: no energy created, directional albedo <= 1", "[bsdf]") {
    // A white base is the worst case. Quadrature error is well below the 2e-3 allowed (the
    // Lambert case below checks it: the albedo of base 1 is 1 within it).
    for (float metallic : {0.0f, 0.5f, 1.0f}) {
        for (float r : {0.0f, 0.05f, 0.1f, 0.3f, 0.6f, 0.85f}) {
            const Bsdf b(Color(1.0f), metallic, r);
            for (float c : kCosView) {
                const glm::dvec3 a = quadrature_albedo(b, direction(c, 0.3f));
                CAPTURE(metallic, r, c, a.x);
                REQUIRE(a.x <= 1.0 + 2e-3);
                REQUIRE(a.x > 0.0);
            }
        }
    }
    const glm::dvec3 lambert = quadrature_albedo(Bsdf(Color(1.0f), 0.0f, 1.0f), Vec3(0, 0, 1));
    REQUIRE(lambert.x == Approx(1.0).epsilon(1e-3));
    // A smooth metal at normal incidence reflects f0 (masking is negligible there).
    const glm::dvec3 mirror = quadrature_albedo(Bsdf(Color(0.5f), 1.0f, 0.05f), Vec3(0, 0, 1));
    REQUIRE(mirror.x == Approx(0.5).epsilon(5e-3));
}

TEST_CASE("bsdf: sample() matches eval, the MC albedo within 1% of quadrature", "[bsdf]") {
    for (float metallic : {0.0f, 0.5f, 1.0f}) {
        for (float r : kRoughness) {
            const Bsdf b(Color(0.9f, 0.5f, 0.2f), metallic, r);
            for (float c : kCosView) {
                const Vec3 wo = direction(c, 1.1f);
                const glm::dvec3 ref = quadrature_albedo(b, wo);
                const glm::dvec3 mc = sampled_albedo(b, wo, 100000, uint64_t(c * 1000) + 5);
                CAPTURE(metallic, r, c, ref.x, mc.x, ref.z, mc.z);
                REQUIRE(mc.x == Approx(ref.x).epsilon(0.01));
                REQUIRE(mc.z == Approx(ref.z).epsilon(0.01));
            }
        }
    }
}

TEST_CASE("bsdf: pdf() is the density of sample(), and consistent with eval", "[bsdf]") {
    for (float metallic : {0.0f, 1.0f}) {
        for (float r : {0.1f, 0.3f, 0.6f}) {
            const Bsdf b(Color(0.8f), metallic, r);
            for (float c : {1.0f, 0.5f, 0.1f}) {
                const Vec3 wo = direction(c, 0.0f);
                // pdf integrates to the fraction of samples that land above the surface.
                Pcg32 rng(19, 4);
                const int n = 200000;
                // Histogram over (cos theta, phi) bins against the integral of pdf() per bin.
                const int bt = 8, bp = 16;
                std::vector<int> hist(size_t(bt * bp), 0);
                auto bin_of = [&](const Vec3& wi) {
                    const int it = std::min(bt - 1, int(wi.z * bt));
                    float phi = std::atan2(wi.y, wi.x);
                    if (phi < 0) phi += 2 * kPi;
                    return it * bp + std::min(bp - 1, int(phi / (2 * kPi) * bp));
                };
                int landed = 0;
                for (int k = 0; k < n; ++k) {
                    const float ul = rng.next_float();
                    const BsdfSample s = b.sample(wo, ul, rng.next_2d());
                    if (!(s.pdf > 0.0f)) continue;
                    ++landed;
                    REQUIRE(s.pdf == Approx(b.pdf(wo, s.wi)).epsilon(1e-5));
                    const Color f = b.eval(wo, s.wi);
                    REQUIRE(s.weight.x == Approx(f.x * s.wi.z / s.pdf).epsilon(1e-5));
                    ++hist[size_t(bin_of(s.wi))];
                }
                const double total =
                    integrate(b, wo, [&](const Vec3& wi) { return Color(b.pdf(wo, wi)); }).x;
                CAPTURE(metallic, r, c, total, landed);
                REQUIRE(total == Approx(double(landed) / n).epsilon(5e-3));
                if (metallic == 0.0f) REQUIRE(total > 0.9);
                // Bin integrals of pdf() by the quadrature.
                std::vector<double> bin_pdf(size_t(bt * bp), 0.0);
                quadrature(b, wo, [&](const Vec3& wi, double w) {
                    bin_pdf[size_t(bin_of(wi))] += w * b.pdf(wo, wi);
                });
                double worst = 0.0;
                for (size_t k = 0; k < bin_pdf.size(); ++k) {
                    const double expected = n * bin_pdf[k];
                    if (expected < 50.0) continue;
                    worst = std::max(worst, std::abs(hist[k] - expected) / std::sqrt(expected));
                }
                CAPTURE(worst);
                REQUIRE(worst < 5.0);
            }
        }
    }
}

TEST_CASE("bsdf: metallicRoughness texture, roughness from G, metallic from B", "[bsdf]") {
    Scene scene;
    Texture tex;
    tex.width = 2;
    tex.height = 1;
    // Left texel: rough dielectric (R ignored); right texel: half-rough metal.
    tex.texels = {Vec4(0.7f, 1.0f, 0.0f, 1.0f), Vec4(0.2f, 0.5f, 1.0f, 1.0f)};
    tex.wrap_s = tex.wrap_t = WrapMode::ClampToEdge;
    scene.textures.push_back(tex);
    Material m;
    m.base_color = Color(0.6f);
    m.metallic = 1.0f;
    m.roughness = 1.0f;
    m.metallic_roughness_texture = 0;
    REQUIRE(is_nondiffuse(m));
    const uint32_t mat = scene.add_material(m);
    scene.add_triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, mat);
    scene.finalize();
    const SurfaceSample left = evaluate_material(scene, 0, Vec2(0.0f, 0.5f));
    const SurfaceSample right = evaluate_material(scene, 0, Vec2(1.0f, 0.5f));
    const Bsdf bl(left), br(right);
    // Left: metallic 0, roughness 1 -> Lambert, albedo 0.6 exactly.
    REQUIRE(bl.lambert_only());
    REQUIRE(bl.eval(Vec3(0, 0, 1), Vec3(0, 0, 1)).x == 0.6f * kInvPi);
    // Right: metallic 1, roughness 0.5 -> alpha 0.25, f0 = base, no diffuse.
    REQUIRE_FALSE(br.lambert_only());
    REQUIRE(br.alpha() == Approx(0.25f));
    REQUIRE(br.f0().x == Approx(0.6f));
    REQUIRE(br.diffuse_color().x == 0.0f);
    // The factor scales the texel: metallic 0.5 x B = 1 -> f0 = mix(0.04, 0.6, 0.5).
    scene.materials[mat].metallic = 0.5f;
    const Bsdf bh(evaluate_material(scene, 0, Vec2(1.0f, 0.5f)));
    REQUIRE(bh.f0().x == Approx(0.32f));
    REQUIRE(bh.diffuse_color().x == Approx(0.3f));
}

TEST_CASE("bsdf: sample_specular() matches eval_specular, eval = diffuse + specular", "[bsdf]") {
    for (float metallic : {0.0f, 1.0f}) {
        for (float r : {0.05f, 0.3f, 0.6f}) {
            const Bsdf b(Color(0.9f, 0.5f, 0.2f), metallic, r);
            for (float c : {1.0f, 0.4f, 0.1f}) {
                const Vec3 wo = direction(c, 0.2f);
                const glm::dvec3 ref = integrate(
                    b, wo, [&](const Vec3& wi) { return b.eval_specular(wo, wi) * wi.z; });
                Pcg32 rng(23, 5);
                glm::dvec3 mc(0.0);
                const int n = 100000;
                for (int k = 0; k < n; ++k) {
                    const BsdfSample s = b.sample_specular(wo, rng.next_2d());
                    if (s.pdf > 0.0f) mc += glm::dvec3(s.weight);
                }
                mc /= double(n);
                CAPTURE(metallic, r, c, ref.x, mc.x);
                REQUIRE(mc.x == Approx(ref.x).epsilon(0.01));
                const Vec3 wi = direction(0.6f, 2.0f);
                const Color sum = b.eval_diffuse(wo, wi) + b.eval_specular(wo, wi);
                REQUIRE(b.eval(wo, wi).x == Approx(sum.x).epsilon(1e-6));
            }
        }
    }
}

TEST_CASE("bsdf: the diffuse part from irradiance and Schlick moment matches its integral",
          "[bsdf]") {
    // Under light L(wi) = 1 + 2 wi.x (a gradient, not only a uniform sky) the diffuse part's
    // reflected radiance, integrated directly, equals diffuse_reflected() of the light's two
    // moments: the view-independent form the screen cache interpolates for glossy receivers.
    auto light = [](const Vec3& wi) { return 1.0 + 2.0 * double(wi.x); };
    for (float metallic : {0.0f, 0.5f}) {
        for (float roughness : {0.2f, 0.6f}) {
            const Bsdf bsdf(Color(0.8f, 0.6f, 0.3f), metallic, roughness);
            for (float nv : {1.0f, 0.5f, 0.15f}) {
                const Vec3 wo = hemisphere_direction(nv, 0.7f);
                glm::dvec3 direct(0.0);
                double e = 0.0, e5 = 0.0;
                hemisphere_quadrature(bsdf.alpha(), wo, [&](const Vec3& wi, double w) {
                    const double l = light(wi) * w * double(wi.z);
                    direct += glm::dvec3(bsdf.eval_diffuse(wo, wi)) * l;
                    e += l;
                    e5 += l * std::pow(1.0 - double(wi.z), 5.0);
                });
                const Color got = bsdf.diffuse_reflected(wo, Color(float(e)), Color(float(e5)));
                CAPTURE(metallic, roughness, nv);
                for (int c = 0; c < 3; ++c) REQUIRE(got[c] == Approx(direct[c]).epsilon(1e-4));
            }
        }
    }
}
