#pragma once
/// The bearer-token check of a daemon started with --token-file.
#include <string>

namespace pbgi::server {

/// True when an Authorization header value carries `token` under the Bearer scheme. The scheme
/// is case-insensitive (RFC 9110 11.1) and one or more spaces follow it. The comparison takes
/// the same time whatever the guess: both sides are hashed to 32 bytes first, so neither a
/// length mismatch nor the first differing byte returns early.
bool bearer_matches(const std::string& authorization, const std::string& token);

}  // namespace pbgi::server
