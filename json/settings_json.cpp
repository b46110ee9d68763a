#include "settings_json.h"

#include <limits>

#include "util/error.h"

namespace pbgi {

SettingList settings_from_json(const nlohmann::json& j) {
    if (!j.is_object()) throw InvalidSettings("settings", "must be a JSON object");
    SettingList out;
    for (const auto& [key, value] : j.items()) {
        if (value.is_string()) {
            out.emplace_back(key, parse_setting(key, value.get<std::string>()));
            continue;
        }
        SettingValue v;
        if (value.is_boolean())
            v = value.get<bool>();
        else if (value.is_number_unsigned() &&
                 value.get<uint64_t>() > uint64_t(std::numeric_limits<int64_t>::max()))
            v = value.get<double>();  // out of every integer row's range: refused as such
        else if (value.is_number_integer())
            v = value.get<int64_t>();
        else if (value.is_number())
            v = value.get<double>();
        else
            throw InvalidSettings(key, "must be a number, boolean or string");
        out.emplace_back(key, check_setting(key, v));
    }
    return out;
}

nlohmann::json setting_json(const SettingValue& value) {
    return std::visit([](const auto& x) { return nlohmann::json(x); }, value);
}

nlohmann::json settings_to_json(const SettingList& values) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [k, v] : values) out[k] = setting_json(v);
    return out;
}

nlohmann::json canonical_json(const RenderSettings& s) {
    return settings_to_json(canonical_settings(s));
}

}  // namespace pbgi
