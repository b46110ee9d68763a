#pragma once
/// Scene building from a parsed (and so far unchecked) tinygltf model, the loader's second half:
/// every index and value is checked as it is used. One class, defined by part: the asset and
/// extensions here and in gltf_scene_builder.cpp, materials and textures in gltf_materials.cpp,
/// the node hierarchy and meshes in gltf_nodes.cpp, cameras and lights in gltf_lights_cameras.cpp.
#include <tiny_gltf.h>

#include <cstdint>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "scene/gltf_loader.h"
#include "scene/scene.h"

namespace pbgi::gltf {

/// `array[i]`, the loader's name for an element in messages.
std::string indexed(const std::string& array, int64_t i);
/// `s` cut to n characters: tinygltf quotes whole URIs, data URIs included, in its messages.
std::string clip(const std::string& s, size_t n = 200);
/// True when every number is finite.
bool finite_all(const std::vector<double>& v);
/// The number in `obj[key]`, or `fallback` when obj has no such key; throws when it is no number.
double extension_number(const tinygltf::Value& obj, const std::string& key, double fallback,
                        const std::string& where);

/// Local geometry of one primitive, read once and shared by every node that instances it.
struct Geometry {
    bool skipped = false;
    std::vector<Vec3> positions, normals;
    std::vector<Vec2> uvs;
    std::vector<uint32_t> indices;
};

/// Converts one tinygltf model to a Scene (before Scene::finalize). Throws InvalidScene.
class SceneBuilder {
  public:
    SceneBuilder(const tinygltf::Model& model, const LoadLimits& limits)
        : model_(model), limits_(limits), max_vertices_(3 * limits.max_triangles) {}

    /// Checks the model and converts it: materials, then the default scene's nodes (meshes,
    /// cameras and lights, the latter two in node order).
    Scene build();

  private:
    void warn(const std::string& s) { scene_.warnings.push_back(s); }

    // Asset and extensions (gltf_scene_builder.cpp)
    void check_asset();
    void check_extensions();

    // Materials and textures (gltf_materials.cpp)
    /// An image without pixels here failed to load as an external file (refused or missing).
    void check_image(int i);
    int texture_for(const tinygltf::TextureInfo& info, bool srgb, const std::string& where);
    Material convert_material(int i);
    uint32_t default_material();

    // Nodes and meshes (gltf_nodes.cpp)
    /// Children in range, one parent each, no cycles (glTF 2.0: nodes form disjoint trees).
    void check_hierarchy();
    std::vector<int> scene_roots();
    glm::dmat4 local_transform(const tinygltf::Node& n, const std::string& where);
    void visit(int index, const glm::dmat4& parent, int depth);
    const Geometry& geometry(int mesh, int prim);
    void add_mesh_instance(int mesh, const glm::dmat4& world, const std::string& node_where);

    // Cameras and lights (gltf_lights_cameras.cpp)
    /// Camera and light frames: position from the translation, -Z forward, +Y up.
    static glm::dvec3 world_axis(const glm::dmat4& world, const glm::dvec3& axis);
    void add_camera(int node, const tinygltf::Node& n, const glm::dmat4& world,
                    const std::string& node_where);
    void add_light(int node, const tinygltf::Value& ext, const glm::dmat4& world,
                   const std::string& node_where);

    const tinygltf::Model& model_;
    const LoadLimits& limits_;
    const uint64_t max_vertices_;
    Scene scene_;
    std::vector<int> parent_;
    std::map<std::tuple<int, bool, int, int>, int> texture_cache_;
    std::map<std::pair<int, int>, Geometry> geometry_cache_;
    std::vector<std::pair<int, Camera>> cameras_;
    std::vector<std::pair<int, PunctualLight>> lights_;
    int default_material_ = -1;
};

}  // namespace pbgi::gltf
