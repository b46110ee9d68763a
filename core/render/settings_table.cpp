#include "render/settings_table.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include "util/error.h"

namespace pbgi {
namespace {

using S = RenderSettings;
using Stage = SettingStage;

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

// "a", "a or b", "a, b or c": the names in an error message.
std::string one_of(const std::vector<std::string>& names) {
    std::string out;
    for (size_t i = 0; i < names.size(); ++i)
        out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
    return out;
}

// Row builders: each takes the key, the member, its range or choices, the stage, the doc and,
// for Step I rows, the name the bake keys have always used.
SettingSpec row(const char* key, SettingType type, Stage stage, const char* doc,
                const char* bake_name) {
    SettingSpec r;
    r.key = key;
    r.type = type;
    r.stage = stage;
    r.doc = doc;
    r.bake_name = bake_name ? bake_name : key;
    return r;
}

template <class T>
SettingSpec integer(const char* key, T S::*m, int64_t lo, int64_t hi, Stage stage, const char* doc,
                    const char* bake_name = nullptr) {
    SettingSpec r = row(key, SettingType::Int, stage, doc, bake_name);
    r.lo = double(lo);
    r.hi = double(hi);
    r.get = [m](const S& s) { return SettingValue(int64_t(s.*m)); };
    r.set = [m](S& s, const SettingValue& v) { s.*m = T(std::get<int64_t>(v)); };
    return r;
}

SettingSpec real(const char* key, double S::*m, double lo, double hi, Stage stage, const char* doc,
                 const char* bake_name = nullptr) {
    SettingSpec r = row(key, SettingType::Double, stage, doc, bake_name);
    r.lo = lo;
    r.hi = hi;
    r.get = [m](const S& s) { return SettingValue(s.*m); };
    r.set = [m](S& s, const SettingValue& v) { s.*m = std::get<double>(v); };
    return r;
}

SettingSpec boolean(const char* key, bool S::*m, Stage stage, const char* doc,
                    const char* bake_name = nullptr) {
    SettingSpec r = row(key, SettingType::Bool, stage, doc, bake_name);
    r.get = [m](const S& s) { return SettingValue(s.*m); };
    r.set = [m](S& s, const SettingValue& v) { s.*m = std::get<bool>(v); };
    return r;
}

// An enum member; `choices` name its enumerators in declaration order (value i is choices[i]).
template <class E>
SettingSpec choice(const char* key, E S::*m, std::vector<std::string> choices, Stage stage,
                   const char* doc, const char* bake_name = nullptr) {
    SettingSpec r = row(key, SettingType::Enum, stage, doc, bake_name);
    r.choices = std::move(choices);
    r.get = [m, names = r.choices](const S& s) { return SettingValue(names[size_t(s.*m)]); };
    r.set = [m, names = r.choices](S& s, const SettingValue& v) {
        for (size_t i = 0; i < names.size(); ++i)
            if (names[i] == std::get<std::string>(v)) s.*m = E(i);
    };
    return r;
}

// The table. Adding a setting: a member with its default in RenderSettings, and one row here in
// its stage's group (at the group's end for geometry, lighting and gather rows, so existing
// cache keys keep their text). Everything else derives from the row.
std::vector<SettingSpec> make_table() {
    return {
        // Geometry: Step I's surfels and octree (geometry_bake_key).
        real("surfel_spacing", &S::surfel_spacing, 0.0, 1e30, Stage::Geometry,
             "world units between surfels; overrides `surfel_count` when > 0", "spacing"),
        integer("surfel_count", &S::surfel_count, 0, 50'000'000, Stage::Geometry,
                "target surfel count (0 = the default, 60000)", "count"),
        integer("leaf_size", &S::leaf_size, 1, 256, Stage::Geometry, "surfels per octree leaf",
                "leaf"),
        boolean("group_small_triangles", &S::group_small_triangles, Stage::Geometry,
                "meshes finer than the spacing: small triangles share surfels so the bake places "
                "about `surfel_count`, not one per triangle (see Performance, large mesh)",
                "group"),
        choice("nondiffuse", &S::nondiffuse, {"vmf", "black"}, Stage::Geometry,
               "glossy surfels: diffuse + vMF lobes (NDPBGI), or black occluders (classic PBGI); "
               "reported `off` (stats `nondiffuse` 0) when no material is non-diffuse",
               "nondiffuse"),
        integer("vmf_lobes", &S::vmf_lobes, 1, 8, Stage::Geometry,
                "most vMF lobes per glossy surfel and per octree node", "lobes"),

        // Lighting: Step I's surfel radiance (lighting_bake_key).
        integer("direct_samples", &S::direct_samples, 1, 4096, Stage::Lighting,
                "shadow rays per emissive triangle per shading point"),
        boolean("cluster_sh", &S::cluster_sh, Stage::Lighting,
                "SH for curved clusters; false = aggregate disks everywhere (Aqsis)", "sh"),
        real("sh_tolerance", &S::sh_tolerance, 0.0, 10.0, Stage::Lighting,
             "relative radiance spread under which a curved cluster skips the power SH", "sh_tol"),
        choice("area_lights", &S::area_lights, {"sampled", "surfels"}, Stage::Lighting,
               "emitters as shadow-ray lights, or as surfels gathered by Step II", "area"),
        integer("bounces", &S::bounces, 0, 100, Stage::Lighting,
                "indirect bounces; 0 = direct only"),
        integer("seed", &S::seed, 0, 4294967295, Stage::Lighting, "sample pattern"),

        // Gather: every gather, Step I's too when bounces > 1.
        real("max_solid_angle", &S::max_solid_angle, 1e-6, 4.0 * M_PI, Stage::Gather,
             "the cut: clusters smaller than this (sr, at most 4 pi) are splatted whole", "msa"),
        integer("microbuffer_res", &S::microbuffer_res, 1, 128, Stage::Gather,
                "pixels per cube-face side", "res"),
        real("bounce_spacing", &S::bounce_spacing, 1.0, 64.0, Stage::Gather,
             "surfel bounces (bounces >= 2) gather at receivers this many surfel spacings apart "
             "(about 1/spacing^2 of the surfels) and interpolate the rest on the same surface; 1 = "
             "at every surfel"),

        // Photon: Step I's photon route, in lighting_bake_key when cloud_light=photons and
        // bounces > 1.
        choice("cloud_light", &S::cloud_light, {"gather", "photons"}, Stage::Photon,
               "where the surfels' bounces (bounces >= 2) come from: surfel-onto-surfel gathers, "
               "or a photon map's density estimate (Jensen's global map; direct light stays exact; "
               "Russian roulette ends photon paths, so a large `bounces` means until absorbed); "
               "every preset sets `photons`"),
        integer("photon_count", &S::photon_count, 1, 100'000'000, Stage::Photon,
                "photons emitted over all emitters (cloud_light=photons)", "photons"),
        integer("photon_k", &S::photon_k, 1, 4096, Stage::Photon,
                "nearest photons per surfel's density estimate (cloud_light=photons)"),
        real("photon_radius", &S::photon_radius, 0.01, 1000.0, Stage::Photon,
             "most radius of a surfel's density estimate, in mean surfel spacings "
             "(cloud_light=photons)"),
        real("photon_spacing", &S::photon_spacing, 1.0, 64.0, Stage::Photon,
             "surfels' density estimates at receivers this many surfel spacings apart, "
             "interpolated on the same surface; 1 = at every surfel (cloud_light=photons)"),

        // Camera: the camera pass only.
        choice("method", &S::method, {"pbgi", "pathtrace"}, Stage::Camera,
               "PBGI, or the reference path tracer"),
        integer("spp", &S::spp, 1, 65536, Stage::Camera,
                "camera samples per pixel (Owen-scrambled Sobol, box filter; the maximum when "
                "adaptive)"),
        integer("gather_spacing", &S::gather_spacing, 1, 16, Stage::Camera,
                "coarsest anchor grid of the camera gathers, refined by halves where needed, "
                "interpolated on the same surface (1 = a gather at every sample)"),
        real("gather_tolerance", &S::gather_tolerance, 0.0, 100.0, Stage::Camera,
             "an anchor serves samples within this x the harmonic mean distance its gather "
             "saw (smaller: more gathers near corners and contacts)"),
        real("noise_threshold", &S::noise_threshold, 0.0, 1.0, Stage::Camera,
             "adaptive sampling: a pixel stops at this relative standard error (relMSE scale); "
             "spp is then the maximum; 0 = spp everywhere"),

        // Output: the written file only.
        boolean("aovs", &S::aovs, Stage::Output,
                "EXR carries direct, indirect, emission, albedo, normal and depth layers"),
        boolean("half_float", &S::half_float, Stage::Output,
                "EXR as 16-bit half (saturates at 65504, with a warning)"),
    };
}

}  // namespace

SettingValue SettingSpec::parse(const std::string& text) const {
    switch (type) {
        case SettingType::Int:
            return parse_integer(key, text, int64_t(lo), int64_t(hi));
        case SettingType::Double:
            return parse_number(key, text, lo, hi);
        case SettingType::Bool:
            return parse_bool(key, text);
        case SettingType::Enum:
            for (const std::string& c : choices)
                if (c == text) return text;
            throw InvalidSettings(key, "'" + text + "' is not " + one_of(choices));
        case SettingType::String:
            return text;
    }
    return text;
}

SettingValue SettingSpec::check(const SettingValue& value) const {
    // A value of this row's own type is range-checked as it is; any other is read as its text,
    // with the text parser's rules and messages.
    if (type == SettingType::Int && std::holds_alternative<int64_t>(value)) {
        const int64_t v = std::get<int64_t>(value);
        if (double(v) < lo || double(v) > hi)
            throw InvalidSettings(key, std::to_string(v) + " is out of range [" +
                                           std::to_string(int64_t(lo)) + ", " +
                                           std::to_string(int64_t(hi)) + "]");
        return value;
    }
    if (type == SettingType::Double &&
        (std::holds_alternative<double>(value) || std::holds_alternative<int64_t>(value))) {
        const double v = std::holds_alternative<double>(value) ? std::get<double>(value)
                                                               : double(std::get<int64_t>(value));
        if (!std::isfinite(v))
            throw InvalidSettings(key, "'" + setting_text(value) + "' is not a number");
        if (v < lo || v > hi) {
            std::ostringstream m;
            m << setting_text(value) << " is out of range [" << lo << ", " << hi << "]";
            throw InvalidSettings(key, m.str());
        }
        return v;
    }
    if (type == SettingType::Bool && std::holds_alternative<bool>(value)) return value;
    return parse(setting_text(value));
}

const std::vector<SettingSpec>& settings_table() {
    static const std::vector<SettingSpec> table = make_table();
    return table;
}

const SettingSpec* find_setting(const std::string& key) {
    for (const SettingSpec& r : settings_table())
        if (r.key == key) return &r;
    return nullptr;
}

const char* stage_name(SettingStage stage) {
    switch (stage) {
        case SettingStage::Geometry:
            return "geometry";
        case SettingStage::Lighting:
            return "lighting";
        case SettingStage::Gather:
            return "gather";
        case SettingStage::Photon:
            return "photon";
        case SettingStage::Camera:
            return "camera";
        case SettingStage::Output:
            return "output";
    }
    return "?";
}

const char* type_name(SettingType type) {
    switch (type) {
        case SettingType::Int:
            return "integer";
        case SettingType::Double:
            return "number";
        case SettingType::Bool:
            return "boolean";
        case SettingType::Enum:
            return "enum";
        case SettingType::String:
            return "string";
    }
    return "?";
}

}  // namespace pbgi
