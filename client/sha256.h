#pragma once
/// SHA-256 through OpenSSL: the daemon's scene ids are the hex digest of the uploaded bytes.
#include <string>

namespace pbgi {

/// Lowercase hex SHA-256 of `data`.
std::string sha256_hex(const std::string& data);

/// Lowercase hex SHA-256 of a file's bytes, read in blocks. Throws InvalidScene naming it.
std::string sha256_file_hex(const std::string& path);

}  // namespace pbgi
