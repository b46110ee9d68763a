#include "settings_docs.h"

#include <cstdio>
#include <set>
#include <sstream>
#include <stdexcept>

#include "render/settings_table.h"
#include "settings_json.h"

namespace pbgi {
namespace {

const char* kPresetDoc = "applied first; explicit keys override it";

// A number as YAML 1.1 reads it back as one: an exponent needs a decimal point (1.0e-06).
std::string yaml_number(const SettingValue& v) {
    std::string t = setting_text(v);
    const size_t e = t.find('e');
    if (e != std::string::npos && t.find('.') == std::string::npos) t.insert(e, ".0");
    return t;
}

// A word bare when YAML keeps it a string, else quoted as JSON (valid YAML) would.
std::string yaml_word(const std::string& s) {
    static const std::set<std::string> special = {"y",   "n",    "yes",   "no",   "on",
                                                  "off", "true", "false", "null", "~"};
    bool bare = !s.empty() && !special.count(s) && s[0] >= 'a' && s[0] <= 'z';
    for (char c : s) bare = bare && ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_');
    return bare ? s : nlohmann::json(s).dump();
}

std::string yaml_value(const SettingSpec& r, const SettingValue& v) {
    if (r.type == SettingType::Int || r.type == SettingType::Double) return yaml_number(v);
    if (r.type == SettingType::Bool) return setting_text(v);
    return yaml_word(setting_text(v));
}

std::string join_words(const std::vector<std::string>& words, const char* quote) {
    std::string out;
    for (const std::string& w : words) out += (out.empty() ? "" : ", ") + (quote + w + quote);
    return out;
}

// A bound for people: 5 significant digits (12.566, 1e-06).
std::string short_number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.5g", v);
    return buf;
}

}  // namespace

std::string replace_generated(const std::string& text, const std::string& begin,
                              const std::string& end, const std::string& block) {
    std::istringstream in(text);
    std::string line, out;
    enum { Before, Inside, After } state = Before;
    while (std::getline(in, line)) {
        if (state == Inside && line.rfind(end, 0) == 0) {
            out += block;
            state = After;
        }
        if (state != Inside) out += line + "\n";
        if (state == Before && line.rfind(begin, 0) == 0) state = Inside;
    }
    if (state != After) throw std::runtime_error("no '" + begin + "' ... '" + end + "' lines");
    return out;
}

nlohmann::json settings_rows_json() {
    nlohmann::json rows = nlohmann::json::array();
    rows.push_back({{"key", "preset"},
                    {"type", "enum"},
                    {"stage", nullptr},
                    {"default", nullptr},
                    {"choices", preset_names()},
                    {"doc", kPresetDoc}});
    for (const SettingSpec& r : settings_table()) {
        nlohmann::json j = {{"key", r.key},
                            {"type", type_name(r.type)},
                            {"stage", stage_name(r.stage)},
                            {"default", setting_json(r.default_value())},
                            {"doc", r.doc}};
        if (r.type == SettingType::Int) {
            j["minimum"] = int64_t(r.lo);
            j["maximum"] = int64_t(r.hi);
        } else if (r.type == SettingType::Double) {
            j["minimum"] = r.lo;
            j["maximum"] = r.hi;
        }
        if (r.type == SettingType::Enum) j["choices"] = r.choices;
        rows.push_back(j);
    }
    return rows;
}

std::string settings_openapi_yaml() {
    std::string o =
        "    Settings:\n"
        "      type: object\n"
        "      description: >-\n"
        "        Render settings, generated from core's settings table (`pbgi settings "
        "--openapi`).\n"
        "        An unknown key or a bad value is refused (invalid_settings, naming the key). Job\n"
        "        views show every setting the job renders with. x-stage is the earliest part of a\n"
        "        render a key changes: geometry and lighting keys are the point-cloud cache's key\n"
        "        material, gather keys too when bounces > 1, photon keys when cloud_light=photons\n"
        "        and bounces > 1; camera and output keys never rebake.\n"
        "      additionalProperties: false\n"
        "      properties:\n";
    o += "        preset:\n          type: string\n          enum: [" +
         join_words(preset_names(), "") +
         "]\n          description: " + nlohmann::json(kPresetDoc).dump() + "\n";
    for (const SettingSpec& r : settings_table()) {
        o += "        " + r.key + ":\n";
        switch (r.type) {
            case SettingType::Int:
                o += "          type: integer\n          minimum: " + yaml_number(int64_t(r.lo)) +
                     "\n          maximum: " + yaml_number(int64_t(r.hi)) + "\n";
                break;
            case SettingType::Double:
                o += "          type: number\n          minimum: " + yaml_number(r.lo) +
                     "\n          maximum: " + yaml_number(r.hi) + "\n";
                break;
            case SettingType::Bool:
                o += "          type: boolean\n";
                break;
            case SettingType::Enum:
                o += "          type: string\n          enum: [";
                for (size_t i = 0; i < r.choices.size(); ++i)
                    o += (i ? ", " : "") + yaml_word(r.choices[i]);
                o += "]\n";
                break;
            case SettingType::String:
                o += "          type: string\n";
                break;
        }
        o += "          default: " + yaml_value(r, r.default_value()) + "\n";
        o += std::string("          x-stage: ") + stage_name(r.stage) + "\n";
        o += "          description: " + nlohmann::json(r.doc).dump() + "\n";
    }
    o += "      example: {preset: preview, bounces: 1}\n";
    return o;
}

std::string settings_markdown() {
    std::string o =
        "| key | default | range | stage | meaning |\n"
        "| --- | --- | --- | --- | --- |\n";
    o += "| `preset` | none | " + join_words(preset_names(), "`") + " | all | " + kPresetDoc +
         " |\n";
    for (const SettingSpec& r : settings_table()) {
        std::string def = setting_text(r.default_value()), range;
        switch (r.type) {
            case SettingType::Int:
                range = setting_text(int64_t(r.lo)) + " to " + setting_text(int64_t(r.hi));
                break;
            case SettingType::Double:
                range = short_number(r.lo) + " to " + short_number(r.hi);
                break;
            case SettingType::Bool:
                range = "bool";
                break;
            case SettingType::Enum:
                range = join_words(r.choices, "`");
                def = "`" + def + "`";
                break;
            case SettingType::String:
                range = "text";
                break;
        }
        o += "| `" + r.key + "` | " + def + " | " + range + " | " + stage_name(r.stage) + " | " +
             r.doc + " |\n";
    }
    return o;
}

std::string presets_markdown() {
    const std::vector<std::string>& names = preset_names();
    std::vector<RenderSettings> presets(names.size());
    for (size_t i = 0; i < names.size(); ++i) apply_preset(presets[i], names[i]);
    std::string o = "| key | default |";
    std::string rule = "| --- | --- |";
    for (const std::string& n : names) {
        o += " " + n + " |";
        rule += " --- |";
    }
    o += "\n" + rule + "\n";
    for (const SettingSpec& r : settings_table()) {
        const SettingValue def = r.default_value();
        bool differs = false;
        for (const RenderSettings& p : presets) differs = differs || r.get(p) != def;
        if (!differs) continue;
        // Doubles as %.5g (setting_text's round-trip form writes 100 as 1e+02); enums quoted.
        auto text = [&](const SettingValue& v) {
            if (const double* d = std::get_if<double>(&v)) return short_number(*d);
            return r.type == SettingType::Enum ? "`" + setting_text(v) + "`" : setting_text(v);
        };
        o += "| `" + r.key + "` | " + text(def) + " |";
        for (const RenderSettings& p : presets) o += " " + text(r.get(p)) + " |";
        o += "\n";
    }
    return o;
}

}  // namespace pbgi
