#include <algorithm>
#include <cmath>

#include "scene/gltf_scene_builder.h"
#include "util/error.h"

namespace pbgi::gltf {

// Camera and light frames: position from the translation, -Z forward, +Y up.
glm::dvec3 SceneBuilder::world_axis(const glm::dmat4& world, const glm::dvec3& axis) {
    return glm::dvec3(world * glm::dvec4(axis, 0.0));
}

void SceneBuilder::add_camera(int node, const tinygltf::Node& n, const glm::dmat4& world,
                              const std::string& node_where) {
    if (size_t(n.camera) >= model_.cameras.size())
        throw InvalidScene(node_where + ".camera",
                           "camera " + std::to_string(n.camera) + " past the " +
                               std::to_string(model_.cameras.size()) + " cameras");
    const tinygltf::Camera& c = model_.cameras[size_t(n.camera)];
    const std::string cw = indexed("cameras", n.camera);
    Camera out;
    out.name = !c.name.empty() ? c.name : n.name;
    glm::dvec3 fwd = world_axis(world, {0, 0, -1});
    glm::dvec3 up = world_axis(world, {0, 1, 0});
    double fl = glm::length(fwd);
    if (!(fl > 1e-12)) throw InvalidScene(node_where, "camera transform is degenerate");
    fwd /= fl;
    up -= glm::dot(up, fwd) * fwd;
    double ul = glm::length(up);
    if (!(ul > 1e-12)) throw InvalidScene(node_where, "camera transform is degenerate");
    out.position = Vec3(world[3]);
    out.forward = Vec3(fwd);
    out.up = Vec3(up / ul);
    if (c.type == "perspective") {
        const auto& p = c.perspective;
        if (!std::isfinite(p.yfov) || p.yfov <= 0 || p.yfov >= kPi)
            throw InvalidScene(cw + ".perspective.yfov", "not in (0, pi)");
        if (!std::isfinite(p.aspectRatio) || p.aspectRatio < 0)
            throw InvalidScene(cw + ".perspective.aspectRatio", "not a positive number");
        out.yfov = float(p.yfov);
        out.aspect = float(p.aspectRatio);
    } else {
        const auto& o = c.orthographic;
        if (!std::isfinite(o.xmag) || !std::isfinite(o.ymag) || o.xmag == 0 || o.ymag == 0)
            throw InvalidScene(cw + ".orthographic", "xmag and ymag must be finite, not 0");
        out.orthographic = true;
        out.xmag = float(std::abs(o.xmag));
        out.ymag = float(std::abs(o.ymag));
    }
    cameras_.emplace_back(node, out);
}

void SceneBuilder::add_light(int node, const tinygltf::Value& ext, const glm::dmat4& world,
                             const std::string& node_where) {
    const std::string ew = node_where + ".extensions.KHR_lights_punctual";
    if (!ext.IsObject() || !ext.Has("light")) throw InvalidScene(ew, "no light index");
    double li = extension_number(ext, "light", -1, ew);
    if (li != std::floor(li) || li < 0 || li >= double(model_.lights.size()))
        throw InvalidScene(ew + ".light", "light " + std::to_string(li) + " past the " +
                                              std::to_string(model_.lights.size()) + " lights");
    const int index = int(li);
    const tinygltf::Light& l = model_.lights[size_t(index)];
    const std::string lw = indexed("extensions.KHR_lights_punctual.lights", index);
    PunctualLight out;
    if (l.type == "point") {
        out.type = LightType::Point;
    } else if (l.type == "spot") {
        out.type = LightType::Spot;
    } else if (l.type == "directional") {
        out.type = LightType::Directional;
    } else {
        throw InvalidScene(lw + ".type", "unknown light type '" + l.type + "'");
    }
    std::vector<double> color = l.color.empty() ? std::vector<double>{1, 1, 1} : l.color;
    if (color.size() != 3 || !finite_all(color) ||
        *std::min_element(color.begin(), color.end()) < 0)
        throw InvalidScene(lw + ".color", "needs 3 finite numbers >= 0");
    if (!std::isfinite(l.intensity) || l.intensity < 0)
        throw InvalidScene(lw + ".intensity", "not a finite number >= 0");
    if (!std::isfinite(l.range) || l.range < 0)
        throw InvalidScene(lw + ".range", "not a finite number >= 0");
    out.intensity = Color(color[0] * l.intensity, color[1] * l.intensity, color[2] * l.intensity);
    if (!all_finite(out.intensity)) throw InvalidScene(lw, "intensity overflows to Inf");
    out.range = float(l.range);
    if (out.type == LightType::Spot) {
        const double inner = l.spot.innerConeAngle, outer = l.spot.outerConeAngle;
        if (!std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= inner ||
            outer > kPi / 2 + 1e-6)
            throw InvalidScene(lw + ".spot", "needs 0 <= innerConeAngle < outerConeAngle <= pi/2");
        out.inner_cone = float(inner);
        out.outer_cone = float(outer);
    }
    out.position = Vec3(world[3]);
    glm::dvec3 dir = world_axis(world, {0, 0, -1});
    double len = glm::length(dir);
    if (!(len > 1e-12)) throw InvalidScene(node_where, "light transform is degenerate");
    out.direction = Vec3(dir / len);
    lights_.emplace_back(node, out);
}

}  // namespace pbgi::gltf
