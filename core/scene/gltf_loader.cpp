#include "scene/gltf_loader.h"

// tinygltf is Debian's compiled libtinygltf 2.7.0: no TINYGLTF_IMPLEMENTATION here, and no
// TINYGLTF_NO_* macros either, since they would change the TinyGLTF class layout.
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <map>
#include <tuple>
#include <utility>

#include "scene/gltf_accessor.h"
#include "scene/gltf_types.h"
#include "scene/image_decode.h"
#include "util/error.h"

namespace pbgi {
namespace {

namespace fs = std::filesystem;

// tinygltf turns nested `extras` into Values recursively; bound the nesting so a hostile file
// cannot overflow the stack. Real glTF JSON nests fewer than 16 levels.
constexpr int kMaxJsonDepth = 128;

std::string indexed(const std::string& array, int64_t i) {
    return array + "[" + std::to_string(i) + "]";
}

std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
    return s;
}

// tinygltf quotes whole URIs in its messages, data URIs included; keep messages readable.
std::string clip(const std::string& s, size_t n = 200) {
    return s.size() <= n ? s : s.substr(0, n) + "...";
}

std::vector<std::string> split_lines(const std::string& s) {
    std::vector<std::string> out;
    size_t start = 0;
    while (start < s.size()) {
        size_t end = s.find('\n', start);
        if (end == std::string::npos) end = s.size();
        std::string line = trim(s.substr(start, end - start));
        if (!line.empty()) out.push_back(line);
        start = end + 1;
    }
    return out;
}

// ---------------------------------------------------------------------------------------------
// External files. tinygltf's default callbacks open absolute and `../` paths and search the
// working directory; ours resolve relative URIs inside the scene file's folder only.

struct Refusal {
    std::string uri, reason;
};

struct FileAccess {
    bool allow_external = false;  // false for memory loads: data URIs and the GLB BIN chunk only
    fs::path root;                // canonical folder of the scene file
    uint64_t budget = 0;          // bytes that external files may still add
    std::vector<Refusal> refused;
    std::map<std::string, std::string> uri_of_path;  // resolved path -> URI, for messages
};

int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

std::string percent_decode(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && hex_value(s[i + 1]) >= 0 &&
            hex_value(s[i + 2]) >= 0) {
            out += char(hex_value(s[i + 1]) * 16 + hex_value(s[i + 2]));
            i += 2;
        } else {
            out += s[i];
        }
    }
    return out;
}

// Empty when `uri` is a plain relative path that stays below its folder.
std::string uri_problem(const std::string& uri) {
    if (uri.empty()) return "empty URI";
    if (uri.find('\0') != std::string::npos) return "contains a NUL byte";
    if (uri[0] == '/') return "absolute paths are refused";
    if (uri.find('\\') != std::string::npos) return "backslashes are refused";
    // RFC 3986: a relative reference has no ':' in its first segment; one there is a scheme
    // (file:, http:) or a drive letter.
    if (uri.substr(0, uri.find('/')).find(':') != std::string::npos)
        return "URI schemes and drive letters are refused";
    size_t start = 0;
    while (start <= uri.size()) {
        size_t end = uri.find('/', start);
        if (end == std::string::npos) end = uri.size();
        if (uri.compare(start, end - start, "..") == 0) return "`..` components are refused";
        start = end + 1;
    }
    return "";
}

std::string refusal_reason(const std::string& uri) {
    std::string why = uri_problem(uri);
    if (!why.empty()) return why;
    // tinygltf already percent-decoded once; a second level must not smuggle `..` through.
    std::string decoded = percent_decode(uri);
    if (decoded != uri) {
        why = uri_problem(decoded);
        if (!why.empty()) return why + " (after percent-decoding)";
    }
    return "";
}

bool inside(const fs::path& root, const fs::path& p) {
    auto r = root.begin(), q = p.begin();
    for (; r != root.end(); ++r, ++q) {
        if (q == p.end() || *q != *r) return false;
    }
    return true;
}

std::string expand_file_path(const std::string& joined, void* user) {
    auto* files = static_cast<FileAccess*>(user);
    std::string uri = joined;
    // base_dir is empty, so tinygltf asks for the URI as is and then for "./" + URI; both must
    // mean the scene folder, never the working directory.
    if (uri.rfind("./", 0) == 0) uri.erase(0, 2);
    auto refuse = [&](const std::string& why) {
        files->refused.push_back({uri, why});
        return std::string();
    };
    if (!files->allow_external)
        return refuse(
            "external files are refused when loading from memory (only data URIs and the GLB "
            "binary chunk)");
    std::string why = refusal_reason(uri);
    if (!why.empty()) return refuse(why);
    std::error_code ec;
    fs::path p = fs::weakly_canonical(files->root / uri, ec);
    if (ec) return refuse("cannot resolve the path");
    // Canonicalising resolves symlinks, so a link inside the folder cannot lead out of it.
    if (!inside(files->root, p)) return refuse("resolves outside the scene folder");
    files->uri_of_path[p.string()] = uri;
    return p.string();
}

bool allowed_path(const FileAccess& files, const std::string& path) {
    return files.allow_external && !path.empty() && files.uri_of_path.count(path) > 0;
}

bool file_exists(const std::string& path, void* user) {
    auto* files = static_cast<FileAccess*>(user);
    std::error_code ec;
    return allowed_path(*files, path) && fs::is_regular_file(path, ec);
}

bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user) {
    auto* files = static_cast<FileAccess*>(user);
    auto fail = [&](const std::string& why) {
        if (allowed_path(*files, path)) files->refused.push_back({files->uri_of_path[path], why});
        if (err) *err += why;
        return false;
    };
    std::error_code ec;
    if (!allowed_path(*files, path) || !fs::is_regular_file(path, ec))
        return fail("not a file inside the scene folder");
    uint64_t size = fs::file_size(path, ec);
    if (ec) return fail("cannot read the file size");
    if (size > files->budget)
        return fail("file of " + std::to_string(size) + " bytes is over the remaining limit of " +
                    std::to_string(files->budget) + " bytes");
    std::ifstream in(path, std::ios::binary);
    out->resize(size_t(size));
    if (size > 0 && !in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size)))
        return fail("read failed");
    files->budget -= size;
    return true;
}

bool write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*) {
    if (err) *err += "writing is not allowed";
    return false;
}

// ---------------------------------------------------------------------------------------------
// Images. tinygltf 2.7.0 hands an image's bufferView to the decoder without checking its range,
// so the callback checks it against the model that is being filled.

struct ImageContext {
    const tinygltf::Model* model = nullptr;
    uint64_t max_pixels = 0;
    std::string where, error;  // the first failure, rethrown as InvalidScene
};

bool load_image(tinygltf::Image* image, const int index, std::string* err, std::string* warn, int,
                int, const unsigned char* bytes, int size, void* user) {
    auto* ctx = static_cast<ImageContext*>(user);
    const std::string where = indexed("images", index);
    try {
        const uint8_t* data = bytes;
        size_t n = size > 0 ? size_t(size) : 0;
        if (image->bufferView >= 0) {
            ByteSpan span = buffer_view_bytes(*ctx->model, image->bufferView, where);
            data = span.data;
            n = span.size;
        }
        Rgba8Image decoded = decode_image(data, n, ctx->max_pixels, where);
        image->width = decoded.width;
        image->height = decoded.height;
        image->component = 4;
        image->bits = 8;
        image->pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
        image->image = std::move(decoded.pixels);
        return true;
    } catch (const Error& e) {
        if (ctx->error.empty()) {
            ctx->where = e.where();
            ctx->error = e.message();
        }
    } catch (const std::exception& e) {
        if (ctx->error.empty()) {
            ctx->where = where;
            ctx->error = e.what();
        }
    }
    if (err) *err += ctx->error + "\n";
    return false;
}

// ---------------------------------------------------------------------------------------------
// Container checks done before tinygltf sees the bytes.

uint32_t le32(const uint8_t* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

// Checks the GLB header and chunk table (tinygltf's own check lets the BIN chunk run 8 bytes past
// the end) and returns the declared length.
uint32_t check_glb(const uint8_t* d, size_t n) {
    const std::string file = "the " + std::to_string(n) + "-byte file";
    if (n < 12)
        throw InvalidScene(
            "glb", "file of " + std::to_string(n) + " bytes is shorter than the 12-byte header");
    if (std::memcmp(d, "glTF", 4) != 0) throw InvalidScene("glb", "bad magic (not 'glTF')");
    const uint32_t version = le32(d + 4), length = le32(d + 8);
    if (version != 2) throw InvalidScene("glb", "version " + std::to_string(version) + " is not 2");
    if (length > n)
        throw InvalidScene("glb",
                           "header length " + std::to_string(length) + " past the end of " + file);
    if (length < 20)
        throw InvalidScene("glb", "header length " + std::to_string(length) +
                                      " leaves no room for the JSON chunk");
    const uint64_t json_length = le32(d + 12);
    if (le32(d + 16) != kChunkJson) throw InvalidScene("glb", "the first chunk is not JSON");
    if (json_length == 0) throw InvalidScene("glb", "the JSON chunk is empty");
    if (20 + json_length > length)
        throw InvalidScene("glb", "JSON chunk length " + std::to_string(json_length) +
                                      " past the end of the " + std::to_string(length) +
                                      "-byte GLB");
    if (json_length % 4 != 0)
        throw InvalidScene(
            "glb", "JSON chunk length " + std::to_string(json_length) + " is not a multiple of 4");
    const uint64_t bin_at = 20 + json_length;
    if (bin_at == length) return length;
    if (bin_at + 8 > length)
        throw InvalidScene("glb", "chunk header at byte " + std::to_string(bin_at) +
                                      " past the end of the " + std::to_string(length) +
                                      "-byte GLB");
    const uint64_t bin_length = le32(d + bin_at);
    if (bin_at + 8 + bin_length > length)
        throw InvalidScene("glb", "BIN chunk length " + std::to_string(bin_length) +
                                      " past the end of the " + std::to_string(length) +
                                      "-byte GLB");
    if (le32(d + bin_at + 4) != kChunkBin) throw InvalidScene("glb", "the second chunk is not BIN");
    if (bin_length < 4 || bin_length % 4 != 0)
        throw InvalidScene("glb", "BIN chunk length " + std::to_string(bin_length) +
                                      " is not a positive multiple of 4");
    return length;
}

void check_json_text(const uint8_t* d, size_t n) {
    size_t i = 0;
    if (n >= 3 && d[0] == 0xef && d[1] == 0xbb && d[2] == 0xbf) i = 3;  // UTF-8 BOM
    while (i < n && (d[i] == ' ' || d[i] == '\t' || d[i] == '\n' || d[i] == '\r')) ++i;
    if (i == n || d[i] != '{')
        throw InvalidScene("gltf", "neither a GLB (magic 'glTF') nor a JSON glTF object");
    int depth = 0;
    bool in_string = false;
    for (; i < n; ++i) {
        const char c = char(d[i]);
        if (in_string) {
            if (c == '\\')
                ++i;
            else if (c == '"')
                in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '{' || c == '[') {
            if (++depth > kMaxJsonDepth)
                throw InvalidScene(
                    "gltf", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
        } else if (c == '}' || c == ']') {
            --depth;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Scene building from the parsed (and so far unchecked) model.

bool finite_all(const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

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

// The number in `obj[key]`, or `fallback` when obj has no such key.
double extension_number(const tinygltf::Value& obj, const std::string& key, double fallback,
                        const std::string& where) {
    if (!obj.IsObject() || !obj.Has(key)) return fallback;
    const tinygltf::Value& v = obj.Get(key);
    if (!v.IsNumber()) throw InvalidScene(where + "." + key, "not a number");
    return v.GetNumberAsDouble();
}

// Local geometry of one primitive, read once and shared by every node that instances it.
struct Geometry {
    bool skipped = false;
    std::vector<Vec3> positions, normals;
    std::vector<Vec2> uvs;
    std::vector<uint32_t> indices;
};

class SceneBuilder {
  public:
    SceneBuilder(const tinygltf::Model& model, const LoadLimits& limits)
        : model_(model), limits_(limits), max_vertices_(3 * limits.max_triangles) {}

    Scene build() {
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

  private:
    void warn(const std::string& s) { scene_.warnings.push_back(s); }

    void check_asset() {
        const std::string& v = model_.asset.version;
        if (v.rfind("2.", 0) != 0)
            throw InvalidScene("asset.version", "glTF version '" + v + "' is not 2.x");
    }

    void check_extensions() {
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

    // An image without pixels here failed to load as an external file (refused or missing).
    void check_image(int i) {
        const tinygltf::Image& img = model_.images[size_t(i)];
        if (img.image.empty() || img.width <= 0 || img.height <= 0 ||
            img.image.size() != size_t(img.width) * size_t(img.height) * 4)
            throw InvalidScene(indexed("images", i),
                               "image '" + clip(img.uri) + "' was not loaded");
    }

    int texture_for(const tinygltf::TextureInfo& info, bool srgb, const std::string& where) {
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
            throw InvalidScene(tw + ".source",
                               "image " + std::to_string(tex.source) + " past the " +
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

    Material convert_material(int i) {
        const tinygltf::Material& m = model_.materials[size_t(i)];
        const std::string where = indexed("materials", i);
        const tinygltf::PbrMetallicRoughness& pbr = m.pbrMetallicRoughness;
        Material out;
        out.name = m.name;
        const std::string pw = where + ".pbrMetallicRoughness";
        if (pbr.baseColorFactor.size() != 4 || !finite_all(pbr.baseColorFactor))
            throw InvalidScene(pw + ".baseColorFactor", "needs 4 finite numbers");
        out.base_color =
            Color(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
        if (!std::isfinite(pbr.metallicFactor) || pbr.metallicFactor < 0 || pbr.metallicFactor > 1)
            throw InvalidScene(pw + ".metallicFactor", "not a number in [0, 1]");
        if (!std::isfinite(pbr.roughnessFactor) || pbr.roughnessFactor < 0 ||
            pbr.roughnessFactor > 1)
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

    uint32_t default_material() {
        if (default_material_ < 0) {
            Material m;  // glTF's default: base colour 1, metallic 1, roughness 1
            m.name = "glTF default";
            scene_.materials.push_back(m);
            default_material_ = int(scene_.materials.size() - 1);
        }
        return uint32_t(default_material_);
    }

    // Children in range, one parent each, no cycles (glTF 2.0: nodes form disjoint trees).
    void check_hierarchy() {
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

    std::vector<int> scene_roots() {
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

    glm::dmat4 local_transform(const tinygltf::Node& n, const std::string& where) {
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

    void visit(int index, const glm::dmat4& parent, int depth) {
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

    const Geometry& geometry(int mesh, int prim) {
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
        std::vector<float> pos =
            read_float_accessor(model_, pos_acc, {"POSITION", TINYGLTF_TYPE_VEC3, false},
                                max_vertices_, aw + ".POSITION");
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
                    throw InvalidScene(iw, "index " + std::to_string(i) + " past " +
                                               std::to_string(nv) + " vertices");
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
                Vec3 n =
                    glm::cross(g.positions[b] - g.positions[a], g.positions[c] - g.positions[a]);
                g.normals[a] += n;
                g.normals[b] += n;
                g.normals[c] += n;
            }
        }
        return g;
    }

    void add_mesh_instance(int mesh, const glm::dmat4& world, const std::string& node_where) {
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
                throw InvalidScene(node_where, "more than " +
                                                   std::to_string(limits_.max_triangles) +
                                                   " triangles after instancing");
            if (scene_.positions.size() + g.positions.size() > max_vertices_)
                throw InvalidScene(node_where, "more than " + std::to_string(max_vertices_) +
                                                   " vertices after instancing");
            const uint32_t base = uint32_t(scene_.positions.size());
            for (size_t i = 0; i < g.positions.size(); ++i) {
                scene_.positions.push_back(
                    Vec3(world * glm::dvec4(glm::dvec3(g.positions[i]), 1.0)));
                glm::dvec3 n = normal_matrix * glm::dvec3(g.normals[i]);
                double len = glm::length(n);
                scene_.normals.push_back(len > 0.0 && std::isfinite(len) ? Vec3(n / len)
                                                                         : Vec3(0.0f));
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

    // Camera and light frames: position from the translation, -Z forward, +Y up.
    static glm::dvec3 world_axis(const glm::dmat4& world, const glm::dvec3& axis) {
        return glm::dvec3(world * glm::dvec4(axis, 0.0));
    }

    void add_camera(int node, const tinygltf::Node& n, const glm::dmat4& world,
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

    void add_light(int node, const tinygltf::Value& ext, const glm::dmat4& world,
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
        out.intensity =
            Color(color[0] * l.intensity, color[1] * l.intensity, color[2] * l.intensity);
        if (!all_finite(out.intensity)) throw InvalidScene(lw, "intensity overflows to Inf");
        out.range = float(l.range);
        if (out.type == LightType::Spot) {
            const double inner = l.spot.innerConeAngle, outer = l.spot.outerConeAngle;
            if (!std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= inner ||
                outer > kPi / 2 + 1e-6)
                throw InvalidScene(lw + ".spot",
                                   "needs 0 <= innerConeAngle < outerConeAngle <= pi/2");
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

Scene load_bytes(const uint8_t* data, size_t size, FileAccess& files, const LoadLimits& limits,
                 bool must_be_glb) {
    if (!data || size == 0) throw InvalidScene("gltf", "empty input");
    if (size > limits.max_file_bytes)
        throw InvalidScene("gltf", "input of " + std::to_string(size) +
                                       " bytes is over the limit of " +
                                       std::to_string(limits.max_file_bytes) + " bytes");
    // tinygltf takes the length as unsigned int.
    if (size > UINT32_MAX) throw InvalidScene("gltf", "input over 4 GiB");
    const bool glb = must_be_glb || (size >= 4 && std::memcmp(data, "glTF", 4) == 0);

    tinygltf::Model model;
    ImageContext images;
    images.model = &model;
    images.max_pixels = limits.max_texture_pixels;
    tinygltf::TinyGLTF parser;
    parser.SetFsCallbacks(tinygltf::FsCallbacks{&file_exists, &expand_file_path, &read_whole_file,
                                                &write_whole_file, &files});
    parser.SetImageLoader(&load_image, &images);
    std::string err, warn;
    bool ok = false;
    try {
        if (glb) {
            const uint32_t length = check_glb(data, size);
            check_json_text(data + 20, le32(data + 12));
            check_gltf_json_types(reinterpret_cast<const char*>(data + 20), le32(data + 12));
            ok = parser.LoadBinaryFromMemory(&model, &err, &warn, data, length, "");
        } else {
            check_json_text(data, size);
            check_gltf_json_types(reinterpret_cast<const char*>(data), size);
            ok =
                parser.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(data),
                                           static_cast<unsigned int>(size), "");
        }
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw InvalidScene("gltf", std::string("parse failed: ") + e.what());
    }
    if (!images.error.empty()) throw InvalidScene(images.where, images.error);
    if (!ok) {
        // A failed buffer stops tinygltf at once, so the buffers parsed so far give its index.
        if (!files.refused.empty() && (err.find("File not found") != std::string::npos ||
                                       err.find("File read error") != std::string::npos)) {
            const Refusal& r = files.refused.back();
            throw InvalidScene(indexed("buffers", int64_t(model.buffers.size())),
                               "URI '" + clip(r.uri) + "' refused: " + r.reason);
        }
        if (err.find("File not found") != std::string::npos)
            throw InvalidScene(indexed("buffers", int64_t(model.buffers.size())), clip(trim(err)));
        throw InvalidScene("gltf", clip(trim(err.empty() ? "parse failed" : err)));
    }
    // Images that failed as external files are only a tinygltf warning; make them errors.
    for (size_t i = 0; i < model.images.size(); ++i) {
        const tinygltf::Image& img = model.images[i];
        if (!img.image.empty() || img.uri.empty()) continue;
        std::string decoded = percent_decode(img.uri);
        for (const Refusal& r : files.refused)
            if (r.uri == decoded || r.uri == img.uri)
                throw InvalidScene(indexed("images", int64_t(i)),
                                   "URI '" + clip(r.uri) + "' refused: " + r.reason);
        throw InvalidScene(indexed("images", int64_t(i)), "cannot read '" + clip(img.uri) + "'");
    }

    Scene scene;
    try {
        scene = SceneBuilder(model, limits).build();
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw InvalidScene("gltf", "out of memory while building the scene");
    }
    for (const std::string& line : split_lines(warn))
        scene.warnings.push_back("gltf: " + clip(line));
    for (const std::string& line : split_lines(err))
        scene.warnings.push_back("gltf: " + clip(line));
    scene.finalize();
    return scene;
}

}  // namespace

Scene load_gltf_file(const std::string& path, const LoadLimits& limits) {
    std::error_code ec;
    const fs::path p(path);
    if (!fs::is_regular_file(p, ec)) throw InvalidScene(path, "not a readable file");
    const uint64_t size = fs::file_size(p, ec);
    if (ec) throw InvalidScene(path, "cannot read the file size");
    if (size > limits.max_file_bytes)
        throw InvalidScene(path, "file of " + std::to_string(size) +
                                     " bytes is over the limit of " +
                                     std::to_string(limits.max_file_bytes) + " bytes");
    std::vector<uint8_t> bytes(static_cast<size_t>(size));
    std::ifstream in(p, std::ios::binary);
    if (!in || (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(size))))
        throw InvalidScene(path, "cannot read the file");

    FileAccess files;
    files.allow_external = true;
    files.root = fs::canonical(fs::absolute(p, ec).parent_path(), ec);
    if (ec) throw InvalidScene(path, "cannot resolve the scene folder");
    // External buffers and images share the file's byte budget.
    files.budget = limits.max_file_bytes - size;
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    return load_bytes(bytes.data(), bytes.size(), files, limits, ext == ".glb");
}

Scene load_gltf_memory(const uint8_t* data, size_t size, const LoadLimits& limits) {
    FileAccess files;  // allow_external = false
    return load_bytes(data, size, files, limits, false);
}

}  // namespace pbgi
