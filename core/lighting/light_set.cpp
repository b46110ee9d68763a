#include "lighting/light_set.h"

#include <algorithm>
#include <cmath>

namespace pbgi {

float spot_falloff(const PunctualLight& light, float cos_angle) {
    float cos_outer = std::cos(light.outer_cone);
    float cos_inner = std::cos(light.inner_cone);
    float scale = 1.0f / std::max(0.001f, cos_inner - cos_outer);
    float offset = -cos_outer * scale;
    float att = std::clamp(cos_angle * scale + offset, 0.0f, 1.0f);
    return att * att;
}

LightSet::LightSet(const Scene& scene, const RayTracer& tracer) : scene_(scene), tracer_(tracer) {
    for (uint32_t tri : scene.emissive_triangle_indices()) {
        const Material& m = scene.materials[scene.triangle_material[tri]];
        const glm::uvec3& t = scene.triangles[tri];
        const Vec3 cross = scene.triangle_cross(tri);
        Emitter e;
        e.triangle = tri;
        e.v0 = scene.positions[t.x];
        e.v1 = scene.positions[t.y];
        e.v2 = scene.positions[t.z];
        e.normal = glm::normalize(cross);
        e.area = 0.5f * glm::length(cross);
        e.luminance = luminance(m.emissive);
        e.double_sided = m.double_sided;
        e.textured = m.emissive_texture >= 0;
        e.radiance = m.emissive;
        emitters_.push_back(e);
    }
    // find_emitter searches by triangle (the indices come ascending; the sort only guarantees it).
    std::sort(emitters_.begin(), emitters_.end(),
              [](const Emitter& a, const Emitter& b) { return a.triangle < b.triangle; });
    for (uint32_t i = 0; i < uint32_t(emitters_.size()); ++i) {
        const double power = double(emitters_[i].area) * double(emitters_[i].luminance);
        if (!(power > 0.0)) continue;
        total_power_ += power;
        picked_.push_back(i);
        cdf_.push_back(total_power_);
    }
    if (!(total_power_ > 0.0) || !std::isfinite(total_power_)) {
        picked_.clear();
        cdf_.clear();
    }
}

const Emitter* LightSet::find_emitter(uint32_t triangle) const {
    const auto it = std::lower_bound(emitters_.begin(), emitters_.end(), triangle,
                                     [](const Emitter& e, uint32_t t) { return e.triangle < t; });
    return it == emitters_.end() || it->triangle != triangle ? nullptr : &*it;
}

const Emitter& LightSet::pick_emitter(double fraction) const {
    const double target = fraction * total_power_;
    size_t k = size_t(std::upper_bound(cdf_.begin(), cdf_.end(), target) - cdf_.begin());
    k = std::min(k, picked_.size() - 1);
    return emitters_[picked_[k]];
}

float LightSet::pick_pdf_area(uint32_t triangle) const {
    const Material& m = scene_.materials[scene_.triangle_material[triangle]];
    return float(double(luminance(m.emissive)) / total_power_);
}

Color LightSet::emission_at(const Emitter& e, float b0, float b1, float b2) const {
    if (!e.textured) return e.radiance;
    const glm::uvec3& t = scene_.triangles[e.triangle];
    const Vec2 uv = b0 * scene_.uvs[t.x] + b1 * scene_.uvs[t.y] + b2 * scene_.uvs[t.z];
    return evaluate_material(scene_, e.triangle, uv).emission;
}

}  // namespace pbgi
