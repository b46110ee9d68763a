#pragma once
/// Turns a JSON settings object into the key/value text pairs core's parser takes, so JSON stays
/// out of core.
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace pbgi {

/// Flattens {"bounces": 2, "cluster_sh": false} into {{"bounces","2"}, {"cluster_sh","false"}}.
/// Throws InvalidSettings for a non-object or a nested value.
std::vector<std::pair<std::string, std::string>> settings_pairs(const nlohmann::json& j);

}  // namespace pbgi
