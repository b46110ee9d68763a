#pragma once
/// Bounds-checked reading of glTF accessors and bufferViews (internal to the glTF loader).
/// tinygltf 2.7.0 parses these objects but never checks them against the buffers, so every offset,
/// stride and count is checked here with overflow-safe 64-bit arithmetic before a byte is read.
#include <tiny_gltf.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pbgi {

/// A checked, read-only byte range inside a loaded glTF buffer.
struct ByteSpan {
    const uint8_t* data = nullptr;
    size_t size = 0;
};

/// Which component types a float attribute accepts besides FLOAT.
struct FloatAccessorRules {
    const char* semantic = "attribute";  ///< named in messages (`POSITION`, `TEXCOORD_0`)
    int type = TINYGLTF_TYPE_VEC3;       ///< required accessor type
    bool allow_normalized = false;       ///< normalized (u)int8/16 allowed (TEXCOORD_n)
};

/// Checks bufferViews[index] lies inside its buffer; throws InvalidScene naming `bufferViews[i]`.
void check_buffer_view(const tinygltf::Model& model, int index);

/// Checks accessors[index]'s types and that every element (and its sparse part) lies inside its
/// bufferView; throws InvalidScene naming `accessors[i]`. Reads no data.
void check_accessor(const tinygltf::Model& model, int index);

/// The bytes of bufferViews[index] after check_buffer_view; `referrer` names who points at it.
ByteSpan buffer_view_bytes(const tinygltf::Model& model, int index, const std::string& referrer);

/// Reads accessors[index] as floats (components per element given by rules.type), applying
/// normalization and sparse substitution. Refuses counts over `max_count` before allocating and
/// NaN/Inf values. `referrer` is the glTF path that references the accessor.
std::vector<float> read_float_accessor(const tinygltf::Model& model, int index,
                                       const FloatAccessorRules& rules, uint64_t max_count,
                                       const std::string& referrer);

/// Reads a SCALAR unsigned-integer accessor (indices), refusing counts over `max_count`.
std::vector<uint32_t> read_index_accessor(const tinygltf::Model& model, int index,
                                          uint64_t max_count, const std::string& referrer);

/// The element count of accessors[index] (after range-checking the index against `referrer`).
uint64_t accessor_count(const tinygltf::Model& model, int index, const std::string& referrer);

}  // namespace pbgi
