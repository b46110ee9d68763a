#pragma once
/// Request bodies parsed strictly: a key given twice in one object is refused instead of the
/// last one silently winning (two parsers of the same body, a proxy's and ours, could otherwise
/// disagree about what was asked).
#include <string>

#include "util.h"

namespace pbgi::server {

/// Parses a JSON request body nested at most `max_depth` deep. Throws ApiError 400
/// `invalid_json` for empty or malformed text, too deep a nesting, or a duplicate key (`where`
/// is the key's path, as `settings.bounces`).
Json parse_json_body(const std::string& body, int max_depth);

}  // namespace pbgi::server
