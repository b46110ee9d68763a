#include <algorithm>
#include <cmath>

#include "scene/gltf_scene_builder.h"
#include "scene/image_decode.h"
#include "util/error.h"

namespace pbgi::gltf {
namespace {

WrapMode wrap_mode(int value, const std::string& where) {
    switch (value) {
        case TINYGLTF_TEXTURE_WRAP_REPEAT:
            return WrapMode::Repeat;
        case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
            return WrapMode::ClampToEdge;
        case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
            return WrapMode::MirroredRepeat;
        default:
            throw InvalidScene(where, std::to_string(value) + " is not a glTF wrap mode");
    }
}

}  // namespace

// An image without pixels here failed to load as an external file (refused or missing).
void SceneBuilder::check_image(int i) {
    const tinygltf::Image& img = model_.images[size_t(i)];
    if (img.image.empty() || img.width <= 0 || img.height <= 0 ||
        img.image.size() != size_t(img.width) * size_t(img.height) * 4)
        throw InvalidScene(indexed("images", i), "image '" + clip(img.uri) + "' was not loaded");
}

int SceneBuilder::texture_for(const tinygltf::TextureInfo& info, bool srgb,
                              const std::string& where) {
    if (info.index < 0) return -1;
    if (size_t(info.index) >= model_.textures.size())
        throw InvalidScene(where + ".index",
                           "texture " + std::to_string(info.index) + " past the " +
                               std::to_string(model_.textures.size()) + " textures");
    const tinygltf::Texture& tex = model_.textures[size_t(info.index)];
    const std::string tw = indexed("textures", info.index);
    if (tex.source < 0) {
        warn(tw + ": no source image (extension-only textures are unsupported); ignored");
        return -1;
    }
    if (size_t(tex.source) >= model_.images.size())
        throw InvalidScene(tw + ".source", "image " + std::to_string(tex.source) + " past the " +
                                               std::to_string(model_.images.size()) + " images");
    if (info.texCoord != 0)
        warn(where + ": texCoord " + std::to_string(info.texCoord) +
             " is unsupported; TEXCOORD_0 is used");
    if (info.extensions.count("KHR_texture_transform"))
        warn(where + ": KHR_texture_transform is ignored");
    WrapMode ws = WrapMode::Repeat, wt = WrapMode::Repeat;
    if (tex.sampler >= 0) {
        if (size_t(tex.sampler) >= model_.samplers.size())
            throw InvalidScene(tw + ".sampler",
                               "sampler " + std::to_string(tex.sampler) + " past the " +
                                   std::to_string(model_.samplers.size()) + " samplers");
        const tinygltf::Sampler& s = model_.samplers[size_t(tex.sampler)];
        const std::string sw = indexed("samplers", tex.sampler);
        ws = wrap_mode(s.wrapS, sw + ".wrapS");
        wt = wrap_mode(s.wrapT, sw + ".wrapT");
    }
    auto key = std::make_tuple(tex.source, srgb, int(ws), int(wt));
    auto it = texture_cache_.find(key);
    if (it != texture_cache_.end()) return it->second;
    const tinygltf::Image& img = model_.images[size_t(tex.source)];
    Texture t = texture_from_rgba8(img.image.data(), img.width, img.height, srgb);
    t.wrap_s = ws;
    t.wrap_t = wt;
    t.name = !img.name.empty() ? img.name : tex.name;
    scene_.textures.push_back(std::move(t));
    int index = int(scene_.textures.size() - 1);
    texture_cache_[key] = index;
    return index;
}

Material SceneBuilder::convert_material(int i) {
    const tinygltf::Material& m = model_.materials[size_t(i)];
    const std::string where = indexed("materials", i);
    const tinygltf::PbrMetallicRoughness& pbr = m.pbrMetallicRoughness;
    Material out;
    out.name = m.name;
    const std::string pw = where + ".pbrMetallicRoughness";
    if (pbr.baseColorFactor.size() != 4 || !finite_all(pbr.baseColorFactor))
        throw InvalidScene(pw + ".baseColorFactor", "needs 4 finite numbers");
    out.base_color = Color(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
    if (!std::isfinite(pbr.metallicFactor) || pbr.metallicFactor < 0 || pbr.metallicFactor > 1)
        throw InvalidScene(pw + ".metallicFactor", "not a number in [0, 1]");
    if (!std::isfinite(pbr.roughnessFactor) || pbr.roughnessFactor < 0 || pbr.roughnessFactor > 1)
        throw InvalidScene(pw + ".roughnessFactor", "not a number in [0, 1]");
    out.metallic = float(pbr.metallicFactor);
    out.roughness = float(pbr.roughnessFactor);
    if (m.emissiveFactor.size() != 3 || !finite_all(m.emissiveFactor) ||
        *std::min_element(m.emissiveFactor.begin(), m.emissiveFactor.end()) < 0)
        throw InvalidScene(where + ".emissiveFactor", "needs 3 finite numbers >= 0");
    double strength = 1.0;
    auto ext = m.extensions.find("KHR_materials_emissive_strength");
    if (ext != m.extensions.end()) {
        const std::string ew = where + ".extensions.KHR_materials_emissive_strength";
        strength = extension_number(ext->second, "emissiveStrength", 1.0, ew);
        if (!std::isfinite(strength) || strength < 0)
            throw InvalidScene(ew + ".emissiveStrength", "not a finite number >= 0");
    }
    out.emissive = Color(m.emissiveFactor[0] * strength, m.emissiveFactor[1] * strength,
                         m.emissiveFactor[2] * strength);
    if (!all_finite(out.base_color) || !all_finite(out.emissive))
        throw InvalidScene(where, "factor overflows to Inf");
    out.base_color_texture = texture_for(pbr.baseColorTexture, true, pw + ".baseColorTexture");
    out.metallic_roughness_texture =
        texture_for(pbr.metallicRoughnessTexture, false, pw + ".metallicRoughnessTexture");
    out.emissive_texture = texture_for(m.emissiveTexture, true, where + ".emissiveTexture");
    out.double_sided = m.doubleSided;
    return out;
}

uint32_t SceneBuilder::default_material() {
    if (default_material_ < 0) {
        Material m;  // glTF's default: base colour 1, metallic 1, roughness 1
        m.name = "glTF default";
        scene_.materials.push_back(m);
        default_material_ = int(scene_.materials.size() - 1);
    }
    return uint32_t(default_material_);
}

}  // namespace pbgi::gltf
