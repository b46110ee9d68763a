#include "render/settings.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "render/settings_table.h"
#include "util/error.h"

namespace pbgi {
namespace {

const SettingSpec& spec_of(const std::string& key) {
    if (const SettingSpec* r = find_setting(key)) return *r;
    std::string keys;
    for (const auto& k : setting_keys()) keys += (keys.empty() ? "" : ", ") + k;
    throw InvalidSettings(key, "unknown setting (known: " + keys + ")");
}

std::string check_preset(const std::string& name) {
    for (const std::string& p : preset_names())
        if (p == name) return name;
    throw InvalidSettings("preset", "'" + name + "' is not draft, preview or final");
}

// A value as a bake key has always spelled it: booleans 1/0, an enum by its index, doubles to
// 17 digits (so two keys are equal only when the values are).
void bake_text(std::ostream& o, const SettingSpec& r, const SettingValue& v) {
    if (r.type == SettingType::Enum) {
        for (size_t i = 0; i < r.choices.size(); ++i)
            if (r.choices[i] == std::get<std::string>(v)) o << i;
        return;
    }
    std::visit([&](const auto& x) { o << x; }, v);
}

// The rows of one stage as `name=value;...`, in table order.
std::string stage_key(const RenderSettings& s, SettingStage stage) {
    std::ostringstream o;
    o.precision(17);
    bool first = true;
    for (const SettingSpec& r : settings_table()) {
        if (r.stage != stage) continue;
        o << (first ? "" : ";") << r.bake_name << "=";
        bake_text(o, r, r.get(s));
        first = false;
    }
    return o.str();
}

}  // namespace

void apply_preset(RenderSettings& s, const std::string& name) {
    // Presets name a target error: adaptive sampling (noise_threshold) stops each pixel there and
    // spp is only the ceiling, so edges and penumbras get samples and flat walls do not. Picked on
    // the bench suite (bench/suite: 7 scenes, 128x128, bounces 1, against 4096-spp Cycles), where
    // error falls and time rises draft -> preview -> final on every scene. Cornell, bounces 1,
    // cold CPU, one thread, loaded machine: draft 0.28 s / 3.4e-4, preview 0.78 s / 1.1e-4,
    // final 1.9 s / 3.5e-5 (bench/results/suite.md; draft's predates issue 13's change below).
    if (name == "draft") {
        s.spp = 64;
        s.noise_threshold = 0.08;
        // Draft's worst 8x8 blocks had three causes (docs/artifacts.md): res 4's 22-degree pixels
        // and msa 0.3's clusters (indirect's floor by the tall box), 5000 surfels (sun_room's
        // floor by the lit box) and spacing 16's anchors (interior's wall under the ceiling).
        // Res 6 / 10000 / spacing 8 / msa 0.25, against 4096-spp Cycles (bounces 1, 128x128, one
        // thread): Cornell 10.7 -> 5.5%, sun_room 17.2 -> 12.0%, indirect 33.3 -> 21.8%, interior
        // 18.3 -> 5.8%; cornell_small 12.0 -> 5.4%, bright_emitter 4.7 -> 1.8% (checked, not
        // tuned); median CPU 0.17-0.33 -> 0.22-0.41 s, 0.40-0.50x preview's (glossy 0.57x).
        // Res 5 was as good but its horizon row straddles the side faces: +6.8% in the furnace.
        s.gather_spacing = 8;
        s.gather_tolerance = 100.0;  // coarse anchors wherever they lie on the same surface
        s.direct_samples = 1;
        s.surfel_count = 10000;
        s.microbuffer_res = 6;
        s.max_solid_angle = 0.25;
        s.bounce_spacing = 2.0;
    } else if (name == "preview") {
        s.spp = 256;
        s.noise_threshold = 0.04;
        s.gather_spacing = 8;
        // 0.5 -> 0.2 lowered the worst 8x8 block on all five measured suite scenes (Cornell 4.1 ->
        // 3.6%, indirect 22.9 -> 18.4%, interior 5.0 -> 4.8%) for 4-40% more CPU
        // (docs/artifacts.md).
        s.gather_tolerance = 0.2;
        s.direct_samples = 1;
        s.surfel_count = 15000;
        s.microbuffer_res = 6;
        s.max_solid_angle = 0.1;
        s.bounce_spacing = 3.0;
    } else if (name == "final") {
        s.spp = 1024;
        s.noise_threshold = 0.015;
        s.gather_spacing = 4;
        s.gather_tolerance = 0.3;
        s.direct_samples = 1;
        s.surfel_count = 60000;
        s.microbuffer_res = 8;
        s.max_solid_angle = 0.03;
        s.bounce_spacing = 6.0;
    } else {
        throw InvalidSettings("preset", "'" + name + "' is not draft, preview or final");
    }
    // Multi-bounce clouds from the photon map (it changes nothing at bounces 1). On six suite
    // scenes at bounces 4 (128x128, one thread, against 4096-spp Cycles) it cut the cold CPU by
    // 10-35% at each preset for relMSE within -7% .. +23% of surfel bounces, and the worst 8x8
    // block on the Cornell box from 10% to 2% at final; draft's 25k photons cost what its
    // surfel bounces did at 25-35% less time.
    s.cloud_light = CloudLight::Photons;
    if (name == "draft") s.photon_count = 25'000;
    s.preset = name;
}

const std::vector<std::string>& preset_names() {
    static const std::vector<std::string> names = {"draft", "preview", "final"};
    return names;
}

SettingValue parse_setting(const std::string& key, const std::string& text) {
    if (key == "preset") return check_preset(text);
    return spec_of(key).parse(text);
}

SettingValue check_setting(const std::string& key, const SettingValue& value) {
    if (key == "preset") {
        if (!std::holds_alternative<std::string>(value))
            throw InvalidSettings("preset", "'" + setting_text(value) + "' is not a preset name");
        return check_preset(std::get<std::string>(value));
    }
    return spec_of(key).check(value);
}

void apply_setting(RenderSettings& s, const std::string& key, const std::string& value) {
    if (key == "preset") return apply_preset(s, value);
    const SettingSpec& r = spec_of(key);
    r.set(s, r.parse(value));
}

void apply_setting(RenderSettings& s, const std::string& key, const SettingValue& value) {
    if (key == "preset") return apply_preset(s, std::get<std::string>(check_setting(key, value)));
    const SettingSpec& r = spec_of(key);
    r.set(s, r.check(value));
}

RenderSettings parse_settings(const std::vector<std::pair<std::string, std::string>>& pairs,
                              RenderSettings base) {
    for (const auto& [k, v] : pairs)
        if (k == "preset") apply_preset(base, v);
    for (const auto& [k, v] : pairs)
        if (k != "preset") apply_setting(base, k, v);
    return base;
}

RenderSettings apply_settings(const SettingList& values, RenderSettings base) {
    for (const auto& [k, v] : values)
        if (k == "preset") apply_setting(base, k, v);
    for (const auto& [k, v] : values)
        if (k != "preset") apply_setting(base, k, v);
    return base;
}

std::vector<std::string> setting_keys() {
    std::vector<std::string> keys = {"preset"};
    for (const SettingSpec& r : settings_table()) keys.push_back(r.key);
    return keys;
}

SettingList canonical_settings(const RenderSettings& s) {
    SettingList out;
    if (!s.preset.empty()) out.emplace_back("preset", s.preset);
    for (const SettingSpec& r : settings_table()) out.emplace_back(r.key, r.get(s));
    return out;
}

std::string setting_text(const SettingValue& value) {
    if (const bool* b = std::get_if<bool>(&value)) return *b ? "true" : "false";
    if (const int64_t* i = std::get_if<int64_t>(&value)) return std::to_string(*i);
    if (const double* d = std::get_if<double>(&value)) {
        // The shortest decimal that reads back as the same double.
        char buf[32];
        for (int precision = 1; precision <= 17; ++precision) {
            std::snprintf(buf, sizeof buf, "%.*g", precision, *d);
            if (std::strtod(buf, nullptr) == *d) break;
        }
        return buf;
    }
    return std::get<std::string>(value);
}

bool needs_point_cloud(const RenderSettings& s) {
    return s.method == RenderMethod::Pbgi && s.bounces >= 1;
}

bool bake_gathers(const RenderSettings& s) {
    return s.bounces > 1 || (s.area_lights == AreaLightMode::Surfels && s.bounces >= 1);
}

bool bake_photons(const RenderSettings& s) {
    return s.cloud_light == CloudLight::Photons && s.bounces > 1;
}

std::string geometry_bake_key(const RenderSettings& s) {
    return stage_key(s, SettingStage::Geometry);
}

std::string lighting_bake_key(const RenderSettings& s) {
    std::string key = stage_key(s, SettingStage::Lighting);
    // The multi-bounce cloud depends on the gather settings used for its bounces.
    if (bake_gathers(s)) key += ";" + stage_key(s, SettingStage::Gather);
    // Only the photon route reads the photon rows: the gather route's keys stay as they were.
    if (bake_photons(s)) key += ";" + stage_key(s, SettingStage::Photon);
    return key;
}

std::string bake_key(const RenderSettings& s) {
    return geometry_bake_key(s) + ";" + lighting_bake_key(s);
}

std::string describe(const RenderSettings& s) {
    std::string out;
    for (const auto& [k, v] : canonical_settings(s))
        out += (out.empty() ? "" : " ") + k + "=" + setting_text(v);
    return out;
}

}  // namespace pbgi
