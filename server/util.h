#pragma once
/// Small helpers the daemon needs and core does not provide: hashes, ids, clocks, durable file
/// writes and a JSON nesting check that runs before any parser sees hostile input.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace pbgi::server {

using Json = nlohmann::json;

/// Lowercase hex SHA-256 of `n` bytes.
std::string sha256_hex(const void* data, size_t n);
inline std::string sha256_hex(std::string_view s) { return sha256_hex(s.data(), s.size()); }

/// Incremental SHA-256, for canonical bytes written in pieces (scene digests).
class Sha256 {
  public:
    Sha256();
    ~Sha256();
    Sha256(const Sha256&) = delete;
    Sha256& operator=(const Sha256&) = delete;
    void update(const void* data, size_t n);
    /// Lowercase hex of everything given so far; call once.
    std::string hex();

  private:
    void* ctx_;  // EVP_MD_CTX, kept out of the header
};

/// FNV-1a 64-bit hash (the cache file checksum).
uint64_t fnv1a64(const void* data, size_t n, uint64_t h = 0xcbf29ce484222325ull);

/// `bytes` random bytes from the OS as lowercase hex.
std::string random_hex(size_t bytes);

/// True when `s` is exactly `len` lowercase hex digits (the only id format we ever look up).
bool is_hex_id(std::string_view s, size_t len);

/// Milliseconds since the Unix epoch.
int64_t now_ms();

/// ISO 8601 UTC text for epoch milliseconds (`2024-05-01T12:00:00.123Z`); "" for 0.
std::string iso_time(int64_t ms);

/// Writes `data` to `path` through a temporary file in the same folder, fsync and rename, then
/// fsyncs the folder, so a crash leaves either the old file or the whole new one. Throws
/// OutputError (disk full, permissions).
void write_file_atomic(const std::string& path, const void* data, size_t n);

/// Reads a whole file; throws OutputError when it cannot be opened or read.
std::vector<uint8_t> read_file(const std::string& path);

/// Deepest nesting of `[`/`{` in JSON text (strings skipped), stopping early past `limit`.
int json_depth(std::string_view text, int limit);

/// dump() that never throws on invalid UTF-8 inside strings (it substitutes U+FFFD).
std::string dump_json(const Json& j, int indent = -1);

/// Parses byte sizes with an optional K/M/G/T suffix (powers of 1024); throws
/// std::invalid_argument.
uint64_t parse_bytes(const std::string& text);

/// Parses a count with an optional K/M/G/T suffix (powers of 1000) or an exponent (`1e11`);
/// throws std::invalid_argument (a sign, an unknown suffix).
double parse_count(const std::string& text);

}  // namespace pbgi::server
