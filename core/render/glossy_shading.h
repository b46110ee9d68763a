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

/// Receivers with alpha below kSmoothAlphaPerRes / res trace their specular part; rougher ones
/// convolve the microbuffer. A GGX lobe about a microbuffer pixel wide ((pi / 2) / res radians;
/// the reflected lobe is about 2.6 alpha wide at half maximum) is resolved poorly by it, and a
/// glossy receiver gathers per camera sample, so tracing is also the cheaper of the two where the
/// lobe is narrow. Measured at 64x64 against the path tracer (metal floors, bounces 1): at
/// roughness 0.3, final (res 8), floor p90 block error 8.5% convolved, 2.8% traced; at roughness
/// 0.4 and 0.5, preview (res 6), the same or lower error traced at a quarter of the render time.
/// (It was 0.6 while a single ray without MIS traced the lobe.)
constexpr float kSmoothAlphaPerRes = 2.0f;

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
    void shade(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf, uint32_t stream,
               GatherStats* stats, Color& l_direct, Color& l_indirect) const;

    /// Direct light reflected towards wo by a glossy surface that a traced ray met: emitters by
    /// light sampling and one GGX ray, MIS-weighted, since light points alone find a narrow
    /// lobe's highlight rarely and brightly (fireflies in a glossy receiver's reflection of it).
    Color glossy_direct(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf,
                        uint32_t stream) const;
};

}  // namespace pbgi
