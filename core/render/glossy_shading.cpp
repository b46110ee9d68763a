#include "render/glossy_shading.h"

#include "math/warp.h"
#include "render/sampling.h"

namespace pbgi {

void GlossyShading::shade(const SurfaceHit& hit, const Vec3& wo, const Bsdf& bsdf, uint32_t stream,
                          GatherStats* stats, Color& l_direct, Color& l_indirect) const {
    const Vec3 p = hit.position, n = hit.shading_normal;
    const bool traced = smooth(bsdf);
    DirectOptions d = direct;
    d.area_specular = !traced;
    l_direct = lights.reflected(p, n, wo, bsdf, d, stream);
    l_indirect = Color(0.0f);
    if (!gatherer) return;
    if (!traced) {
        l_indirect = gatherer->reflected(p, n, wo, bsdf, stats);
        return;
    }
    if (max_component(bsdf.diffuse_color()) > 0.0f)
        l_indirect = gatherer->reflected(p, n, wo, bsdf, stats, /*diffuse_only=*/true);
    const Frame frame = Frame::from_normal(n);
    const uint32_t h = hash_u32(stream ^ 0x5BD1E995u);
    const Vec2 u(u32_to_unit(h), u32_to_unit(hash_u32(h + 0x27D4EB2Fu)));
    const BsdfSample s = bsdf.sample_specular(frame.to_local(wo), u);
    if (!(s.pdf > 0.0f)) return;
    const Vec3 wi = glm::normalize(frame.to_world(s.wi));
    if (!(glm::dot(hit.geometric_normal, wi) > 0.0f)) return;
    Ray ray;
    ray.origin = tracer.spawn_point(p, hit.geometric_normal, wi);
    ray.direction = wi;
    SurfaceHit next;
    if (!tracer.intersect(ray, next)) return;
    const SurfaceSample m = evaluate_material(scene, next.triangle, next.uv);
    if (next.front_face || m.double_sided) l_direct += s.weight * m.emission;
    const Bsdf b(m);
    const Vec3 back = -wi, nn = next.shading_normal;
    Color seen = lights.reflected(next.position, nn, back, b, direct, hash_u32(stream + 1u));
    // The ray stands in for one microbuffer direction, so what it meets carries one bounce
    // less than the receiver: direct light only at bounces 1; a gather there adds the rest.
    if (bounces < 2) {
        l_indirect += s.weight * seen;
        return;
    }
    if (b.lambert_only())
        seen += m.albedo * kInvPi * gatherer->irradiance(next.position, nn, stats);
    else
        seen += gatherer->reflected(next.position, nn, back, b, stats);
    l_indirect += s.weight * seen;
}

}  // namespace pbgi
