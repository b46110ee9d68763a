#pragma once
/// The glTF 2.0 metallic-roughness BRDF (glTF 2.0 spec, Appendix B): Lambert diffuse plus a GGX
/// microfacet lobe with Smith height-correlated visibility and Schlick Fresnel, in the spec's
/// combined form (B.3.5, "Implementation"):
///   c_diff = base (1 - metallic),  f0 = mix(0.04, base, metallic),  alpha = roughness^2,
///   F = f0 + (1 - f0) (1 - |v.h|)^5,
///   f = (1 - F) c_diff / pi + F D(h) V(l, v),
/// except that the diffuse lobe's 1 - F(v.h) becomes (1 - F(n.v)) (1 - F(n.l)) / (1 - f0), which
/// is reciprocal and creates no energy (the spec's form reflects up to 1.15 x the incident light
/// for a smooth white dielectric; see Bsdf::diffuse_weight).
/// One place in core, used by direct lighting, the path tracer and PBGI's camera points alike.
///
/// The Lambert rule: a fully rough dielectric (metallic 0, roughness >= kDiffuseRoughness, at the
/// shading point after textures) is pure Lambert with albedo = base colour, f = base / pi exactly,
/// as classic PBGI models it; the spec's BRDF would add a dim (4%) and very wide specular lobe
/// there and take (1 - F) off the diffuse. Every other material is the full BRDF above.
///
/// Directions are in the local shading frame (z = normal); wo points to the viewer, wi to the
/// light, both away from the surface.
#include "math/vecmath.h"
#include "scene/scene.h"

namespace pbgi {

/// A dielectric at least this rough counts as diffuse (pure Lambert). At roughness 0.9 (alpha
/// 0.81) the GGX lobe is wider than the cosine lobe itself; the 4% it carries is what classic
/// PBGI leaves out.
constexpr float kDiffuseRoughness = 0.9f;
/// Smallest GGX alpha: D peaks at 1 / (pi alpha^2), which stays well inside float at 2e-3
/// (8e4), so mirror-like materials evaluate and sample without overflow (roughness ~0.045).
constexpr float kMinAlpha = 2e-3f;

/// True when the material's specular lobe matters anywhere on it: metallic > 0, roughness below
/// kDiffuseRoughness, or a metallicRoughness texture (whose texels may be either).
bool is_nondiffuse(const Material& material);

/// A sampled incident direction: wi (local, unit), its density per steradian (mixture of both
/// lobes) and weight = f(wo, wi) cos(wi) / pdf. pdf = 0 when nothing was sampled.
struct BsdfSample {
    Vec3 wi{0.0f, 0.0f, 1.0f};
    float pdf = 0.0f;
    Color weight{0.0f};
};

/// The BRDF at one shading point.
class Bsdf {
  public:
    /// From an evaluated material (textures applied).
    explicit Bsdf(const SurfaceSample& s);
    /// Directly from parameters (tests).
    Bsdf(const Color& base, float metallic, float roughness);

    /// f(wo, wi) without the cosine; 0 when wi is below the surface.
    Color eval(const Vec3& wo, const Vec3& wi) const;
    /// The diffuse and the specular (GGX) parts of eval(): eval = eval_diffuse + eval_specular.
    Color eval_diffuse(const Vec3& wo, const Vec3& wi) const;
    Color eval_specular(const Vec3& wo, const Vec3& wi) const;
    /// The diffuse part's reflected radiance towards wo (local frame) under incident light of
    /// irradiance `e` and Schlick moment `e5` (Microbuffer::schlick_moment): the integral of
    /// eval_diffuse x L cos, which diffuse_weight makes (1 - F(n.v)) c_diff / pi (e - e5).
    Color diffuse_reflected(const Vec3& wo, const Color& e, const Color& e5) const;
    /// Samples the GGX lobe alone by visible normals: weight = eval_specular cos / pdf.
    BsdfSample sample_specular(const Vec3& wo, Vec2 u2) const;
    /// Picks the GGX lobe (visible normals, Heitz 2018) or the cosine lobe with u_lobe, by an
    /// estimate of their weights, and warps u2 within it. Lambert: cosine sampling only, u_lobe
    /// unused, weight = albedo exactly.
    BsdfSample sample(const Vec3& wo, float u_lobe, Vec2 u2) const;
    /// Density (per sr) with which sample_specular() returns wi.
    float pdf_specular(const Vec3& wo, const Vec3& wi) const;
    /// Density (per sr) with which sample() returns wi: the lobe mixture.
    float pdf(const Vec3& wo, const Vec3& wi) const;

    bool lambert_only() const { return lambert_only_; }
    /// Base colour (the Lambert albedo; the albedo AOV).
    const Color& base() const { return base_; }
    const Color& diffuse_color() const { return c_diff_; }
    const Color& f0() const { return f0_; }
    float alpha() const { return alpha_; }

    /// GGX normal distribution D(h) for cos(theta_h) = nh (spec B.3.2).
    float distribution(float nh) const;
    /// Smith height-correlated visibility V = G2 / (4 |n.l| |n.v|) (spec B.3.2).
    float visibility(float nl, float nv) const;
    /// Smith masking G1 of direction with cosine nv.
    float masking(float nv) const;
    /// The diffuse lobe's Fresnel weight for cosines nv, nl (see bsdf.cpp: the one deviation
    /// from the spec's 1 - F(v.h), which creates energy at grazing angles).
    Color diffuse_weight(float nv, float nl) const;
    /// Probability of sampling the GGX lobe for outgoing cosine nv.
    float specular_probability(float nv) const;

  private:
    Color base_, c_diff_, f0_;
    float alpha_ = 1.0f;
    bool lambert_only_ = true;
};

}  // namespace pbgi
