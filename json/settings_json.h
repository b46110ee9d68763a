#pragma once
/// Settings as JSON: a request's `settings` object in, typed values out (parsed once, at the
/// edge), and the canonical typed form back to JSON for storage and the API's views.
#include <nlohmann/json.hpp>

#include "render/settings.h"

namespace pbgi {

/// The typed, validated values of a JSON settings object ({"bounces": 2, "cluster_sh": false}).
/// Numbers and booleans are taken as they are; strings are parsed as text (`"2"`, as a query
/// string or a hand-written file gives them). Throws InvalidSettings naming the key, for a
/// non-object, a nested value, an unknown key or a bad value.
SettingList settings_from_json(const nlohmann::json& j);

/// One value as JSON: a boolean, an integer, a number or a string.
nlohmann::json setting_json(const SettingValue& value);

/// A typed list as a JSON object.
nlohmann::json settings_to_json(const SettingList& values);

/// The canonical JSON form of `s` (settings_to_json(canonical_settings(s))): what the daemon
/// stores for a job and shows in its views, whichever route the job came by.
nlohmann::json canonical_json(const RenderSettings& s);

}  // namespace pbgi
