#pragma once
/// Request helpers the routes share: media types, path ids, headers, and the free-disk check
/// that new work passes.
#include <httplib.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "config.h"

namespace pbgi::server {

constexpr size_t kSceneIdLength = 64;  ///< scene id: SHA-256 hex
constexpr size_t kJobIdLength = 32;    ///< job id: 128 random bits as hex

/// `s` in lowercase (ASCII).
std::string lower(std::string s);

/// The Content-Type's media type without parameters, lowercased.
std::string media_type(const httplib::Request& req);

/// "glb" or "gltf" from the Content-Type; 415 otherwise.
std::string scene_format(const httplib::Request& req);

/// The id in the path's first group, checked to be `len` lowercase hex digits (`what`: "job").
std::string path_id(const httplib::Request& req, size_t len, const char* what);

/// The Idempotency-Key header ("" when absent); 400 when it is not 1-128 printable characters.
std::string idempotency_key(const httplib::Request& req);

/// New work is refused (503) while the data folder is nearly full, rather than failing
/// half-written; `incoming` is the bytes about to be stored.
void check_free_disk(const Config& config, uint64_t incoming);

}  // namespace pbgi::server
