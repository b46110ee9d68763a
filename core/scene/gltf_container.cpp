#include "scene/gltf_container.h"

#include <cstring>
#include <string>

#include "util/error.h"

namespace pbgi {
namespace {

uint32_t le32(const uint8_t* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

}  // namespace

bool has_glb_magic(const uint8_t* data, size_t size) {
    return size >= 4 && std::memcmp(data, "glTF", 4) == 0;
}

GlbLayout check_glb(const uint8_t* d, size_t n) {
    GlbLayout out;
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
    out.length = length;
    out.json_length = uint32_t(json_length);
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
    if (bin_at == length) return out;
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
    return out;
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
            if (++depth > kMaxGltfJsonDepth)
                throw InvalidScene("gltf", "JSON nested deeper than " +
                                               std::to_string(kMaxGltfJsonDepth) + " levels");
        } else if (c == '}' || c == ']') {
            --depth;
        }
    }
}

}  // namespace pbgi
