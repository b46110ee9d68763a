#include "scene/gltf_loader.h"

// tinygltf is Debian's compiled libtinygltf 2.7.0: no TINYGLTF_IMPLEMENTATION here, and no
// TINYGLTF_NO_* macros either, since they would change the TinyGLTF class layout.
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>

#include "scene/gltf_accessor.h"
#include "scene/gltf_container.h"
#include "scene/gltf_scene_builder.h"
#include "scene/gltf_types.h"
#include "scene/gltf_uri_sandbox.h"
#include "scene/image_decode.h"
#include "util/error.h"

// The loader's first half: the container checks (gltf_container), tinygltf's parse with the URI
// sandbox (gltf_uri_sandbox) and the image callback here, then the SceneBuilder.
namespace pbgi {
namespace {

namespace fs = std::filesystem;
using namespace gltf;

std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
    return s;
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

Scene load_bytes(const uint8_t* data, size_t size, FileAccess& files, const LoadLimits& limits,
                 bool must_be_glb) {
    if (!data || size == 0) throw InvalidScene("gltf", "empty input");
    if (size > limits.max_file_bytes)
        throw InvalidScene("gltf", "input of " + std::to_string(size) +
                                       " bytes is over the limit of " +
                                       std::to_string(limits.max_file_bytes) + " bytes");
    // tinygltf takes the length as unsigned int.
    if (size > UINT32_MAX) throw InvalidScene("gltf", "input over 4 GiB");
    const bool glb = must_be_glb || has_glb_magic(data, size);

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
            const GlbLayout layout = check_glb(data, size);
            const uint8_t* json = data + layout.json_offset;
            check_json_text(json, layout.json_length);
            check_gltf_json_types(reinterpret_cast<const char*>(json), layout.json_length);
            ok = parser.LoadBinaryFromMemory(&model, &err, &warn, data, layout.length, "");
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
