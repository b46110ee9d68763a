#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "scene/gltf_accessor.h"
#include "scene/gltf_scene_builder.h"
#include "util/error.h"

namespace pbgi::gltf {

// Children in range, one parent each, no cycles (glTF 2.0: nodes form disjoint trees).
void SceneBuilder::check_hierarchy() {
    const size_t n = model_.nodes.size();
    parent_.assign(n, -1);
    for (size_t i = 0; i < n; ++i) {
        for (int c : model_.nodes[i].children) {
            const std::string where = indexed("nodes", int64_t(i)) + ".children";
            if (c < 0 || size_t(c) >= n)
                throw InvalidScene(where, "node " + std::to_string(c) + " past the " +
                                              std::to_string(n) + " nodes");
            if (size_t(c) == i) throw InvalidScene(where, "node is its own child (cycle)");
            if (parent_[size_t(c)] >= 0)
                throw InvalidScene(where, "node " + std::to_string(c) +
                                              " already has parent nodes[" +
                                              std::to_string(parent_[size_t(c)]) + "]");
            parent_[size_t(c)] = int(i);
        }
    }
    // With one parent per node the parent links form a functional graph; walk each chain
    // once, stamping it, so a cycle shows up as meeting the current stamp again.
    std::vector<int64_t> stamp(n, -1);
    for (size_t i = 0; i < n; ++i) {
        int64_t cur = int64_t(i);
        while (cur >= 0 && stamp[size_t(cur)] < 0) {
            stamp[size_t(cur)] = int64_t(i);
            cur = parent_[size_t(cur)];
        }
        if (cur >= 0 && stamp[size_t(cur)] == int64_t(i))
            throw InvalidScene(indexed("nodes", cur), "cycle in the node hierarchy");
    }
}

std::vector<int> SceneBuilder::scene_roots() {
    std::vector<int> roots;
    if (model_.scenes.empty()) {
        for (size_t i = 0; i < model_.nodes.size(); ++i)
            if (parent_[i] < 0) roots.push_back(int(i));
        if (!roots.empty()) warn("scenes: none defined; all root nodes are used");
        return roots;
    }
    int s = model_.defaultScene;
    if (s >= 0 && size_t(s) >= model_.scenes.size())
        throw InvalidScene("scene", "scene " + std::to_string(s) + " past the " +
                                        std::to_string(model_.scenes.size()) + " scenes");
    if (s < 0) s = 0;
    const std::string where = indexed("scenes", s) + ".nodes";
    for (int r : model_.scenes[size_t(s)].nodes) {
        if (r < 0 || size_t(r) >= model_.nodes.size())
            throw InvalidScene(where, "node " + std::to_string(r) + " past the " +
                                          std::to_string(model_.nodes.size()) + " nodes");
        if (parent_[size_t(r)] >= 0)
            throw InvalidScene(where, "node " + std::to_string(r) + " is a child of nodes[" +
                                          std::to_string(parent_[size_t(r)]) + "], not a root");
        if (std::count(roots.begin(), roots.end(), r))
            throw InvalidScene(where, "node " + std::to_string(r) + " is listed twice");
        roots.push_back(r);
    }
    return roots;
}

glm::dmat4 SceneBuilder::local_transform(const tinygltf::Node& n, const std::string& where) {
    if (!n.matrix.empty()) {
        if (n.matrix.size() != 16 || !finite_all(n.matrix))
            throw InvalidScene(where + ".matrix", "needs 16 finite numbers");
        return glm::make_mat4(n.matrix.data());  // both column-major
    }
    glm::dmat4 t(1.0), r(1.0), s(1.0);
    if (!n.translation.empty()) {
        if (n.translation.size() != 3 || !finite_all(n.translation))
            throw InvalidScene(where + ".translation", "needs 3 finite numbers");
        t = glm::translate(glm::dmat4(1.0), glm::make_vec3(n.translation.data()));
    }
    if (!n.rotation.empty()) {
        if (n.rotation.size() != 4 || !finite_all(n.rotation))
            throw InvalidScene(where + ".rotation", "needs 4 finite numbers");
        glm::dquat q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
        double len = glm::length(q);
        if (!(len > 1e-12)) throw InvalidScene(where + ".rotation", "zero quaternion");
        r = glm::mat4_cast(q / len);
    }
    if (!n.scale.empty()) {
        if (n.scale.size() != 3 || !finite_all(n.scale))
            throw InvalidScene(where + ".scale", "needs 3 finite numbers");
        s = glm::scale(glm::dmat4(1.0), glm::make_vec3(n.scale.data()));
    }
    return t * r * s;
}

void SceneBuilder::visit(int index, const glm::dmat4& parent, int depth) {
    const std::string where = indexed("nodes", index);
    if (depth > limits_.max_node_depth)
        throw InvalidScene(where, "node hierarchy deeper than " +
                                      std::to_string(limits_.max_node_depth) + " levels");
    const tinygltf::Node& n = model_.nodes[size_t(index)];
    const glm::dmat4 world = parent * local_transform(n, where);
    for (int i = 0; i < 16; ++i)
        if (!std::isfinite(glm::value_ptr(world)[i]))
            throw InvalidScene(where, "world transform overflows to Inf");
    if (n.mesh >= 0) add_mesh_instance(n.mesh, world, where);
    if (n.camera >= 0) add_camera(index, n, world, where);
    auto ext = n.extensions.find("KHR_lights_punctual");
    if (ext != n.extensions.end()) add_light(index, ext->second, world, where);
    for (int c : n.children) visit(c, world, depth + 1);
}

const Geometry& SceneBuilder::geometry(int mesh, int prim) {
    auto key = std::make_pair(mesh, prim);
    auto it = geometry_cache_.find(key);
    if (it != geometry_cache_.end()) return it->second;
    Geometry& g = geometry_cache_[key];
    const tinygltf::Primitive& p = model_.meshes[size_t(mesh)].primitives[size_t(prim)];
    const std::string where = indexed("meshes", mesh) + indexed(".primitives", prim);
    if (p.mode != -1 && p.mode != TINYGLTF_MODE_TRIANGLES) {
        warn(where + ": mode " + std::to_string(p.mode) +
             " skipped (only triangles, mode 4, are supported)");
        g.skipped = true;
        return g;
    }
    auto attribute = [&](const char* name) {
        auto a = p.attributes.find(name);
        return a == p.attributes.end() ? -1 : a->second;
    };
    const std::string aw = where + ".attributes";
    const int pos_acc = attribute("POSITION");
    if (pos_acc < 0) throw InvalidScene(aw, "no POSITION");
    std::vector<float> pos = read_float_accessor(
        model_, pos_acc, {"POSITION", TINYGLTF_TYPE_VEC3, false}, max_vertices_, aw + ".POSITION");
    const size_t nv = pos.size() / 3;
    g.positions.resize(nv);
    for (size_t i = 0; i < nv; ++i)
        g.positions[i] = Vec3(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);

    auto check_count = [&](const std::string& name, size_t count) {
        if (count != nv)
            throw InvalidScene(aw + "." + name, "count " + std::to_string(count) +
                                                    " differs from POSITION's " +
                                                    std::to_string(nv));
    };
    if (int acc = attribute("NORMAL"); acc >= 0) {
        std::vector<float> nrm = read_float_accessor(
            model_, acc, {"NORMAL", TINYGLTF_TYPE_VEC3, false}, max_vertices_, aw + ".NORMAL");
        check_count("NORMAL", nrm.size() / 3);
        g.normals.resize(nv);
        for (size_t i = 0; i < nv; ++i)
            g.normals[i] = Vec3(nrm[3 * i], nrm[3 * i + 1], nrm[3 * i + 2]);
    }
    g.uvs.assign(nv, Vec2(0.0f));
    if (int acc = attribute("TEXCOORD_0"); acc >= 0) {
        std::vector<float> uv =
            read_float_accessor(model_, acc, {"TEXCOORD_0", TINYGLTF_TYPE_VEC2, true},
                                max_vertices_, aw + ".TEXCOORD_0");
        check_count("TEXCOORD_0", uv.size() / 2);
        for (size_t i = 0; i < nv; ++i) g.uvs[i] = Vec2(uv[2 * i], uv[2 * i + 1]);
    }

    if (p.indices >= 0) {
        const std::string iw = where + ".indices";
        g.indices = read_index_accessor(model_, p.indices, max_vertices_, iw);
        if (g.indices.size() % 3 != 0)
            throw InvalidScene(
                iw, "count " + std::to_string(g.indices.size()) + " is not a multiple of 3");
        for (uint32_t i : g.indices)
            if (i >= nv)
                throw InvalidScene(
                    iw, "index " + std::to_string(i) + " past " + std::to_string(nv) + " vertices");
    } else {
        if (nv % 3 != 0)
            throw InvalidScene(aw + ".POSITION", "count " + std::to_string(nv) +
                                                     " is not a multiple of 3 (no indices)");
        g.indices.resize(nv);
        for (size_t i = 0; i < nv; ++i) g.indices[i] = uint32_t(i);
    }

    if (g.normals.empty()) {
        // Area-weighted vertex normals: the edge cross product's length is twice the area.
        g.normals.assign(nv, Vec3(0.0f));
        for (size_t t = 0; t + 2 < g.indices.size(); t += 3) {
            const uint32_t a = g.indices[t], b = g.indices[t + 1], c = g.indices[t + 2];
            Vec3 n = glm::cross(g.positions[b] - g.positions[a], g.positions[c] - g.positions[a]);
            g.normals[a] += n;
            g.normals[b] += n;
            g.normals[c] += n;
        }
    }
    return g;
}

void SceneBuilder::add_mesh_instance(int mesh, const glm::dmat4& world,
                                     const std::string& node_where) {
    if (size_t(mesh) >= model_.meshes.size())
        throw InvalidScene(node_where + ".mesh", "mesh " + std::to_string(mesh) + " past the " +
                                                     std::to_string(model_.meshes.size()) +
                                                     " meshes");
    const glm::dmat3 linear(world);
    const double det = glm::determinant(linear);
    // Normals transform by the inverse transpose; a mirroring transform (det < 0) also turns
    // the winding around, so the triangles are flipped to keep fronts consistent.
    const glm::dmat3 normal_matrix =
        std::abs(det) > 0.0 ? glm::transpose(glm::inverse(linear)) : glm::dmat3(1.0);
    const bool flip = det < 0.0;
    const auto& prims = model_.meshes[size_t(mesh)].primitives;
    for (size_t p = 0; p < prims.size(); ++p) {
        const std::string where = indexed("meshes", mesh) + indexed(".primitives", int64_t(p));
        const Geometry& g = geometry(mesh, int(p));
        if (g.skipped) continue;
        uint32_t material;
        if (prims[p].material < 0) {
            material = default_material();
        } else if (size_t(prims[p].material) >= model_.materials.size()) {
            throw InvalidScene(where + ".material",
                               "material " + std::to_string(prims[p].material) + " past the " +
                                   std::to_string(model_.materials.size()) + " materials");
        } else {
            material = uint32_t(prims[p].material);
        }
        const uint64_t ntri = g.indices.size() / 3;
        if (scene_.triangles.size() + ntri > limits_.max_triangles)
            throw InvalidScene(node_where, "more than " + std::to_string(limits_.max_triangles) +
                                               " triangles after instancing");
        if (scene_.positions.size() + g.positions.size() > max_vertices_)
            throw InvalidScene(node_where, "more than " + std::to_string(max_vertices_) +
                                               " vertices after instancing");
        const uint32_t base = uint32_t(scene_.positions.size());
        for (size_t i = 0; i < g.positions.size(); ++i) {
            scene_.positions.push_back(Vec3(world * glm::dvec4(glm::dvec3(g.positions[i]), 1.0)));
            glm::dvec3 n = normal_matrix * glm::dvec3(g.normals[i]);
            double len = glm::length(n);
            scene_.normals.push_back(len > 0.0 && std::isfinite(len) ? Vec3(n / len) : Vec3(0.0f));
            scene_.uvs.push_back(g.uvs[i]);
        }
        for (size_t t = 0; t < ntri; ++t) {
            glm::uvec3 tri(base + g.indices[3 * t], base + g.indices[3 * t + 1],
                           base + g.indices[3 * t + 2]);
            if (flip) std::swap(tri.y, tri.z);
            scene_.triangles.push_back(tri);
            scene_.triangle_material.push_back(material);
        }
    }
}

}  // namespace pbgi::gltf
