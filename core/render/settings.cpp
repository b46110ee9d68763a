#include "render/settings.h"

#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include "util/error.h"

namespace pbgi {
namespace {

double parse_number(const std::string& key, const std::string& value, double lo, double hi) {
    double v = 0.0;
    const char* first = value.data();
    const char* last = value.data() + value.size();
    auto [ptr, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || ptr != last || !std::isfinite(v))
        throw InvalidSettings(key, "'" + value + "' is not a number");
    if (v < lo || v > hi) {
        std::ostringstream m;
        m << value << " is out of range [" << lo << ", " << hi << "]";
        throw InvalidSettings(key, m.str());
    }
    return v;
}

int64_t parse_integer(const std::string& key, const std::string& value, int64_t lo, int64_t hi) {
    int64_t v = 0;
    const char* last = value.data() + value.size();
    auto [ptr, ec] = std::from_chars(value.data(), last, v);
    if (ec != std::errc() || ptr != last) {
        // Accept integral JSON numbers written as 4.0.
        double d = parse_number(key, value, double(lo), double(hi));
        if (d != std::floor(d)) throw InvalidSettings(key, "'" + value + "' is not an integer");
        v = int64_t(d);
    }
    if (v < lo || v > hi)
        throw InvalidSettings(key, value + " is out of range [" + std::to_string(lo) + ", " +
                                       std::to_string(hi) + "]");
    return v;
}

bool parse_bool(const std::string& key, const std::string& value) {
    if (value == "true" || value == "1" || value == "on") return true;
    if (value == "false" || value == "0" || value == "off") return false;
    throw InvalidSettings(key, "'" + value + "' is not true or false");
}

using Setter = std::function<void(RenderSettings&, const std::string&, const std::string&)>;

const std::map<std::string, Setter>& setters() {
    static const std::map<std::string, Setter> table = {
        {"method",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             if (v == "pbgi")
                 s.method = RenderMethod::Pbgi;
             else if (v == "pathtrace")
                 s.method = RenderMethod::PathTrace;
             else
                 throw InvalidSettings(k, "'" + v + "' is not pbgi or pathtrace");
         }},
        {"spp", [](RenderSettings& s, const std::string& k,
                   const std::string& v) { s.spp = int(parse_integer(k, v, 1, 65536)); }},
        {"direct_samples",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.direct_samples = int(parse_integer(k, v, 1, 4096));
         }},
        {"bounces", [](RenderSettings& s, const std::string& k,
                       const std::string& v) { s.bounces = int(parse_integer(k, v, 0, 100)); }},
        {"seed",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.seed = uint32_t(parse_integer(k, v, 0, 4294967295));
         }},
        {"surfel_spacing",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.surfel_spacing = parse_number(k, v, 0.0, 1e30);
         }},
        {"surfel_count",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.surfel_count = parse_integer(k, v, 0, 50'000'000);
         }},
        {"leaf_size", [](RenderSettings& s, const std::string& k,
                         const std::string& v) { s.leaf_size = int(parse_integer(k, v, 1, 256)); }},
        {"group_small_triangles",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.group_small_triangles = parse_bool(k, v);
         }},
        {"cluster_sh", [](RenderSettings& s, const std::string& k,
                          const std::string& v) { s.cluster_sh = parse_bool(k, v); }},
        {"sh_tolerance",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.sh_tolerance = parse_number(k, v, 0.0, 10.0);
         }},
        {"max_solid_angle",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.max_solid_angle = parse_number(k, v, 1e-6, 4.0 * M_PI);
         }},
        {"microbuffer_res",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.microbuffer_res = int(parse_integer(k, v, 1, 128));
         }},
        {"area_lights",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             if (v == "sampled")
                 s.area_lights = AreaLightMode::Sampled;
             else if (v == "surfels")
                 s.area_lights = AreaLightMode::Surfels;
             else
                 throw InvalidSettings(k, "'" + v + "' is not sampled or surfels");
         }},
        {"bounce_spacing",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.bounce_spacing = parse_number(k, v, 1.0, 64.0);
         }},
        {"nondiffuse",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             if (v == "vmf")
                 s.nondiffuse = NonDiffuseMode::Vmf;
             else if (v == "black")
                 s.nondiffuse = NonDiffuseMode::Black;
             else
                 throw InvalidSettings(k, "'" + v + "' is not vmf or black (off is automatic)");
         }},
        {"vmf_lobes", [](RenderSettings& s, const std::string& k,
                         const std::string& v) { s.vmf_lobes = int(parse_integer(k, v, 1, 8)); }},
        {"gather_spacing",
         [](RenderSettings& s, const std::string& k, const std::string& v) {
             s.gather_spacing = int(parse_integer(k, v, 1, 16));
         }},
        {"half_float", [](RenderSettings& s, const std::string& k,
                          const std::string& v) { s.half_float = parse_bool(k, v); }},
        {"aovs", [](RenderSettings& s, const std::string& k,
                    const std::string& v) { s.aovs = parse_bool(k, v); }},
        {"preset",
         [](RenderSettings& s, const std::string&, const std::string& v) { apply_preset(s, v); }},
    };
    return table;
}

}  // namespace

void apply_preset(RenderSettings& s, const std::string& name) {
    // Points on the error/time front measured on the Cornell box at 128x128 against a 4096-spp
    // path-traced reference (README, "The trade"; bench/trade/run.sh). Camera sampling dominates
    // the error there, so the cheap presets buy spp with one shadow ray per emitter and sparse
    // gathers (the screen-space cache and per-pixel reuse keep gathers per pixel, not per sample).
    if (name == "draft") {  // measured 0.55 s CPU, relMSE 9.6e-4
        s.spp = 16;
        s.gather_spacing = 16;
        s.direct_samples = 1;
        s.surfel_count = 5000;
        s.microbuffer_res = 4;
        s.max_solid_angle = 0.3;
        s.bounce_spacing = 2.0;
    } else if (name == "preview") {  // measured 0.80 s CPU, relMSE 4.8e-4
        s.spp = 36;
        s.gather_spacing = 8;
        s.direct_samples = 1;
        s.surfel_count = 15000;
        s.microbuffer_res = 6;
        s.max_solid_angle = 0.1;
        s.bounce_spacing = 3.0;
    } else if (name == "final") {  // measured 1.98 s CPU, relMSE 2.9e-4
        s.spp = 16;
        s.gather_spacing = 4;
        s.direct_samples = 4;
        s.surfel_count = 60000;
        s.microbuffer_res = 8;
        s.max_solid_angle = 0.03;
        s.bounce_spacing = 6.0;
    } else {
        throw InvalidSettings("preset", "'" + name + "' is not draft, preview or final");
    }
    s.preset = name;
}

void apply_setting(RenderSettings& s, const std::string& key, const std::string& value) {
    auto it = setters().find(key);
    if (it == setters().end()) {
        std::string keys;
        for (const auto& k : setting_keys()) keys += (keys.empty() ? "" : ", ") + k;
        throw InvalidSettings(key, "unknown setting (known: " + keys + ")");
    }
    it->second(s, key, value);
}

RenderSettings parse_settings(const std::vector<std::pair<std::string, std::string>>& pairs,
                              RenderSettings base) {
    for (const auto& [k, v] : pairs)
        if (k == "preset") apply_preset(base, v);
    for (const auto& [k, v] : pairs)
        if (k != "preset") apply_setting(base, k, v);
    return base;
}

std::vector<std::string> setting_keys() {
    std::vector<std::string> keys;
    for (const auto& [k, _] : setters()) keys.push_back(k);
    return keys;
}

std::string geometry_bake_key(const RenderSettings& s) {
    std::ostringstream o;
    o.precision(17);
    o << "spacing=" << s.surfel_spacing << ";count=" << s.surfel_count << ";leaf=" << s.leaf_size
      << ";group=" << s.group_small_triangles << ";nondiffuse=" << int(s.nondiffuse)
      << ";lobes=" << s.vmf_lobes;  // which surfels are glossy, and the octree's lobe budget
    return o.str();
}

std::string lighting_bake_key(const RenderSettings& s) {
    std::ostringstream o;
    o.precision(17);
    o << "direct_samples=" << s.direct_samples << ";sh=" << s.cluster_sh
      << ";sh_tol=" << s.sh_tolerance << ";area=" << int(s.area_lights) << ";bounces=" << s.bounces
      << ";seed=" << s.seed;
    // The multi-bounce cloud depends on the gather settings used for its bounces.
    if (s.bounces > 1)
        o << ";msa=" << s.max_solid_angle << ";res=" << s.microbuffer_res
          << ";bounce_spacing=" << s.bounce_spacing;
    return o.str();
}

std::string bake_key(const RenderSettings& s) {
    return geometry_bake_key(s) + ";" + lighting_bake_key(s);
}

std::string describe(const RenderSettings& s) {
    std::ostringstream o;
    o << "method=" << (s.method == RenderMethod::Pbgi ? "pbgi" : "pathtrace") << " spp=" << s.spp
      << " bounces=" << s.bounces << " " << bake_key(s) << " max_solid_angle=" << s.max_solid_angle
      << " microbuffer_res=" << s.microbuffer_res << " gather_spacing=" << s.gather_spacing;
    return o.str();
}

}  // namespace pbgi
