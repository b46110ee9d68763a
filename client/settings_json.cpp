#include "settings_json.h"

#include "util/error.h"

namespace pbgi {

std::vector<std::pair<std::string, std::string>> settings_pairs(const nlohmann::json& j) {
    if (!j.is_object()) throw InvalidSettings("settings", "must be a JSON object");
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& [key, value] : j.items()) {
        if (value.is_string())
            out.emplace_back(key, value.get<std::string>());
        else if (value.is_number() || value.is_boolean())
            out.emplace_back(key, value.dump());
        else
            throw InvalidSettings(key, "must be a number, boolean or string");
    }
    return out;
}

}  // namespace pbgi
