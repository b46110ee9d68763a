// .gltf + .bin + images -> one GLB (glTF 2.0 spec, section 4.4: a 12-byte header, a JSON chunk
// padded with spaces, a BIN chunk padded with zeros, both to 4 bytes).
#include "glb_pack.h"

#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>

#include "util/error.h"

namespace pbgi {
namespace {

using Json = nlohmann::json;

std::string read_bytes(const std::string& path, const std::string& where) {
    std::ifstream f(path, std::ios::binary);
    if (!f)
        throw InvalidScene(where, where == path ? "cannot open scene file" : "cannot open " + path);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

bool is_data_uri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

// The bytes of a base64 data URI (`data:...;base64,XXXX`).
std::string decode_data_uri(const std::string& uri, const std::string& where) {
    const auto comma = uri.find(',');
    if (comma == std::string::npos || uri.rfind(";base64", comma) == std::string::npos)
        throw InvalidScene(where, "data URI is not base64");
    std::string out;
    uint32_t acc = 0;
    int bits = 0;
    for (size_t i = comma + 1; i < uri.size(); ++i) {
        const char c = uri[i];
        int v;
        if (c >= 'A' && c <= 'Z')
            v = c - 'A';
        else if (c >= 'a' && c <= 'z')
            v = c - 'a' + 26;
        else if (c >= '0' && c <= '9')
            v = c - '0' + 52;
        else if (c == '+')
            v = 62;
        else if (c == '/')
            v = 63;
        else if (c == '=')
            break;
        else
            throw InvalidScene(where, "data URI has a character outside base64");
        acc = (acc << 6) | uint32_t(v);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out += char((acc >> bits) & 0xff);
        }
    }
    return out;
}

// A relative URI, percent-decoded, resolved in `folder`; absolute paths, schemes and `..` are
// refused as the loader refuses them.
std::string resolve(const std::string& folder, const std::string& uri, const std::string& where) {
    std::string path;
    for (size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '%' && i + 2 < uri.size()) {
            path += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            path += uri[i];
        }
    }
    if (path.empty() || path[0] == '/' || path.find('\\') != std::string::npos ||
        path.substr(0, path.find('/')).find(':') != std::string::npos)
        throw InvalidScene(where, "only relative paths inside the scene's folder: " + uri);
    for (size_t start = 0; start <= path.size();) {
        size_t end = path.find('/', start);
        if (end == std::string::npos) end = path.size();
        if (path.compare(start, end - start, "..") == 0)
            throw InvalidScene(where, "`..` components are refused: " + uri);
        start = end + 1;
    }
    return folder + path;
}

void pad(std::string& s, char with) {
    while (s.size() % 4 != 0) s += with;
}

void put_u32(std::string& s, uint32_t v) {
    for (int i = 0; i < 4; ++i) s += char((v >> (8 * i)) & 0xff);
}

std::string mime_type(const std::string& bytes, const std::string& where) {
    if (bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) return "image/png";
    if (bytes.size() >= 2 && uint8_t(bytes[0]) == 0xff && uint8_t(bytes[1]) == 0xd8)
        return "image/jpeg";
    throw InvalidScene(where, "an image that is neither PNG nor JPEG");
}

}  // namespace

std::string scene_upload_bytes(const std::string& path, bool* packed) {
    if (packed) *packed = false;
    std::string bytes = read_bytes(path, path);
    if (bytes.compare(0, 4, "glTF") == 0) return bytes;
    Json j = Json::parse(bytes, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return bytes;  // the daemon names what is wrong
    auto external = [](const Json& list) {
        if (!list.is_array()) return false;
        for (const Json& item : list)
            if (item.is_object() && item.contains("uri") && item["uri"].is_string() &&
                !is_data_uri(item["uri"].get<std::string>()))
                return true;
        return false;
    };
    if (!external(j.value("buffers", Json())) && !external(j.value("images", Json()))) return bytes;

    const auto slash = path.find_last_of('/');
    const std::string folder = slash == std::string::npos ? "" : path.substr(0, slash + 1);
    std::string bin;
    std::vector<uint64_t> base;
    if (j.contains("buffers")) {
        for (size_t i = 0; i < j["buffers"].size(); ++i) {
            const Json& b = j["buffers"][i];
            const std::string where = "buffers[" + std::to_string(i) + "]";
            if (!b.contains("uri") || !b["uri"].is_string())
                throw InvalidScene(where, "a .gltf buffer needs a uri");
            const std::string uri = b["uri"];
            std::string data =
                is_data_uri(uri) ? decode_data_uri(uri, where + ".uri")
                                 : read_bytes(resolve(folder, uri, where + ".uri"), where + ".uri");
            const uint64_t length = b.value("byteLength", uint64_t(0));
            if (length > data.size())
                throw InvalidScene(where, "byteLength " + std::to_string(length) + " but " + uri +
                                              " has " + std::to_string(data.size()) + " bytes");
            base.push_back(bin.size());
            bin.append(data, 0, size_t(length));
            pad(bin, '\0');  // 4-byte starts keep every accessor's alignment
        }
    }
    if (j.contains("bufferViews")) {
        for (size_t i = 0; i < j["bufferViews"].size(); ++i) {
            Json& v = j["bufferViews"][i];
            const uint64_t b = v.value("buffer", uint64_t(0));
            if (b >= base.size())
                throw InvalidScene("bufferViews[" + std::to_string(i) + "].buffer",
                                   "no buffer " + std::to_string(b));
            v["buffer"] = 0;
            v["byteOffset"] = base[b] + v.value("byteOffset", uint64_t(0));
        }
    }
    if (j.contains("images")) {
        for (size_t i = 0; i < j["images"].size(); ++i) {
            Json& img = j["images"][i];
            if (!img.contains("uri") || !img["uri"].is_string() ||
                is_data_uri(img["uri"].get<std::string>()))
                continue;
            const std::string where = "images[" + std::to_string(i) + "].uri";
            const std::string data = read_bytes(resolve(folder, img["uri"], where), where);
            if (!j.contains("bufferViews")) j["bufferViews"] = Json::array();
            j["bufferViews"].push_back(
                {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", data.size()}});
            bin += data;
            pad(bin, '\0');
            img.erase("uri");
            img["bufferView"] = j["bufferViews"].size() - 1;
            img["mimeType"] = mime_type(data, where);
        }
    }
    j["buffers"] = Json::array({{{"byteLength", bin.size()}}});

    std::string json = j.dump();
    pad(json, ' ');
    std::string glb = "glTF";
    put_u32(glb, 2);
    put_u32(glb, uint32_t(12 + 8 + json.size() + 8 + bin.size()));
    put_u32(glb, uint32_t(json.size()));
    glb += "JSON";
    glb += json;
    put_u32(glb, uint32_t(bin.size()));
    glb += std::string("BIN\0", 4);
    glb += bin;
    if (packed) *packed = true;
    return glb;
}

}  // namespace pbgi
