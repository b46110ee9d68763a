#include "material/bsdf.h"

#include <algorithm>
#include <cmath>

#include "math/warp.h"

namespace pbgi {
namespace {

// Interpolated shading normals can put the viewer a hair below the shading plane; the glossy lobe
// then uses the nearest direction just above it, so nothing divides by a zero cosine.
constexpr float kMinCos = 1e-4f;
// Lobe-selection probabilities stay within these bounds while both lobes exist, so neither lobe
// is ever starved of samples by a poor weight estimate.
constexpr float kMinLobeProbability = 0.05f;

Vec3 above_surface(const Vec3& wo) {
    if (wo.z >= kMinCos) return wo;
    const float t2 = wo.x * wo.x + wo.y * wo.y;
    if (!(t2 > 0.0f)) return Vec3(0.0f, 0.0f, 1.0f);
    const float s = std::sqrt((1.0f - kMinCos * kMinCos) / t2);
    return Vec3(wo.x * s, wo.y * s, kMinCos);
}

float pow5(float x) {
    const float x2 = x * x;
    return x2 * x2 * x;
}

Color schlick(const Color& f0, float vh) { return f0 + (Color(1.0f) - f0) * pow5(1.0f - vh); }

// A GGX visible normal for view direction wo (upper hemisphere), Heitz 2018, "Sampling the GGX
// Distribution of Visible Normals", JCGT 7(4), listing 1 (isotropic alpha).
Vec3 sample_visible_normal(const Vec3& wo, float alpha, Vec2 u) {
    const Vec3 vh = glm::normalize(Vec3(alpha * wo.x, alpha * wo.y, wo.z));
    const float lensq = vh.x * vh.x + vh.y * vh.y;
    const Vec3 t1 =
        lensq > 0.0f ? Vec3(-vh.y, vh.x, 0.0f) / std::sqrt(lensq) : Vec3(1.0f, 0.0f, 0.0f);
    const Vec3 t2 = glm::cross(vh, t1);
    const float r = std::sqrt(u.x), phi = 2.0f * kPi * u.y;
    const float p1 = r * std::cos(phi);
    float p2 = r * std::sin(phi);
    const float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
    const Vec3 nh = p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2)) * vh;
    return glm::normalize(Vec3(alpha * nh.x, alpha * nh.y, std::max(1e-7f, nh.z)));
}

}  // namespace

bool is_nondiffuse(const Material& m) {
    return m.metallic > 0.0f || m.roughness < kDiffuseRoughness ||
           m.metallic_roughness_texture >= 0;
}

Bsdf::Bsdf(const SurfaceSample& s) : Bsdf(s.albedo, s.metallic, s.roughness) {}

Bsdf::Bsdf(const Color& base, float metallic, float roughness) : base_(base) {
    metallic = std::clamp(metallic, 0.0f, 1.0f);
    roughness = std::clamp(roughness, 0.0f, 1.0f);
    lambert_only_ = !(metallic > 0.0f || roughness < kDiffuseRoughness);
    if (lambert_only_) {
        c_diff_ = base;
        f0_ = Color(0.0f);
        alpha_ = 1.0f;
        return;
    }
    c_diff_ = base * (1.0f - metallic);
    f0_ = glm::mix(Color(0.04f), base, metallic);
    alpha_ = std::max(kMinAlpha, roughness * roughness);
}

Color Bsdf::diffuse_weight(float nv, float nl) const {
    // (1 - F(n.v)) (1 - F(n.l)) / (1 - f0): equals the spec's 1 - F(v.h) = 1 - f0 at normal
    // incidence and stays reciprocal, but never exceeds 1 - F(n.v), which the specular lobe's
    // albedo stays below; the spec's 1 - F(v.h) keeps most of the diffuse light where the lobe
    // takes F(n.v), and creates energy (measured: albedo 1.15 for a smooth white dielectric at
    // n.v = 0.3).
    const Color one(1.0f);
    const Color denom = glm::max(one - f0_, Color(1e-6f));
    return (one - schlick(f0_, nv)) * (one - schlick(f0_, nl)) / denom;
}

float Bsdf::distribution(float nh) const {
    const float a2 = alpha_ * alpha_;
    const float d = nh * nh * (a2 - 1.0f) + 1.0f;
    return a2 / (kPi * d * d);
}

float Bsdf::visibility(float nl, float nv) const {
    const float a2 = alpha_ * alpha_;
    const float gv = nl * std::sqrt(nv * nv * (1.0f - a2) + a2);
    const float gl = nv * std::sqrt(nl * nl * (1.0f - a2) + a2);
    const float den = gv + gl;
    return den > 0.0f ? 0.5f / den : 0.0f;
}

float Bsdf::masking(float nv) const {
    const float a2 = alpha_ * alpha_;
    return 2.0f * nv / (nv + std::sqrt(a2 + (1.0f - a2) * nv * nv));
}

float Bsdf::specular_probability(float nv) const {
    if (lambert_only_) return 0.0f;
    const float diffuse = luminance(c_diff_);
    if (!(diffuse > 0.0f)) return 1.0f;
    // Fresnel at the macro normal estimates the specular lobe's weight; (1 - F) the diffuse's.
    const float spec = luminance(schlick(f0_, std::clamp(nv, 0.0f, 1.0f)));
    const float p = spec / (spec + diffuse * (1.0f - spec));
    return std::clamp(p, kMinLobeProbability, 1.0f - kMinLobeProbability);
}

Color Bsdf::eval(const Vec3& wo_in, const Vec3& wi) const {
    if (!(wi.z > 0.0f)) return Color(0.0f);
    if (lambert_only_) return base_ * kInvPi;
    return eval_diffuse(wo_in, wi) + eval_specular(wo_in, wi);
}

Color Bsdf::eval_diffuse(const Vec3& wo_in, const Vec3& wi) const {
    if (!(wi.z > 0.0f)) return Color(0.0f);
    if (lambert_only_) return base_ * kInvPi;
    return diffuse_weight(above_surface(wo_in).z, wi.z) * c_diff_ * kInvPi;
}

Color Bsdf::diffuse_reflected(const Vec3& wo_in, const Color& e, const Color& e5) const {
    if (lambert_only_) return base_ * kInvPi * e;
    // 1 - F(n.l) = (1 - f0)(1 - (1 - n.l)^5), and diffuse_weight divides by 1 - f0.
    const Color one(1.0f);
    return (one - schlick(f0_, above_surface(wo_in).z)) * c_diff_ * kInvPi * (e - e5);
}

Color Bsdf::eval_specular(const Vec3& wo_in, const Vec3& wi) const {
    if (!(wi.z > 0.0f) || lambert_only_) return Color(0.0f);
    const Vec3 wo = above_surface(wo_in);
    const Vec3 sum = wo + wi;
    const float len = glm::length(sum);
    if (!(len > 0.0f)) return Color(0.0f);
    const Vec3 h = sum / len;
    const float vh = std::clamp(glm::dot(wo, h), 0.0f, 1.0f);
    return schlick(f0_, vh) * (distribution(h.z) * visibility(wi.z, wo.z));
}

BsdfSample Bsdf::sample_specular(const Vec3& wo_in, Vec2 u2) const {
    BsdfSample s;
    if (lambert_only_) return s;
    const Vec3 wo = above_surface(wo_in);
    const Vec3 h = sample_visible_normal(wo, alpha_, u2);
    Vec3 wi = 2.0f * glm::dot(wo, h) * h - wo;
    if (!(wi.z > 0.0f)) return s;
    wi = glm::normalize(wi);
    const Vec3 hh = glm::normalize(wo + wi);
    const float pdf_wi = masking(wo.z) * distribution(hh.z) / (4.0f * wo.z);
    if (!(pdf_wi > 0.0f) || !std::isfinite(pdf_wi)) return s;
    s.wi = wi;
    s.pdf = pdf_wi;
    s.weight = eval_specular(wo, wi) * (wi.z / pdf_wi);
    return s;
}

float Bsdf::pdf_specular(const Vec3& wo_in, const Vec3& wi) const {
    if (!(wi.z > 0.0f) || lambert_only_) return 0.0f;
    const Vec3 wo = above_surface(wo_in);
    const Vec3 sum = wo + wi;
    const float len = glm::length(sum);
    if (!(len > 0.0f)) return 0.0f;
    const Vec3 h = sum / len;
    // As sample_specular: visible-normal density times the reflection Jacobian.
    return h.z > 0.0f ? masking(wo.z) * distribution(h.z) / (4.0f * wo.z) : 0.0f;
}

float Bsdf::pdf(const Vec3& wo_in, const Vec3& wi) const {
    if (!(wi.z > 0.0f)) return 0.0f;
    const float cosine = wi.z * kInvPi;
    if (lambert_only_) return cosine;
    const Vec3 wo = above_surface(wo_in);
    const float p = specular_probability(wo.z);
    const Vec3 sum = wo + wi;
    const float len = glm::length(sum);
    float spec = 0.0f;
    if (len > 0.0f) {
        const Vec3 h = sum / len;
        // Visible-normal density D_v(h) = G1(wo) (wo.h) D(h) / wo.z, times the reflection
        // Jacobian 1 / (4 wo.h).
        if (h.z > 0.0f) spec = masking(wo.z) * distribution(h.z) / (4.0f * wo.z);
    }
    return p * spec + (1.0f - p) * cosine;
}

BsdfSample Bsdf::sample(const Vec3& wo_in, float u_lobe, Vec2 u2) const {
    BsdfSample s;
    if (lambert_only_) {
        s.wi = cosine_hemisphere(u2);
        s.pdf = s.wi.z * kInvPi;
        s.weight = base_;  // f cos / pdf of a cosine-sampled Lambert lobe
        if (!(s.pdf > 0.0f)) s = BsdfSample{};
        return s;
    }
    const Vec3 wo = above_surface(wo_in);
    const float p = specular_probability(wo.z);
    Vec3 wi;
    if (u_lobe < p) {
        const Vec3 h = sample_visible_normal(wo, alpha_, u2);
        wi = 2.0f * glm::dot(wo, h) * h - wo;
    } else {
        wi = cosine_hemisphere(u2);
    }
    if (!(wi.z > 0.0f)) return s;
    wi = glm::normalize(wi);
    const float pdf_wi = pdf(wo, wi);
    if (!(pdf_wi > 0.0f) || !std::isfinite(pdf_wi)) return s;
    s.wi = wi;
    s.pdf = pdf_wi;
    s.weight = eval(wo, wi) * (wi.z / pdf_wi);
    return s;
}

}  // namespace pbgi
