#pragma once
/// Shading of glossy (non-Lambertian) camera points for the PBGI renderer; Lambertian points keep
/// the irradiance path in render/renderer.cpp.
#include <cstdint>

#include "gather/gather.h"
#include "lighting/direct.h"
#include "material/bsdf.h"
#include "raytrace/raytracer.h"
#include "scene/scene.h"

namespace pbgi {

/// A GGX lobe narrower than a microbuffer pixel (about (pi / 2) / res radians across) cannot be
/// resolved by the microbuffer: its reflected lobe is about 2.6 alpha wide at half maximum, so
/// receivers with alpha below kSmoothAlphaPerRes / res trace their specular part instead.
/// Tracing wider lobes too (2 / res) was measured: at 64x64 against the path tracer it lowers
/// the block error of area-lit metal floors (roughness 0.3 at res 8: p90 8.5% -> 2.8%) and cuts
/// the render time 4-6x (no gather per camera sample), but on the spot-lit glossy panel at 4 spp
/// the traced lobe's pixel RMS is 15% against the convolution's 4.2%: grain. So it stays here
/// until the ray count grows with the lobe.
constexpr float kSmoothAlphaPerRes = 0.6f;

/// GGX rays a smooth receiver traces per camera sample for its specular part, stratified over the
/// lobe. Measured on examples/glossy.gltf, 64x64, roughness-0.3 floor against the path tracer:
/// relMSE 6.7e-4 with 1 ray, 5.9e-4 with 4, 5.4e-4 with 8 at preview; 1.6e-3, 1.2e-3 (1, 4) at
/// draft; 4 costs a few percent of the render.
constexpr int kSpecularRays = 4;

/// Shading of glossy (non-Lambertian) camera points; Lambertian ones keep the irradiance path.
struct GlossyShading {
    const Scene& scene;
    const RayTracer& tracer;
    const DirectLighting& lights;
    DirectOptions direct;
    Gatherer* gatherer;  ///< null when bounces = 0
    float smooth_alpha;
    int bounces;
    int specular_rays = kSpecularRays;  ///< GGX rays per camera sample on smooth receivers

    bool smooth(const Bsdf& bsdf) const { return gatherer && bsdf.alpha() < smooth_alpha; }

    /// Direct and indirect radiance towards wo (unit, world) at `hit`. Rough lobes convolve the
    /// microbuffer; smooth ones take the diffuse part from it and trace `specular_rays`
    /// stratified GGX rays for the specular part, each shaded at its hit with direct light, one
    /// of them (at random, weighted to stay unbiased) plus a PBGI gather at bounces >= 2; no
    /// further tracing. Emitters count as direct light, by those rays and by light sampling,
    /// combined by MIS (DirectLighting::area_reflected_mis). At bounces >= 2 the gather there
    /// sees the cloud's B - 1 bounces, one more than the receiver's own gather would (the cloud
    /// holds no B - 2 level), a slight excess that vanishes as B grows.
    /// `diffuse_indirect`: a smooth receiver's diffuse indirect part when the caller has it (the
    /// screen cache); otherwise it is gathered here.
    void shade(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf, uint32_t stream,
               GatherStats* stats, Color& l_direct, Color& l_indirect,
               const Color* diffuse_indirect = nullptr) const;

    /// Direct light reflected towards wo by a glossy surface that a traced ray met: emitters by
    /// light sampling and one GGX ray, MIS-weighted, since light points alone find a narrow
    /// lobe's highlight rarely and brightly (fireflies in a glossy receiver's reflection of it).
    Color glossy_direct(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf,
                        uint32_t stream) const;
};

}  // namespace pbgi
