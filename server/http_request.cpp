#include "http_request.h"

#include <sys/statvfs.h>

#include <algorithm>
#include <cctype>

#include "api_error.h"
#include "util.h"

namespace pbgi::server {

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string media_type(const httplib::Request& req) {
    std::string t = req.get_header_value("Content-Type");
    t = t.substr(0, t.find(';'));
    while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.pop_back();
    size_t b = 0;
    while (b < t.size() && std::isspace(static_cast<unsigned char>(t[b]))) ++b;
    return lower(t.substr(b));
}

std::string scene_format(const httplib::Request& req) {
    const std::string t = media_type(req);
    if (t == "model/gltf-binary") return "glb";
    if (t == "model/gltf+json") return "gltf";
    throw ApiError(415, "unsupported_media_type", "scenes are model/gltf-binary or model/gltf+json",
                   "Content-Type");
}

std::string path_id(const httplib::Request& req, size_t len, const char* what) {
    const std::string id = req.matches[1];
    if (!is_hex_id(id, len))
        throw ApiError(
            400, "invalid_id",
            std::string(what) + " ids are " + std::to_string(len) + " lowercase hex digits", "id");
    return id;
}

std::string idempotency_key(const httplib::Request& req) {
    std::string key = req.get_header_value("Idempotency-Key");
    if (key.size() > 128 ||
        !std::all_of(key.begin(), key.end(), [](char c) { return c > 0x20 && c < 0x7f; }))
        throw ApiError(400, "invalid_request", "Idempotency-Key is 1-128 printable characters",
                       "Idempotency-Key");
    return key;
}

void check_free_disk(const Config& config, uint64_t incoming) {
    struct statvfs st {};
    if (::statvfs(config.data_dir.c_str(), &st) != 0) return;
    const uint64_t free_bytes = uint64_t(st.f_bavail) * uint64_t(st.f_frsize);
    if (free_bytes < config.min_free_disk + incoming)
        throw ApiError(503, "insufficient_storage",
                       "the data folder has " + std::to_string(free_bytes >> 20) +
                           " MiB free, below --min-free-disk",
                       "", 60);
}

}  // namespace pbgi::server
