#include "scene/gltf_scene_builder.h"

#include <algorithm>
#include <cmath>

#include "scene/gltf_accessor.h"
#include "util/error.h"

namespace pbgi::gltf {

std::string indexed(const std::string& array, int64_t i) {
    return array + "[" + std::to_string(i) + "]";
}

std::string clip(const std::string& s, size_t n) {
    return s.size() <= n ? s : s.substr(0, n) + "...";
}

bool finite_all(const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

double extension_number(const tinygltf::Value& obj, const std::string& key, double fallback,
                        const std::string& where) {
    if (!obj.IsObject() || !obj.Has(key)) return fallback;
    const tinygltf::Value& v = obj.Get(key);
    if (!v.IsNumber()) throw InvalidScene(where + "." + key, "not a number");
    return v.GetNumberAsDouble();
}

Scene SceneBuilder::build() {
    check_asset();
    check_extensions();
    for (size_t i = 0; i < model_.bufferViews.size(); ++i) check_buffer_view(model_, int(i));
    for (size_t i = 0; i < model_.accessors.size(); ++i) check_accessor(model_, int(i));
    for (size_t i = 0; i < model_.images.size(); ++i) check_image(int(i));
    for (size_t i = 0; i < model_.materials.size(); ++i)
        scene_.materials.push_back(convert_material(int(i)));
    check_hierarchy();
    for (int root : scene_roots()) visit(root, glm::dmat4(1.0), 1);
    // Cameras and lights in the order of the nodes that carry them.
    std::stable_sort(cameras_.begin(), cameras_.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::stable_sort(lights_.begin(), lights_.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (auto& c : cameras_) scene_.cameras.push_back(c.second);
    for (auto& l : lights_) scene_.lights.push_back(l.second);
    return std::move(scene_);
}

void SceneBuilder::check_asset() {
    const std::string& v = model_.asset.version;
    if (v.rfind("2.", 0) != 0)
        throw InvalidScene("asset.version", "glTF version '" + v + "' is not 2.x");
}

void SceneBuilder::check_extensions() {
    static const char* supported[] = {"KHR_lights_punctual", "KHR_materials_emissive_strength"};
    for (size_t i = 0; i < model_.extensionsRequired.size(); ++i) {
        const std::string& name = model_.extensionsRequired[i];
        if (std::find(std::begin(supported), std::end(supported), name) == std::end(supported))
            throw InvalidScene(indexed("extensionsRequired", int64_t(i)),
                               "required extension '" + name +
                                   "' is not supported (supported: KHR_lights_punctual, "
                                   "KHR_materials_emissive_strength)");
    }
    for (const std::string& name : model_.extensionsUsed)
        if (name == "KHR_texture_transform")
            warn("extensionsUsed: KHR_texture_transform is ignored");
}

}  // namespace pbgi::gltf
