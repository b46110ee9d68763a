#pragma once
/// The scene's light sources, built once per prepared scene: its emissive triangles (with a power
/// distribution to pick one from) and its KHR_lights_punctual lights, and the one evaluation of
/// each that direct lighting, the path tracer and the glossy cloud share.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "raytrace/raytracer.h"
#include "scene/scene.h"

namespace pbgi {

/// One emissive triangle as the lights see it.
struct Emitter {
    uint32_t triangle;
    Vec3 v0, v1, v2;
    Vec3 normal;  ///< unit front normal
    float area;
    float luminance;  ///< of `radiance`
    bool double_sided;
    bool textured;
    Color radiance;  ///< constant part (emissive factor x strength)
};

/// A punctual light that reaches a receiver unshadowed.
struct PunctualArrival {
    const PunctualLight* light;
    Vec3 l;             ///< unit direction from the receiver to the light
    float cos_r;        ///< receiver normal . l, > 0
    float attenuation;  ///< 1/d^2 x range window x spot cone; 1 for a directional light

    /// Irradiance on the receiver: intensity x (cos x attenuation).
    Color irradiance() const { return light->intensity * (cos_r * attenuation); }
    /// Irradiance on a surface facing the light: intensity x attenuation.
    Color normal_irradiance() const { return light->intensity * attenuation; }
};

/// glTF KHR_lights_punctual spot falloff for the angle whose cosine is `cos_angle`.
float spot_falloff(const PunctualLight& light, float cos_angle);

/// Emitters and punctual lights of one scene. Immutable after construction; holds references to
/// the scene and its ray tracer (both must outlive it).
class LightSet {
  public:
    LightSet(const Scene& scene, const RayTracer& tracer);

    const Scene& scene() const { return scene_; }
    const RayTracer& tracer() const { return tracer_; }

    /// Every emissive triangle, sorted by triangle index.
    const std::vector<Emitter>& emitters() const { return emitters_; }
    /// The emitter of triangle `triangle`, or nullptr when it does not emit.
    const Emitter* find_emitter(uint32_t triangle) const;

    /// Calls visit(PunctualArrival) for each punctual light that lights p on the side of unit
    /// normal n and is not shadowed (one shadow ray each).
    template <class Visit>
    void visit_punctual(const Vec3& p, const Vec3& n, Visit visit) const;

    /// True when some emitter has power (area x luminance) to pick by.
    bool can_pick_emitter() const { return !picked_.empty(); }
    /// Emitters with power, the ones pick_emitter chooses among.
    size_t pickable_emitters() const { return picked_.size(); }
    /// Total power (sum of area x luminance) of the pickable emitters.
    double total_power() const { return total_power_; }
    /// The emitter whose share of the cumulative power holds `fraction` (in [0, 1)) of the total:
    /// emitters picked with probability proportional to power. Needs can_pick_emitter().
    const Emitter& pick_emitter(double fraction) const;
    /// Area density of a point found by pick_emitter plus a uniform point on the triangle:
    /// luminance(emissive factor of `triangle`'s material) / total power, whatever its area.
    float pick_pdf_area(uint32_t triangle) const;

    /// The point with barycentrics (b0, b1, b2) on emitter e.
    static Vec3 point_on(const Emitter& e, float b0, float b1, float b2) {
        return b0 * e.v0 + b1 * e.v1 + b2 * e.v2;
    }
    /// Emitted radiance of emitter e at barycentrics (b0, b1, b2): its texture when it has one.
    Color emission_at(const Emitter& e, float b0, float b1, float b2) const;

  private:
    const Scene& scene_;
    const RayTracer& tracer_;
    std::vector<Emitter> emitters_;  ///< sorted by triangle
    std::vector<uint32_t> picked_;   ///< indices into emitters_ of those with power
    std::vector<double> cdf_;        ///< running power over picked_
    double total_power_ = 0.0;
};

template <class Visit>
void LightSet::visit_punctual(const Vec3& p, const Vec3& n, Visit visit) const {
    for (const PunctualLight& light : scene_.lights) {
        if (light.type == LightType::Directional) {
            const Vec3 l = -light.direction;
            const float cos_r = glm::dot(n, l);
            if (cos_r <= 0.0f) continue;
            // Shadow ray to a point beyond the scene's bounds.
            const float far =
                2.0f * scene_.bounds.diagonal() + glm::length(p - scene_.bounds.center());
            if (tracer_.occluded(p, n, p + far * l)) continue;
            visit(PunctualArrival{&light, l, cos_r, 1.0f});
            continue;
        }
        const Vec3 d = light.position - p;
        const float dist2 = glm::dot(d, d);
        if (!(dist2 > 0.0f)) continue;
        const float dist = std::sqrt(dist2);
        const Vec3 l = d / dist;
        const float cos_r = glm::dot(n, l);
        if (cos_r <= 0.0f) continue;
        float att = 1.0f / dist2;
        if (light.range > 0.0f) {
            const float r = dist / light.range;
            att *= std::clamp(1.0f - r * r * r * r, 0.0f, 1.0f);
        }
        if (light.type == LightType::Spot)
            att *= spot_falloff(light, glm::dot(light.direction, -l));
        if (att <= 0.0f) continue;
        if (tracer_.occluded(p, n, light.position)) continue;
        visit(PunctualArrival{&light, l, cos_r, att});
    }
}

}  // namespace pbgi
