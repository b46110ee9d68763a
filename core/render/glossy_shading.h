#pragma once
/// Shading of glossy (non-Lambertian) camera points for the PBGI renderer; Lambertian points keep
/// the irradiance path in render/renderer.cpp.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "gather/gather.h"
#include "lighting/direct.h"
#include "material/bsdf.h"
#include "raytrace/raytracer.h"
#include "render/adaptive_sampling.h"
#include "scene/scene.h"

namespace pbgi {

/// A GGX lobe narrower than a microbuffer pixel (about (pi / 2) / res radians across) cannot be
/// resolved by the microbuffer: its reflected lobe is about 2.6 alpha wide at half maximum, so
/// receivers with alpha below kSmoothAlphaPerRes / res trace their specular part instead.
constexpr float kSmoothAlphaPerRes = 0.6f;
/// Lobes up to this alpha (roughness 0.32) are traced at any microbuffer_res: with rays that grow
/// with alpha on the pixel's Sobol sequence they carry no grain, and a full gather convolved per
/// camera sample cost 10x more. examples/glossy.gltf at final (res 8; the floor, alpha 0.09, was
/// convolved), 128x128, one thread, against a 4096-spp path-traced reference: 22.4 s -> 5.4 s
/// CPU, relMSE 8.3e-4 -> 6.8e-4, worst 8x8 block 19.9% -> 9.8% (on the floor 19.9% -> 4.4%).
constexpr float kTracedAlpha = 0.1f;

/// A traced ray's hit is seen through the receiver's lobe, which blurs it, and its gather carries
/// one bounce less than the receiver's: it takes at most draft's microbuffer and cut
/// (hit_gather_options), not final's. examples/glossy.gltf, 128x128, one thread, against pbgi's
/// path tracer, the preset's own gather -> this: bounces 4 final 68.3 -> 22.1 s CPU, relMSE
/// 8.76e-4 -> 8.32e-4; preview 7.2 -> 4.5 s, 8.39e-4 -> 8.24e-4; bounces 2 final 54.3 -> 18.0 s,
/// 6.49e-4 -> 6.57e-4 (res 6 and 0.1 sr gave 34 s at bounces 4 final). Bounces 1 gathers no hit.
constexpr int kHitGatherMaxRes = 4;
constexpr float kHitGatherMinSolidAngle = 0.3f;
inline GatherOptions hit_gather_options(GatherOptions o) {
    o.microbuffer_res = std::min(o.microbuffer_res, kHitGatherMaxRes);
    o.max_solid_angle = std::max(o.max_solid_angle, kHitGatherMinSolidAngle);
    return o;
}

/// The alpha below which a receiver's specular part is traced (GlossyShading::smooth_alpha).
inline float traced_alpha(int microbuffer_res) {
    return std::max(kTracedAlpha, kSmoothAlphaPerRes / float(std::max(1, microbuffer_res)));
}

/// GGX rays a smooth receiver traces per camera sample for its specular part at the mirror end.
/// Measured on examples/glossy.gltf, 64x64, roughness-0.3 floor against the path tracer:
/// relMSE 6.7e-4 with 1 ray, 5.9e-4 with 4, 5.4e-4 with 8 at preview; 1.6e-3, 1.2e-3 (1, 4) at
/// draft; 4 costs a few percent of the render.
constexpr int kSpecularRays = 4;
/// A wider lobe sees more of the scene per ray, so one ray's variance grows with alpha: the rays
/// double each time 1 + alpha / kAlphaPerRayDoubling doubles (a power of two, so a camera
/// sample's rays are a whole Sobol net), up to kMaxSpecularRays.
constexpr int kMaxSpecularRays = 16;
constexpr float kAlphaPerRayDoubling = 0.025f;

/// Rays per camera sample for a traced lobe of GGX alpha: `base` below alpha 0.025, 2 x base
/// below 0.075, then 4 x base (at most kMaxSpecularRays unless base is larger). On
/// examples/glossy.gltf: the gold block (alpha 0.023) 4, the white block (0.04) 8, the floor
/// (0.09) 16.
inline int specular_rays_for(float alpha, int base = kSpecularRays) {
    const int doublings = int(std::log2(1.0f + std::max(0.0f, alpha) / kAlphaPerRayDoubling));
    const int rays = std::max(1, base) << std::clamp(doublings, 0, 8);
    return std::max(std::max(1, base), std::min(rays, kMaxSpecularRays));
}

/// Rays per camera sample in a pixel whose first (or only) round takes `first_round` samples:
/// specular_rays_for(alpha) x kFirstRound / first_round (rounded up to a power of two), so a pixel
/// traces at least an adaptive first round's rays. At 1 spp without adaptive sampling (the
/// defaults) 16 rays per floor pixel of examples/glossy.gltf let one ray into the tall block's
/// grazing reflection of the lamp (~1% of the lobe, 5-10x the pixel) make a firefly: 2 per frame.
inline int specular_rays_per_sample(float alpha, int first_round, int base = kSpecularRays) {
    int scale = 1;
    while (scale * std::max(1, first_round) < AdaptiveSchedule::kFirstRound) scale *= 2;
    return specular_rays_for(alpha, base) * scale;
}

/// Shading of glossy (non-Lambertian) camera points; Lambertian ones keep the irradiance path.
struct GlossyShading {
    const Scene& scene;
    const RayTracer& tracer;
    const DirectLighting& lights;
    DirectOptions direct;
    Gatherer* gatherer;  ///< null when bounces = 0
    float smooth_alpha;
    int bounces;
    int specular_rays = kSpecularRays;  ///< GGX rays per camera sample at alpha 0 (see above)
    /// Samples of a pixel's first round (AdaptiveSchedule::first_round; spp without adaptive).
    int first_round = AdaptiveSchedule::kFirstRound;
    /// Gathers the cloud one bounce back (BakedCloud::one_back) at traced rays' hits; null: the
    /// gatherer.
    Gatherer* hit_gatherer = nullptr;

    bool smooth(const Bsdf& bsdf) const { return gatherer && bsdf.alpha() < smooth_alpha; }

    /// Direct and indirect radiance towards wo (unit, world) at `hit`. Rough lobes convolve the
    /// microbuffer; smooth ones take the diffuse part from it and trace
    /// specular_rays_per_sample(alpha, first_round) low-discrepancy GGX rays for the specular part,
    /// each shaded at its hit with direct light, one of them (in turn over the samples, weighted
    /// to stay unbiased) plus a PBGI gather at bounces >= 2; no further tracing. Emitters count as
    /// direct light, by those rays and by light sampling, combined by MIS
    /// (DirectLighting::area_reflected_mis). At bounces >= 2 the gather there sees the cloud's
    /// B - 1 bounces, one more than the receiver's own gather would (the cloud holds no B - 2
    /// level), a slight excess that vanishes as B grows.
    /// `diffuse_indirect`: a smooth receiver's diffuse indirect part when the caller has it (the
    /// screen cache); otherwise it is gathered here.
    /// `sequence`: the pixel's Sobol sequence and this camera sample's index in it; ray j of
    /// sample s is point s x rays + j of its kSobolGlossy pair, so a pixel's rays over all its
    /// samples form one low-discrepancy set over the lobe.
    void shade(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf, uint32_t stream,
               const SequenceSample& sequence, GatherStats* stats, Color& l_direct,
               Color& l_indirect, const Color* diffuse_indirect = nullptr) const;

    /// Direct light reflected towards wo by a glossy surface that a traced ray met: emitters by
    /// light sampling and one GGX ray, MIS-weighted, since light points alone find a narrow
    /// lobe's highlight rarely and brightly (fireflies in a glossy receiver's reflection of it).
    Color glossy_direct(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf,
                        uint32_t stream) const;
};

}  // namespace pbgi
