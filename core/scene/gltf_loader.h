#pragma once
/// glTF 2.0 (.gltf and .glb) loading with full validation. Every accessor, bufferView, index and
/// value is checked before use; errors are InvalidScene naming the glTF path
/// (`accessors[7]: reads 48 bytes past the end of bufferViews[3]`).
#include <cstdint>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace pbgi {

/// Limits applied while loading, so a hostile file cannot make us allocate without bound.
struct LoadLimits {
    uint64_t max_file_bytes = 1ull << 30;       ///< whole file / buffer
    uint64_t max_triangles = 50'000'000;        ///< after flattening instances
    uint64_t max_texture_pixels = 64ull << 20;  ///< per texture (width x height)
    int max_node_depth = 256;                   ///< node hierarchy depth
};

/// Loads a .gltf or .glb file. External URIs resolve only inside the file's folder (no absolute
/// paths, no `..`). Throws InvalidScene.
Scene load_gltf_file(const std::string& path, const LoadLimits& limits = {});

/// Loads a glTF from memory (GLB when it starts with the `glTF` magic, JSON otherwise). Only data
/// URIs and the GLB binary chunk are allowed as buffers and images. Throws InvalidScene.
Scene load_gltf_memory(const uint8_t* data, size_t size, const LoadLimits& limits = {});

}  // namespace pbgi
