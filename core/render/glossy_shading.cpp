#include "render/glossy_shading.h"

#include <algorithm>
#include <cmath>

#include "math/sobol.h"
#include "math/warp.h"
#include "render/sampling.h"

namespace pbgi {
namespace {

// Emitted radiance of the surface at `hit` towards the ray that met it.
Color emitted_towards(const Scene& scene, const SurfaceHit& hit) {
    const Material& mat = scene.materials[scene.triangle_material[hit.triangle]];
    if (!mat.emits() || !(hit.front_face || mat.double_sided)) return Color(0.0f);
    return evaluate_material(scene, hit.triangle, hit.uv).emission;
}

}  // namespace

Color GlossyShading::glossy_direct(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf,
                                   uint32_t stream) const {
    const Vec3 p = hit.position, n = hit.shading_normal;
    Color l = direct.punctual ? lights.punctual_reflected(p, n, wo, bsdf) : Color(0.0f);
    if (!(direct.area_lights && lights.has_area_lights())) return l;
    l += lights.area_reflected_mis(p, n, wo, bsdf, direct.samples, stream, 1);
    // The one GGX ray, for emitters only: what else it meets is the next bounce's.
    const Frame frame = Frame::from_normal(n);
    const uint32_t h = hash_u32(stream ^ 0x7FEB352Du);
    const BsdfSample s = bsdf.sample_specular(
        frame.to_local(wo), Vec2(u32_to_unit(h), u32_to_unit(hash_u32(h + 0x846CA68Bu))));
    if (!(s.pdf > 0.0f)) return l;
    const Vec3 wi = glm::normalize(frame.to_world(s.wi));
    if (!(glm::dot(hit.geometric_normal, wi) > 0.0f)) return l;
    Ray ray;
    ray.origin = tracer.spawn_point(p, hit.geometric_normal, wi);
    ray.direction = wi;
    SurfaceHit next;
    if (!tracer.intersect(ray, next)) return l;
    const Color le = emitted_towards(scene, next);
    if (!(max_component(le) > 0.0f)) return l;
    const float pdf_light = lights.emitter_pdf(next.triangle, p, next.position);
    const float light_points = float(DirectLighting::points_per_emitter(direct.samples));
    return l + power_heuristic(s.pdf, light_points * pdf_light) * s.weight * le;
}

void GlossyShading::shade(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf, uint32_t stream,
                          const SequenceSample& sequence, GatherStats* stats, Color& l_direct,
                          Color& l_indirect, const Color* diffuse_indirect) const {
    const Vec3 p = hit.position, n = hit.shading_normal;
    l_indirect = Color(0.0f);
    if (!smooth(bsdf)) {
        l_direct = lights.reflected(p, n, wo, bsdf, direct, stream);
        if (gatherer) l_indirect = gatherer->reflected(p, n, wo, bsdf, stats);
        return;
    }
    const int rays = specular_rays_per_sample(bsdf.alpha(), first_round, specular_rays);
    // Emitters by light sampling too, MIS-weighted against the traced rays below: a narrow lobe
    // finds a large emitter by its rays, a wider one a small emitter by its points, and neither
    // leaves the fireflies of one strategy alone. Punctual lights are exact.
    const bool mis = direct.area_lights && lights.has_area_lights();
    l_direct = direct.punctual ? lights.punctual_reflected(p, n, wo, bsdf) : Color(0.0f);
    if (mis) l_direct += lights.area_reflected_mis(p, n, wo, bsdf, direct.samples, stream, rays);
    const float light_points = float(DirectLighting::points_per_emitter(direct.samples));
    if (diffuse_indirect)
        l_indirect = *diffuse_indirect;
    else if (max_component(bsdf.diffuse_color()) > 0.0f)
        l_indirect = gatherer->reflected(p, n, wo, bsdf, stats, /*diffuse_only=*/true);

    const Frame frame = Frame::from_normal(n);
    const Vec3 wo_local = frame.to_local(wo);
    // The rays are points of the pixel's Owen-scrambled Sobol sequence (kSobolGlossy), so the
    // rays of all the pixel's samples, adaptive prefixes included, stratify the lobe together;
    // hashed jitter per sample left grain on the wider lobes. A gather at every hit would cost
    // `rays` gathers, so one ray carries the gathered bounces (weighted by `rays`) and every
    // ray the direct light at its hit, which is where the lobe's detail (shadows, bright walls)
    // is. The gathered ray takes the samples' rays in turn from a per-pixel offset (was: one at
    // random), so `rays` samples gather each part of the lobe once; each Owen-scrambled point
    // alone is uniform over the square, so this stays unbiased.
    const int gathered =
        bounces >= 2
            ? int((sequence.index + hash_u32(sequence.seed ^ 0x2C1B3C6Du)) % uint32_t(rays))
            : -1;
    const float inv_rays = 1.0f / float(rays);
    for (int j = 0; j < rays; ++j) {
        const Vec2 u =
            sobol_2d(sequence.index * uint32_t(rays) + uint32_t(j), sequence.seed, kSobolGlossy);
        const BsdfSample s = bsdf.sample_specular(wo_local, u);
        if (!(s.pdf > 0.0f)) continue;
        const Vec3 wi = glm::normalize(frame.to_world(s.wi));
        if (!(glm::dot(hit.geometric_normal, wi) > 0.0f)) continue;
        Ray ray;
        ray.origin = tracer.spawn_point(p, hit.geometric_normal, wi);
        ray.direction = wi;
        SurfaceHit next;
        if (!tracer.intersect(ray, next)) continue;
        const SurfaceSample mat = evaluate_material(scene, next.triangle, next.uv);
        if ((next.front_face || mat.double_sided) && max_component(mat.emission) > 0.0f) {
            float w = 1.0f;
            if (mis) {
                const float pdf_light = lights.emitter_pdf(next.triangle, p, next.position);
                w = power_heuristic(float(rays) * s.pdf, light_points * pdf_light);
            }
            l_direct += (w * inv_rays) * s.weight * mat.emission;
        }
        // A glossy surface the ray meets is seen through this receiver's lobe, which blurs it by
        // alpha anyway; so its own lobe is widened to at least that (path regularisation, as
        // Cycles' "filter glossy"; Kaplanyan and Dachsbacher 2013). A narrower one shows the
        // lamp it mirrors as a caustic that few rays find, each bright: fireflies (measured on
        // examples/glossy.gltf, floor beside the gold block: 1 to 2 per 64x64 frame, none with).
        SurfaceSample regularised = mat;
        regularised.roughness = std::max(mat.roughness, std::sqrt(bsdf.alpha()));
        const Bsdf b(regularised);
        const Vec3 back = -wi, nn = next.shading_normal;
        // The ray stands in for one microbuffer direction, so what it meets carries one bounce
        // less than the receiver: direct light only at bounces 1; a gather there adds the rest,
        // from the cloud one bounce back (B - 2), or the hit would carry B and the path B + 1.
        const uint32_t hit_stream = hash_u32(stream + 1u + uint32_t(j) * 0x68E31DA4u);
        const Color seen = b.lambert_only()
                               ? lights.reflected(next.position, nn, back, b, direct, hit_stream)
                               : glossy_direct(next, back, b, hit_stream);
        l_indirect += inv_rays * s.weight * seen;
        if (j != gathered) continue;
        Gatherer& at_hit = hit_gatherer ? *hit_gatherer : *gatherer;
        const Color more = b.lambert_only()
                               ? mat.albedo * kInvPi * at_hit.irradiance(next.position, nn, stats)
                               : at_hit.reflected(next.position, nn, back, b, stats);
        l_indirect += s.weight * more;
    }
}

}  // namespace pbgi
