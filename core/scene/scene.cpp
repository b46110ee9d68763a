#include "scene/scene.h"

#include <cmath>
#include <string>

#include "util/error.h"

namespace pbgi {
namespace {
constexpr float kMaxEmission = 1e30f;
}  // namespace

Vec3 Scene::triangle_cross(uint32_t tri) const {
    const glm::uvec3& t = triangles[tri];
    return glm::cross(positions[t.y] - positions[t.x], positions[t.z] - positions[t.x]);
}

float Scene::triangle_area(uint32_t tri) const { return 0.5f * glm::length(triangle_cross(tri)); }

std::vector<uint32_t> Scene::emissive_triangle_indices() const {
    std::vector<uint32_t> out;
    for (uint32_t i = 0; i < triangles.size(); ++i)
        if (materials[triangle_material[i]].emits()) out.push_back(i);
    return out;
}

void Scene::finalize() {
    const size_t nv = positions.size();
    if (normals.size() != nv || uvs.size() != nv)
        throw InvalidScene("scene", "vertex attribute arrays differ in length");
    if (triangle_material.size() != triangles.size())
        throw InvalidScene("scene", "triangle material array differs in length");
    for (size_t i = 0; i < nv; ++i) {
        if (!all_finite(positions[i]))
            throw InvalidScene("vertices[" + std::to_string(i) + "]", "position is NaN or Inf");
        // Embree drops primitives beyond ~1.8e18; refuse them rather than render holes.
        if (glm::length(positions[i]) > 1e18f)
            throw InvalidScene("vertices[" + std::to_string(i) + "]", "position beyond 1e18");
    }
    for (size_t m = 0; m < materials.size(); ++m) {
        const Material& mat = materials[m];
        if (!all_finite(mat.base_color) || !all_finite(mat.emissive) ||
            !std::isfinite(mat.metallic) || !std::isfinite(mat.roughness))
            throw InvalidScene("materials[" + std::to_string(m) + "]", "NaN or Inf factor");
        if (mat.emissive.x < 0 || mat.emissive.y < 0 || mat.emissive.z < 0)
            throw InvalidScene("materials[" + std::to_string(m) + "]", "negative emission");
        // Radiance x area x bounce sums must stay finite in float.
        if (max_component(mat.emissive) > kMaxEmission)
            throw InvalidScene("materials[" + std::to_string(m) + "]",
                               "emission above 1e30 W/(m^2 sr) would overflow the renderer's sums");
    }
    std::vector<glm::uvec3> kept;
    std::vector<uint32_t> kept_material;
    kept.reserve(triangles.size());
    kept_material.reserve(triangles.size());
    int64_t dropped = 0;
    for (size_t i = 0; i < triangles.size(); ++i) {
        const glm::uvec3& t = triangles[i];
        if (t.x >= nv || t.y >= nv || t.z >= nv)
            throw InvalidScene("triangles[" + std::to_string(i) + "]",
                               "index past " + std::to_string(nv) + " vertices");
        if (triangle_material[i] >= materials.size())
            throw InvalidScene("triangles[" + std::to_string(i) + "]", "material out of range");
        Vec3 c = glm::cross(positions[t.y] - positions[t.x], positions[t.z] - positions[t.x]);
        float area2 = glm::length(c);
        if (!(area2 > 0.0f) || !std::isfinite(area2)) {
            ++dropped;
            continue;
        }
        kept.push_back(t);
        kept_material.push_back(triangle_material[i]);
    }
    triangles.swap(kept);
    triangle_material.swap(kept_material);
    stats.dropped_degenerate += dropped;
    stats.triangles = int64_t(triangles.size());
    stats.emissive_triangles = 0;
    bounds = Bounds3{};
    for (size_t i = 0; i < triangles.size(); ++i) {
        for (int k = 0; k < 3; ++k) bounds.expand(positions[triangles[i][k]]);
        if (materials[triangle_material[i]].emits()) ++stats.emissive_triangles;
    }
    for (auto& n : normals) {
        float len = glm::length(n);
        n = (len > 0.0f && std::isfinite(len)) ? n / len : Vec3(0.0f, 0.0f, 1.0f);
    }
}

uint32_t Scene::add_material(const Material& m) {
    materials.push_back(m);
    return uint32_t(materials.size() - 1);
}

void Scene::add_triangle(const Vec3& a, const Vec3& b, const Vec3& c, uint32_t material) {
    Vec3 n = glm::cross(b - a, c - a);
    float len = glm::length(n);
    n = len > 0.0f ? n / len : Vec3(0, 0, 1);
    uint32_t base = uint32_t(positions.size());
    for (const Vec3& p : {a, b, c}) {
        positions.push_back(p);
        normals.push_back(n);
        uvs.push_back(Vec2(0.0f));
    }
    triangles.push_back(glm::uvec3(base, base + 1, base + 2));
    triangle_material.push_back(material);
}

void Scene::add_quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d,
                     uint32_t material) {
    add_triangle(a, b, c, material);
    add_triangle(a, c, d, material);
}

SurfaceSample evaluate_material(const Scene& scene, uint32_t tri, Vec2 uv) {
    const Material& m = scene.materials[scene.triangle_material[tri]];
    SurfaceSample s;
    s.albedo = m.base_color;
    if (m.base_color_texture >= 0)
        s.albedo *= Vec3(scene.textures[m.base_color_texture].sample(uv));
    s.emission = m.emissive;
    if (m.emissive_texture >= 0 && m.emits())
        s.emission *= Vec3(scene.textures[m.emissive_texture].sample(uv));
    s.metallic = m.metallic;
    s.roughness = m.roughness;
    if (m.metallic_roughness_texture >= 0) {
        // glTF: roughness in G, metallic in B.
        Vec4 mr = scene.textures[m.metallic_roughness_texture].sample(uv);
        s.roughness *= mr.y;
        s.metallic *= mr.z;
    }
    s.albedo = glm::clamp(s.albedo, Vec3(0.0f), Vec3(1.0f));
    s.double_sided = m.double_sided;
    return s;
}

}  // namespace pbgi
