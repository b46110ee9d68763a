// The settings table (core/render/settings_table.h) and what derives from it: parsing and
// validation, the bake keys by stage, the canonical typed form and its JSON, and the committed
// docs (docs/settings.md table, OpenAPI schema), which must equal the generated text.
#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <utility>

#include "render/settings_table.h"
#include "settings_docs.h"
#include "settings_json.h"
#include "util/error.h"

using namespace pbgi;
using Json = nlohmann::json;

namespace {

// Counts an aggregate's members: the most values it can be brace-initialised from.
struct AnyMember {
    template <class T>
    constexpr operator T&() const noexcept;
};
template <class T, size_t... I>
constexpr auto brace_fits(std::index_sequence<I...>, int)
    -> decltype(T{(void(I), AnyMember{})...}, true) {
    return true;
}
template <class T, size_t... I>
constexpr bool brace_fits(std::index_sequence<I...>, ...) {
    return false;
}
template <class T, size_t N = 0>
constexpr size_t member_count() {
    if constexpr (brace_fits<T>(std::make_index_sequence<N + 1>{}, 0))
        return member_count<T, N + 1>();
    else
        return N;
}

// The bake keys as settings.cpp wrote them by hand before the table: the cache's file names
// derive from this text, so the table must reproduce it exactly.
std::string legacy_geometry_key(const RenderSettings& s) {
    std::ostringstream o;
    o.precision(17);
    o << "spacing=" << s.surfel_spacing << ";count=" << s.surfel_count << ";leaf=" << s.leaf_size
      << ";group=" << s.group_small_triangles << ";nondiffuse=" << int(s.nondiffuse)
      << ";lobes=" << s.vmf_lobes;
    return o.str();
}
std::string legacy_lighting_key(const RenderSettings& s) {
    std::ostringstream o;
    o.precision(17);
    o << "direct_samples=" << s.direct_samples << ";sh=" << s.cluster_sh
      << ";sh_tol=" << s.sh_tolerance << ";area=" << int(s.area_lights) << ";bounces=" << s.bounces
      << ";seed=" << s.seed;
    if (s.bounces > 1)
        o << ";msa=" << s.max_solid_angle << ";res=" << s.microbuffer_res
          << ";bounce_spacing=" << s.bounce_spacing;
    return o.str();
}

// Another valid value for a row (so that setting it changes the settings).
SettingValue other_value(const SettingSpec& r, const SettingValue& v) {
    switch (r.type) {
        case SettingType::Int: {
            const int64_t x = std::get<int64_t>(v);
            return x < int64_t(r.hi) ? x + 1 : x - 1;
        }
        case SettingType::Double: {
            const double x = std::get<double>(v);
            return x < r.hi ? std::min(r.hi, x * 1.5 + 0.01) : r.lo;
        }
        case SettingType::Bool:
            return !std::get<bool>(v);
        case SettingType::Enum:
            return r.choices[0] == std::get<std::string>(v) ? r.choices[1] : r.choices[0];
        case SettingType::String:
            return std::get<std::string>(v) + "x";
    }
    return v;
}

// The where() of the InvalidSettings that `f` throws ("" if it throws none).
template <class F>
std::string refused_key(F&& f) {
    try {
        f();
    } catch (const InvalidSettings& e) {
        return e.where();
    }
    return "";
}

// The lines of `path` after the one starting with `begin`, up to the one starting with `end`.
std::string generated_block(const std::string& path, const std::string& begin,
                            const std::string& end) {
    std::ifstream f(path);
    REQUIRE(f);
    std::string line, out;
    int state = 0;
    while (std::getline(f, line)) {
        if (state == 0 && line.rfind(begin, 0) == 0) {
            state = 1;
        } else if (state == 1 && line.rfind(end, 0) == 0) {
            state = 2;
            break;
        } else if (state == 1) {
            out += line + "\n";
        }
    }
    INFO(path << ": markers '" << begin << "' ... '" << end << "'");
    REQUIRE(state == 2);
    return out;
}

}  // namespace

TEST_CASE("settings table: one row per RenderSettings member", "[settings]") {
    // `preset` is the one member without a row: it names the preset applied, it sets nothing.
    REQUIRE(member_count<RenderSettings>() == settings_table().size() + 1);
    std::vector<std::string> keys;
    for (const SettingSpec& r : settings_table()) {
        CAPTURE(r.key);
        REQUIRE(find_setting(r.key) == &r);
        REQUIRE(!r.doc.empty());
        REQUIRE(r.doc.find('|') == std::string::npos);  // a markdown cell
        keys.push_back(r.key);
        // Each row reads and writes its own member: setting another value changes what get()
        // reads and nothing another row reads.
        RenderSettings s;
        const SettingValue v = other_value(r, r.default_value());
        REQUIRE(v != r.default_value());
        r.set(s, r.check(v));
        REQUIRE(r.get(s) == v);
        for (const SettingSpec& o : settings_table())
            if (&o != &r) REQUIRE(o.get(s) == o.default_value());
        if (r.type == SettingType::Enum) REQUIRE(r.choices.size() >= 2);
    }
    std::sort(keys.begin(), keys.end());
    REQUIRE(std::adjacent_find(keys.begin(), keys.end()) == keys.end());
}

TEST_CASE("settings: the bake keys' text is what it was before the table", "[settings]") {
    // Defaults, then every row moved off its default one at a time, at bounces 1 and 3.
    for (int bounces : {1, 3}) {
        RenderSettings base;
        base.bounces = bounces;
        std::vector<RenderSettings> cases = {base};
        for (const SettingSpec& r : settings_table()) {
            RenderSettings s = base;
            r.set(s, r.check(other_value(r, r.get(s))));
            cases.push_back(s);
        }
        for (const RenderSettings& s : cases) {
            CAPTURE(describe(s));
            // The photon route is new: its keys gain the photon rows (checked below). Surfel
            // area lights at bounces 1 gather in Step I, so their key gained the gather rows
            // (it once left them out and could serve a cloud lit at another microbuffer_res).
            if (bake_photons(s)) continue;
            if (s.area_lights == AreaLightMode::Surfels && s.bounces == 1) {
                REQUIRE(lighting_bake_key(s).rfind(legacy_lighting_key(s) + ";msa=", 0) == 0);
                continue;
            }
            REQUIRE(geometry_bake_key(s) == legacy_geometry_key(s));
            REQUIRE(lighting_bake_key(s) == legacy_lighting_key(s));
            REQUIRE(bake_key(s) == legacy_geometry_key(s) + ";" + legacy_lighting_key(s));
        }
    }
    REQUIRE(bake_key(RenderSettings{}) ==
            "spacing=0;count=0;leaf=8;group=0;nondiffuse=0;lobes=3;direct_samples=16;sh=1;"
            "sh_tol=0.050000000000000003;area=0;bounces=1;seed=0");
    RenderSettings photons;
    photons.bounces = 3;
    photons.cloud_light = CloudLight::Photons;
    REQUIRE(lighting_bake_key(photons) == legacy_lighting_key(photons) +
                                              ";cloud_light=1;photons=100000;photon_k=100;"
                                              "photon_radius=6;photon_spacing=3");
}

TEST_CASE("settings: a row's stage decides which bake key it enters", "[settings]") {
    for (int bounces : {1, 2}) {
        RenderSettings base;
        base.bounces = bounces;
        for (const SettingSpec& r : settings_table()) {
            if (r.key == "bounces" || r.key == "area_lights") continue;  // move bake_gathers()
            RenderSettings s = base;
            r.set(s, r.check(other_value(r, r.get(s))));
            CAPTURE(r.key, bounces);
            const bool geometry = r.stage == SettingStage::Geometry;
            const bool lighting = r.stage == SettingStage::Lighting ||
                                  (r.stage == SettingStage::Gather && bake_gathers(base)) ||
                                  (r.stage == SettingStage::Photon && bake_photons(s));
            REQUIRE((geometry_bake_key(s) != geometry_bake_key(base)) == geometry);
            REQUIRE((lighting_bake_key(s) != lighting_bake_key(base)) == lighting);
            REQUIRE(describe(s) != describe(base));
        }
    }
    RenderSettings one, two;
    two.bounces = 2;
    REQUIRE(!bake_gathers(one));
    REQUIRE(bake_gathers(two));
    REQUIRE(lighting_bake_key(two).find(";msa=") != std::string::npos);
    RenderSettings surfel_lights = one;
    surfel_lights.area_lights = AreaLightMode::Surfels;
    REQUIRE(bake_gathers(surfel_lights));
    RenderSettings finer = surfel_lights;
    finer.microbuffer_res = 16;
    REQUIRE(lighting_bake_key(finer) != lighting_bake_key(surfel_lights));
    // On the photon route every photon row enters the lighting key, and nothing else changes.
    RenderSettings photons = two;
    photons.cloud_light = CloudLight::Photons;
    REQUIRE(bake_photons(photons));
    for (const SettingSpec& r : settings_table()) {
        if (r.stage != SettingStage::Photon || r.key == "cloud_light") continue;
        RenderSettings s = photons;
        r.set(s, r.check(other_value(r, r.get(s))));
        CAPTURE(r.key);
        REQUIRE(lighting_bake_key(s) != lighting_bake_key(photons));
        REQUIRE(geometry_bake_key(s) == geometry_bake_key(photons));
    }
}

TEST_CASE("settings: needs_point_cloud is PBGI with a bounce", "[settings]") {
    RenderSettings s;
    REQUIRE(needs_point_cloud(s));
    s.bounces = 0;
    REQUIRE(!needs_point_cloud(s));
    s.bounces = 3;
    s.method = RenderMethod::PathTrace;
    REQUIRE(!needs_point_cloud(s));
}

TEST_CASE("settings: every row's range and choices are enforced, naming the key", "[settings]") {
    for (const SettingSpec& r : settings_table()) {
        CAPTURE(r.key);
        auto refused_text = [&](const std::string& t) {
            return refused_key([&] { parse_setting(r.key, t); });
        };
        switch (r.type) {
            case SettingType::Int:
                REQUIRE(parse_setting(r.key, setting_text(int64_t(r.lo))) ==
                        SettingValue(int64_t(r.lo)));
                REQUIRE(parse_setting(r.key, setting_text(int64_t(r.hi))) ==
                        SettingValue(int64_t(r.hi)));
                REQUIRE(refused_text(setting_text(int64_t(r.lo) - 1)) == r.key);
                REQUIRE(refused_text(setting_text(int64_t(r.hi) + 1)) == r.key);
                REQUIRE(refused_text(setting_text(r.lo + 0.5)) == r.key);  // not an integer
                REQUIRE(check_setting(r.key, r.lo) == SettingValue(int64_t(r.lo)));  // 4.0 is 4
                break;
            case SettingType::Double:
                REQUIRE(parse_setting(r.key, setting_text(r.lo)) == SettingValue(r.lo));
                REQUIRE(parse_setting(r.key, setting_text(r.hi)) == SettingValue(r.hi));
                REQUIRE(refused_text(setting_text(r.lo - 1e-3 * (r.hi - r.lo) - 1e-9)) == r.key);
                REQUIRE(refused_text(setting_text(r.hi * 1.001 + 1.0)) == r.key);
                REQUIRE(refused_text("inf") == r.key);
                REQUIRE(refused_text("nan") == r.key);
                break;
            case SettingType::Bool:
                for (const char* t : {"true", "on", "1"})
                    REQUIRE(parse_setting(r.key, t) == SettingValue(true));
                for (const char* t : {"false", "off", "0"})
                    REQUIRE(parse_setting(r.key, t) == SettingValue(false));
                REQUIRE(refused_text("yes") == r.key);
                REQUIRE(refused_key([&] { check_setting(r.key, int64_t(2)); }) == r.key);
                break;
            case SettingType::Enum:
                for (const std::string& c : r.choices)
                    REQUIRE(parse_setting(r.key, c) == SettingValue(c));
                REQUIRE(refused_text("bogus") == r.key);
                REQUIRE(refused_key([&] { check_setting(r.key, int64_t(0)); }) == r.key);
                break;
            case SettingType::String:
                break;
        }
        REQUIRE(refused_text("") == (r.type == SettingType::String ? "" : r.key));
    }
    REQUIRE(refused_key([] { parse_setting("bounce", "2"); }) == "bounce");
    REQUIRE(refused_key([] { parse_setting("preset", "best"); }) == "preset");
    REQUIRE(refused_key([] { parse_settings({{"spp", "4"}, {"leaf_size", "0"}}); }) == "leaf_size");
}

TEST_CASE("settings: a preset applies first and explicit keys override it", "[settings]") {
    // Any order of the pairs: the preset never overrides an explicit key.
    for (bool preset_last : {false, true}) {
        std::vector<std::pair<std::string, std::string>> pairs = {{"spp", "3"}};
        pairs.insert(preset_last ? pairs.end() : pairs.begin(), {"preset", "draft"});
        const RenderSettings s = parse_settings(pairs);
        RenderSettings draft;
        apply_preset(draft, "draft");
        REQUIRE(s.spp == 3);
        REQUIRE(s.gather_spacing == draft.gather_spacing);
        REQUIRE(s.surfel_count == draft.surfel_count);
        REQUIRE(s.preset == "draft");
        SettingList typed = {{"spp", int64_t(3)}};
        typed.insert(preset_last ? typed.end() : typed.begin(), {"preset", std::string("draft")});
        REQUIRE(canonical_settings(apply_settings(typed)) == canonical_settings(s));
    }
}

TEST_CASE("settings: the canonical typed form round-trips through text and JSON", "[settings]") {
    RenderSettings s = parse_settings({{"preset", "preview"},
                                       {"bounces", "3"},
                                       {"max_solid_angle", "0.07"},
                                       {"method", "pathtrace"},
                                       {"cluster_sh", "off"},
                                       {"seed", "4294967295"},
                                       {"surfel_spacing", "0.1"}});
    for (const RenderSettings& x : {RenderSettings{}, s}) {
        const SettingList c = canonical_settings(x);
        REQUIRE(c.size() == settings_table().size() + (x.preset.empty() ? 0 : 1));
        REQUIRE(canonical_settings(apply_settings(c)) == c);
        // Text: each value's text parses back to the same value.
        std::vector<std::pair<std::string, std::string>> text;
        for (const auto& [k, v] : c) {
            REQUIRE(parse_setting(k, setting_text(v)) == v);
            text.emplace_back(k, setting_text(v));
        }
        REQUIRE(canonical_settings(parse_settings(text)) == c);
        // JSON: typed values, back to the same list (as a set: a JSON object sorts its keys).
        const Json j = canonical_json(x);
        REQUIRE(j.size() == c.size());
        REQUIRE(j.at("bounces").is_number_integer());
        REQUIRE(j.at("max_solid_angle").is_number_float());
        REQUIRE(j.at("cluster_sh").is_boolean());
        REQUIRE(j.at("method").is_string());
        REQUIRE(canonical_settings(apply_settings(settings_from_json(j))) == c);
        REQUIRE(bake_key(apply_settings(settings_from_json(j))) == bake_key(x));
    }
    REQUIRE(describe(s).rfind("preset=preview ", 0) == 0);
    REQUIRE(describe(s).find(" max_solid_angle=0.07 ") != std::string::npos);
}

TEST_CASE("settings JSON: typed values and their text are the same settings", "[settings]") {
    // /v1/jobs sends numbers, /v1/render's query string and hand-written files send text: both
    // must come out as the same typed values.
    const Json typed = {
        {"spp", 4},         {"bounces", 2}, {"cluster_sh", false}, {"max_solid_angle", 0.1},
        {"method", "pbgi"}, {"aovs", true}, {"surfel_spacing", 2}, {"preset", "final"}};
    const Json text = {
        {"spp", "4"},       {"bounces", "2.0"}, {"cluster_sh", "off"},   {"max_solid_angle", "0.1"},
        {"method", "pbgi"}, {"aovs", "1"},      {"surfel_spacing", "2"}, {"preset", "final"}};
    const SettingList a = settings_from_json(typed), b = settings_from_json(text);
    REQUIRE(a == b);
    REQUIRE(settings_to_json(a) == settings_to_json(b));
    REQUIRE(settings_to_json(a).at("surfel_spacing").is_number_float());
    REQUIRE(settings_to_json(b).at("bounces") == 2);
    REQUIRE(settings_from_json(Json{{"spp", 4.0}}) == SettingList{{"spp", int64_t(4)}});
    REQUIRE(settings_from_json(Json{{"aovs", 0}}) == SettingList{{"aovs", false}});
    REQUIRE(refused_key([] { settings_from_json(Json{{"spp", 4.5}}); }) == "spp");
    REQUIRE(refused_key([] { settings_from_json(Json{{"spp", 0}}); }) == "spp");
    REQUIRE(refused_key([] {
                settings_from_json(Json{{"seed", 18446744073709551615ull}});
            }) == "seed");
    REQUIRE(refused_key([] { settings_from_json(Json{{"seed", -1}}); }) == "seed");
    REQUIRE(refused_key([] { settings_from_json(Json{{"bounces", {1}}}); }) == "bounces");
    REQUIRE(refused_key([] { settings_from_json(Json{{"method", 1}}); }) == "method");
    REQUIRE(refused_key([] { settings_from_json(Json{{"bounce", 1}}); }) == "bounce");
    REQUIRE(refused_key([] { settings_from_json(Json{{"preset", true}}); }) == "preset");
    REQUIRE(refused_key([] { settings_from_json(Json::array()); }) == "settings");
}

TEST_CASE("settings docs: docs/settings.md and api/openapi.yaml hold the generated table",
          "[settings]") {
    // After changing a row: `pbgi settings --update-docs .` rewrites both blocks.
    const std::string root = PBGI_SOURCE_DIR;
    CHECK(generated_block(root + "/docs/settings.md", kMarkdownBegin, kMarkdownEnd) ==
          settings_markdown());
    CHECK(generated_block(root + "/docs/settings.md", kPresetsBegin, kPresetsEnd) ==
          presets_markdown());
    CHECK(generated_block(root + "/api/openapi.yaml", kOpenapiBegin, kOpenapiEnd) ==
          settings_openapi_yaml());
    // `pbgi settings --update-docs` (replace_generated) rewrites the block and nothing else.
    std::ifstream f(root + "/docs/settings.md");
    std::stringstream doc;
    doc << f.rdbuf();
    const std::string stale = replace_generated(doc.str(), kMarkdownBegin, kMarkdownEnd,
                                                "| `old_key` | 1 | 0 to 2 | camera | gone |\n");
    REQUIRE(stale != doc.str());
    REQUIRE(stale.find("`old_key`") != std::string::npos);
    REQUIRE(replace_generated(stale, kMarkdownBegin, kMarkdownEnd, settings_markdown()) ==
            doc.str());
    REQUIRE_THROWS(replace_generated("no markers\n", kMarkdownBegin, kMarkdownEnd, "x\n"));
    // Every key is documented in both, once.
    const std::string md = settings_markdown(), yaml = settings_openapi_yaml();
    for (const std::string& k : setting_keys()) {
        CAPTURE(k);
        REQUIRE(md.find("| `" + k + "` |") != std::string::npos);
        REQUIRE(yaml.find("\n        " + k + ":\n") != std::string::npos);
    }
    REQUIRE(settings_rows_json().size() == setting_keys().size());
}
