#pragma once
/// JSON types of the glTF properties the loader reads. tinygltf 2.7 reads an optional property of
/// the wrong type as if it were absent (`"metallicFactor": "x"` becomes 1, `"indices": "3"` a
/// non-indexed primitive), so a broken file renders as something else. Core has no JSON library
/// (and Debian's compiled tinygltf keeps its parsed JSON to itself), so a small scanner here
/// checks only the types, before tinygltf sees the text.
#include <cstddef>

namespace pbgi {

/// Throws InvalidScene naming the property (`materials[0].pbrMetallicRoughness.metallicFactor:
/// expected a number`) when one the loader reads has the wrong JSON type. Text that is not valid
/// JSON is left for tinygltf to report.
void check_gltf_json_types(const char* text, size_t size);

}  // namespace pbgi
