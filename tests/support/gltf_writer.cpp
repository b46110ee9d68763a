#include "support/gltf_writer.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace pbgi::test {
namespace {

void put_be32(std::vector<uint8_t>& out, uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) out.push_back(uint8_t(v >> s));
}

void put_le32(std::vector<uint8_t>& out, uint32_t v) {
    for (int s = 0; s <= 24; s += 8) out.push_back(uint8_t(v >> s));
}

uint32_t crc32(const uint8_t* data, size_t n) {
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; ++i) {
        c ^= data[i];
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

void png_chunk(std::vector<uint8_t>& out, const char* type, const std::vector<uint8_t>& data) {
    put_be32(out, uint32_t(data.size()));
    std::vector<uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    out.insert(out.end(), body.begin(), body.end());
    put_be32(out, crc32(body.data(), body.size()));
}

Json with_buffer_uri(const Json& doc, const std::string& uri) {
    Json out = doc;
    if (out.contains("buffers") && !out["buffers"].empty() && !out["buffers"][0].contains("uri"))
        out["buffers"][0]["uri"] = uri;
    return out;
}

}  // namespace

GltfWriter::GltfWriter() {
    doc = Json::object();
    doc["asset"] = {{"version", "2.0"}, {"generator", "pbgi tests"}};
}

int GltfWriter::add(const std::string& array, const Json& object) {
    if (!doc.contains(array)) doc[array] = Json::array();
    doc[array].push_back(object);
    return int(doc[array].size() - 1);
}

int GltfWriter::add_view(const void* data, size_t bytes, int stride) {
    while (bin.size() % 4) bin.push_back(0);
    const size_t offset = bin.size();
    const auto* p = static_cast<const uint8_t*>(data);
    bin.insert(bin.end(), p, p + bytes);
    if (!doc.contains("buffers")) doc["buffers"] = Json::array({Json::object()});
    doc["buffers"][0]["byteLength"] = bin.size();
    Json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
    if (stride) view["byteStride"] = stride;
    return add("bufferViews", view);
}

int GltfWriter::add_vec3(const std::vector<std::array<float, 3>>& values) {
    int view = add_view(values.data(), values.size() * sizeof(values[0]));
    std::array<float, 3> lo{1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f};
    for (const auto& v : values)
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], v[k]);
            hi[k] = std::max(hi[k], v[k]);
        }
    return add("accessors", {{"bufferView", view},
                             {"componentType", kFloat},
                             {"count", values.size()},
                             {"type", "VEC3"},
                             {"min", lo},
                             {"max", hi}});
}

int GltfWriter::add_vec2(const std::vector<std::array<float, 2>>& values) {
    int view = add_view(values.data(), values.size() * sizeof(values[0]));
    return add("accessors", {{"bufferView", view},
                             {"componentType", kFloat},
                             {"count", values.size()},
                             {"type", "VEC2"}});
}

int GltfWriter::add_indices(const std::vector<uint32_t>& indices, int component_type) {
    std::vector<uint8_t> bytes;
    for (uint32_t i : indices) {
        if (component_type == kUnsignedByte) bytes.push_back(uint8_t(i));
        if (component_type == kUnsignedShort) {
            bytes.push_back(uint8_t(i));
            bytes.push_back(uint8_t(i >> 8));
        }
        if (component_type == kUnsignedInt) put_le32(bytes, i);
    }
    int view = add_view(bytes.data(), bytes.size());
    return add("accessors", {{"bufferView", view},
                             {"componentType", component_type},
                             {"count", indices.size()},
                             {"type", "SCALAR"}});
}

int GltfWriter::add_mesh(const std::vector<std::array<float, 3>>& positions,
                         const std::vector<uint32_t>& indices, int material,
                         const std::vector<std::array<float, 3>>& normals,
                         const std::vector<std::array<float, 2>>& uvs) {
    Json prim = {{"attributes", {{"POSITION", add_vec3(positions)}}}, {"mode", 4}};
    if (!normals.empty()) prim["attributes"]["NORMAL"] = add_vec3(normals);
    if (!uvs.empty()) prim["attributes"]["TEXCOORD_0"] = add_vec2(uvs);
    if (!indices.empty()) prim["indices"] = add_indices(indices);
    if (material >= 0) prim["material"] = material;
    return add("meshes", {{"primitives", Json::array({prim})}});
}

int GltfWriter::add_png(const std::vector<uint8_t>& png, bool data_uri) {
    if (data_uri) return add("images", {{"uri", "data:image/png;base64," + base64(png)}});
    int view = add_view(png.data(), png.size());
    return add("images", {{"bufferView", view}, {"mimeType", "image/png"}});
}

int GltfWriter::add_scene(const std::vector<int>& roots) {
    int s = add("scenes", {{"nodes", roots}});
    doc["scene"] = s;
    return s;
}

std::string GltfWriter::gltf_text() const {
    return with_buffer_uri(doc, "data:application/octet-stream;base64," + base64(bin)).dump(1);
}

std::vector<uint8_t> GltfWriter::glb_bytes() const {
    std::string json = doc.dump();
    while (json.size() % 4) json += ' ';
    std::vector<uint8_t> payload = bin;
    while (payload.size() % 4) payload.push_back(0);
    std::vector<uint8_t> out = to_bytes("glTF");
    put_le32(out, 2);
    const size_t length = 12 + 8 + json.size() + (payload.empty() ? 0 : 8 + payload.size());
    put_le32(out, uint32_t(length));
    put_le32(out, uint32_t(json.size()));
    put_le32(out, 0x4E4F534A);  // JSON
    out.insert(out.end(), json.begin(), json.end());
    if (!payload.empty()) {
        put_le32(out, uint32_t(payload.size()));
        put_le32(out, 0x004E4942);  // BIN
        out.insert(out.end(), payload.begin(), payload.end());
    }
    return out;
}

void GltfWriter::write_gltf(const std::string& path) const {
    write_file(path, to_bytes(gltf_text()));
}

void GltfWriter::write_gltf_external(const std::string& path, const std::string& bin_file,
                                     const std::string& bin_uri) const {
    const std::string dir = path.substr(0, path.find_last_of('/') + 1);
    write_file(dir + bin_file, bin);
    write_file(path, to_bytes(with_buffer_uri(doc, bin_uri.empty() ? bin_file : bin_uri).dump(1)));
}

void GltfWriter::write_glb(const std::string& path) const { write_file(path, glb_bytes()); }

std::string base64(const std::vector<uint8_t>& bytes) {
    static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < bytes.size(); i += 3) {
        uint32_t v = uint32_t(bytes[i]) << 16;
        if (i + 1 < bytes.size()) v |= uint32_t(bytes[i + 1]) << 8;
        if (i + 2 < bytes.size()) v |= bytes[i + 2];
        out += table[(v >> 18) & 63];
        out += table[(v >> 12) & 63];
        out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? table[v & 63] : '=';
    }
    return out;
}

std::vector<uint8_t> encode_png(int width, int height, const std::vector<uint8_t>& rgba) {
    std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    std::vector<uint8_t> ihdr;
    put_be32(ihdr, uint32_t(width));
    put_be32(ihdr, uint32_t(height));
    ihdr.insert(ihdr.end(), {8, 6, 0, 0, 0});  // 8-bit RGBA, deflate, no interlace
    png_chunk(out, "IHDR", ihdr);

    std::vector<uint8_t> raw;  // each row: filter type 0, then the pixels
    for (int y = 0; y < height; ++y) {
        raw.push_back(0);
        raw.insert(raw.end(), rgba.begin() + size_t(y) * width * 4,
                   rgba.begin() + size_t(y + 1) * width * 4);
    }
    std::vector<uint8_t> z = {0x78, 0x01};
    for (size_t at = 0; at < raw.size() || at == 0; at += 65535) {
        const size_t n = std::min<size_t>(65535, raw.size() - at);
        z.push_back(at + n >= raw.size() ? 1 : 0);  // stored block, final flag on the last
        z.push_back(uint8_t(n));
        z.push_back(uint8_t(n >> 8));
        z.push_back(uint8_t(~n));
        z.push_back(uint8_t(~n >> 8));
        z.insert(z.end(), raw.begin() + at, raw.begin() + at + n);
        if (raw.empty()) break;
    }
    uint32_t a = 1, b = 0;
    for (uint8_t c : raw) {
        a = (a + c) % 65521;
        b = (b + a) % 65521;
    }
    put_be32(z, (b << 16) | a);
    png_chunk(out, "IDAT", z);
    png_chunk(out, "IEND", {});
    return out;
}

std::vector<uint8_t> to_bytes(const std::string& s) {
    return std::vector<uint8_t>(s.begin(), s.end());
}

void write_file(const std::string& path, const std::vector<uint8_t>& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace pbgi::test
