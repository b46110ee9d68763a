#pragma once
/// The checks of a glTF container done before any parser sees the bytes: the GLB header and chunk
/// table, and the JSON text's shape and nesting depth. The loader and the daemon's upload
/// pre-check share them, so both refuse the same files with the same words.
#include <cstddef>
#include <cstdint>

namespace pbgi {

/// JSON nesting accepted in a glTF (tinygltf recurses into nested `extras`, so a hostile file
/// could overflow the stack). Real glTF JSON nests fewer than 16 levels.
constexpr int kMaxGltfJsonDepth = 128;

/// Where a checked GLB's parts lie.
struct GlbLayout {
    uint32_t length = 0;       ///< the header's total length (<= the bytes given)
    size_t json_offset = 20;   ///< the JSON chunk's first byte
    uint32_t json_length = 0;  ///< the JSON chunk's length
};

/// True when the bytes start with the GLB magic `glTF`.
bool has_glb_magic(const uint8_t* data, size_t size);

/// Checks the GLB header and chunk table (tinygltf's own check lets the BIN chunk run 8 bytes
/// past the end): version 2, a non-empty JSON chunk first, an optional BIN chunk, every length
/// inside the file. Throws InvalidScene("glb", ...).
GlbLayout check_glb(const uint8_t* data, size_t size);

/// Checks that JSON text (after an optional UTF-8 BOM) is an object nested at most
/// kMaxGltfJsonDepth levels. Throws InvalidScene("gltf", ...).
void check_json_text(const uint8_t* data, size_t size);

}  // namespace pbgi
