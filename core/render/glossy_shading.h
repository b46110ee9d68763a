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
constexpr float kSmoothAlphaPerRes = 0.6f;

/// Shading of glossy (non-Lambertian) camera points; Lambertian ones keep the irradiance path.
struct GlossyShading {
    const Scene& scene;
    const RayTracer& tracer;
    const DirectLighting& lights;
    DirectOptions direct;
    Gatherer* gatherer;  ///< null when bounces = 0
    float smooth_alpha;
    int bounces;

    bool smooth(const Bsdf& bsdf) const { return gatherer && bsdf.alpha() < smooth_alpha; }

    /// Direct and indirect radiance towards wo (unit, world) at `hit`. Rough lobes convolve the
    /// microbuffer; smooth ones take the diffuse part from it and trace one GGX-sampled ray for
    /// the specular part, shaded there with direct light plus (bounces >= 2) a PBGI gather, no
    /// further tracing; emitters met by that ray count as direct light. At bounces >= 2 the
    /// gather there sees the cloud's B - 1 bounces, one more than the receiver's own gather
    /// would (the cloud holds no B - 2 level), a slight excess that vanishes as B grows.
    void shade(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf, uint32_t stream,
               GatherStats* stats, Color& l_direct, Color& l_indirect) const;
};

}  // namespace pbgi
