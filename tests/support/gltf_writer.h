#pragma once
/// Builds glTF 2.0 documents for the loader tests: the JSON through nlohmann::json plus one binary
/// buffer, written as .gltf (data URI or external .bin) or .glb, to memory or to disk.
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pbgi::test {

using Json = nlohmann::json;

/// glTF accessor component types.
enum ComponentType : int {
    kUnsignedByte = 5121,
    kUnsignedShort = 5123,
    kUnsignedInt = 5125,
    kFloat = 5126,
};

/// A glTF document under construction. `doc` and `bin` are public so hostile tests can corrupt
/// any field after building a valid file.
class GltfWriter {
  public:
    GltfWriter();

    Json doc;                  ///< the glTF JSON; buffers[0] is kept in step with `bin`
    std::vector<uint8_t> bin;  ///< contents of buffers[0]

    /// Appends bytes (4-byte aligned) to the buffer and a bufferView over them.
    int add_view(const void* data, size_t bytes, int stride = 0);
    /// Appends a FLOAT VEC3 accessor (with min/max) over a new bufferView.
    int add_vec3(const std::vector<std::array<float, 3>>& values);
    /// Appends a FLOAT VEC2 accessor over a new bufferView.
    int add_vec2(const std::vector<std::array<float, 2>>& values);
    /// Appends a SCALAR index accessor of the given component type.
    int add_indices(const std::vector<uint32_t>& indices, int component_type = kUnsignedInt);
    /// Appends a triangle-list mesh with one primitive; empty normals/uvs are left out, material
    /// < 0 leaves the primitive without one.
    int add_mesh(const std::vector<std::array<float, 3>>& positions,
                 const std::vector<uint32_t>& indices, int material = -1,
                 const std::vector<std::array<float, 3>>& normals = {},
                 const std::vector<std::array<float, 2>>& uvs = {});
    /// Appends an object to the named top-level array and returns its index.
    int add(const std::string& array, const Json& object);
    /// Appends a PNG image stored in a bufferView (or as a data URI when `data_uri`).
    int add_png(const std::vector<uint8_t>& png, bool data_uri = false);
    /// Appends a scene with the given root nodes and makes it the default scene.
    int add_scene(const std::vector<int>& roots);

    /// The .gltf text; buffers[0] gets a base64 data URI unless it already has a uri.
    std::string gltf_text() const;
    /// The .glb bytes: buffers[0] is the BIN chunk.
    std::vector<uint8_t> glb_bytes() const;
    /// Writes the .gltf text to `path` (data URI buffer).
    void write_gltf(const std::string& path) const;
    /// Writes the .gltf to `path` with buffers[0] as the file `bin_file` beside it, referenced
    /// as `bin_uri` (the file name when empty; pass it percent-encoded when it needs to be).
    void write_gltf_external(const std::string& path, const std::string& bin_file,
                             const std::string& bin_uri = "") const;
    /// Writes the .glb bytes to `path`.
    void write_glb(const std::string& path) const;
};

/// Standard base64 of `bytes`.
std::string base64(const std::vector<uint8_t>& bytes);
/// An RGBA8 PNG (stored, uncompressed deflate) of `width` x `height` pixels.
std::vector<uint8_t> encode_png(int width, int height, const std::vector<uint8_t>& rgba);
/// The bytes of a string.
std::vector<uint8_t> to_bytes(const std::string& s);
/// Writes bytes to a file, throwing std::runtime_error on failure.
void write_file(const std::string& path, const std::vector<uint8_t>& bytes);

}  // namespace pbgi::test
