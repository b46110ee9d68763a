#pragma once
/// The settings table as documentation: the OpenAPI schema of a `settings` object and the
/// table in docs/settings.md, generated from the rows (`pbgi settings --openapi / --markdown`); a
/// unit test checks that api/openapi.yaml and docs/settings.md hold exactly this text.
#include <nlohmann/json.hpp>
#include <string>

namespace pbgi {

/// The marker lines around the generated text in docs/settings.md and api/openapi.yaml (each marker
/// is a prefix of its line).
inline constexpr const char* kMarkdownBegin = "<!-- settings table: generated";
inline constexpr const char* kMarkdownEnd = "<!-- end of the settings table -->";
inline constexpr const char* kPresetsBegin = "<!-- presets table: generated";
inline constexpr const char* kPresetsEnd = "<!-- end of the presets table -->";
inline constexpr const char* kOpenapiBegin = "    # Settings: generated";
inline constexpr const char* kOpenapiEnd = "    # End of the generated Settings";

/// `text` with the lines between the line starting with `begin` and the line starting with `end`
/// replaced by `block`. Throws std::runtime_error when a marker is missing.
std::string replace_generated(const std::string& text, const std::string& begin,
                              const std::string& end, const std::string& block);

/// Every row as JSON (key, type, stage, default, minimum/maximum or choices, doc), `preset`
/// first: the settings list for tools and the API.
nlohmann::json settings_rows_json();

/// The `Settings:` entry of api/openapi.yaml's components.schemas, indented to sit there.
std::string settings_openapi_yaml();

/// docs/settings.md's settings table (markdown).
std::string settings_markdown();

/// docs/settings.md's presets table (markdown): every key a preset sets to other than its
/// default, with each preset's value, read from apply_preset itself.
std::string presets_markdown();

}  // namespace pbgi
