#pragma once
/// The renderer's scene: one world-space triangle soup with per-triangle materials, punctual
/// lights and cameras. Units are radiometric: punctual intensity is radiant intensity (W/sr; glTF's
/// candela is read as W/sr with no 683 factor), directional intensity is irradiance on a
/// perpendicular surface (W/m^2), emissive is radiance (W/(m^2 sr)).
#include <cstdint>
#include <string>
#include <vector>

#include "math/vecmath.h"
#include "scene/texture.h"

namespace pbgi {

/// glTF metallic-roughness material, with emission. Textures index Scene::textures (-1 = none).
struct Material {
    std::string name;
    Color base_color{1.0f};
    int base_color_texture = -1;
    Color emissive{0.0f};  ///< emissiveFactor x KHR_materials_emissive_strength
    int emissive_texture = -1;
    float metallic = 1.0f;   ///< glTF default
    float roughness = 1.0f;  ///< glTF default
    int metallic_roughness_texture = -1;
    bool double_sided = false;

    bool emits() const { return max_component(emissive) > 0.0f; }
};

enum class LightType { Point, Spot, Directional };

/// KHR_lights_punctual light placed in world space.
struct PunctualLight {
    LightType type = LightType::Point;
    Vec3 position{0.0f};
    Vec3 direction{0.0f, 0.0f, -1.0f};  ///< direction the light travels (spot, directional)
    Color intensity{1.0f};              ///< colour x intensity
    float inner_cone = 0.0f;            ///< radians
    float outer_cone = kPi / 4.0f;      ///< radians
    float range = 0.0f;                 ///< 0 = infinite (glTF's windowing is applied when > 0)
};

/// A pinhole perspective or orthographic camera in world space.
struct Camera {
    std::string name;
    bool orthographic = false;
    Vec3 position{0.0f};
    Vec3 forward{0.0f, 0.0f, -1.0f};  ///< unit view direction
    Vec3 up{0.0f, 1.0f, 0.0f};        ///< unit, orthogonal to forward
    float yfov = 0.8f;                ///< perspective vertical field of view, radians
    float aspect = 0.0f;              ///< width/height from the file; 0 = use the image's
    float xmag = 1.0f, ymag = 1.0f;   ///< orthographic half extents
};

/// Counts and notes gathered while loading, reported to users.
struct SceneStats {
    int64_t triangles = 0;
    int64_t dropped_degenerate = 0;  ///< zero-area triangles removed
    int64_t emissive_triangles = 0;
};

/// World-space triangle soup. Vertex attributes are per corner index; every triangle has a
/// material and an area > 0.
struct Scene {
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;  ///< unit shading normals per vertex
    std::vector<Vec2> uvs;      ///< TEXCOORD_0 per vertex ((0,0) when absent)
    std::vector<glm::uvec3> triangles;
    std::vector<uint32_t> triangle_material;
    std::vector<Material> materials;
    std::vector<Texture> textures;
    std::vector<PunctualLight> lights;
    std::vector<Camera> cameras;
    std::vector<std::string> warnings;
    SceneStats stats;
    Bounds3 bounds;

    /// Recomputes bounds, emissive count and drops zero-area triangles (counted). Call after
    /// building or loading; throws InvalidScene on non-finite data or bad indices.
    void finalize();

    /// Triangle area in world units.
    float triangle_area(uint32_t tri) const;
    /// Unnormalised geometric normal (cross product of the edges; length = 2 x area).
    Vec3 triangle_cross(uint32_t tri) const;
    /// Indices of triangles whose material emits.
    std::vector<uint32_t> emissive_triangle_indices() const;

    // Building helpers, used by tests and generators.
    /// Appends a material, returns its index.
    uint32_t add_material(const Material& m);
    /// Appends a triangle (vertices in counter-clockwise order seen from its front).
    void add_triangle(const Vec3& a, const Vec3& b, const Vec3& c, uint32_t material);
    /// Appends a planar quad a-b-c-d (counter-clockwise from the front) as two triangles.
    void add_quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, uint32_t material);
};

/// Material properties evaluated at a surface point (textures applied).
struct SurfaceSample {
    Color albedo{0.0f};
    Color emission{0.0f};
    float metallic = 0.0f, roughness = 1.0f;
    bool double_sided = false;
};

/// Evaluates the material of `tri` at texture coordinate uv.
SurfaceSample evaluate_material(const Scene& scene, uint32_t tri, Vec2 uv);

}  // namespace pbgi
