#pragma once
/// Every user-facing render knob, in one plain struct with defaults. Each member has one row in
/// the settings table (render/settings_table.h), from which parsing, validation, the bake keys,
/// describe() and the documentation derive. The CLI and the daemon both go through it, and it
/// rejects unknown keys and out-of-range values with a message naming the key.
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace pbgi {

enum class RenderMethod { Pbgi, PathTrace };
enum class AreaLightMode { Sampled, Surfels };
/// How Step I represents surfels of non-diffuse (glossy) materials (Daemen 2014, NDPBGI). In a
/// scene with no non-diffuse material neither applies and the bake reports `off` (stats count
/// `nondiffuse` = 0).
enum class NonDiffuseMode {
    Vmf,   ///< diffuse radiance plus up to vmf_lobes vMF lobes of reflected light (default)
    Black  ///< classic PBGI: glossy surfels send no light, they only occlude
};

/// Where Step I's surfels get their indirect (bounces >= 2) radiance.
enum class CloudLight {
    Gather,  ///< surfel-onto-surfel gathers, one per bounce (default)
    Photons  ///< a density estimate of a photon map (render/photon_light.h), Jensen's global map
};

/// Render settings. Step I (bake) depends only on the fields bake_key() lists. A new member needs
/// its row in settings_table.cpp (a test counts the members against the rows).
struct RenderSettings {
    RenderMethod method = RenderMethod::Pbgi;
    int spp = 1;              ///< camera samples per pixel (stratified, box filter)
    int direct_samples = 16;  ///< shadow rays per emissive triangle per shading point
    int bounces = 1;          ///< indirect bounces; 0 = direct only
    uint32_t seed = 0;        ///< sample pattern; renders are deterministic for a seed

    // Step I: the point cloud.
    double surfel_spacing = 0.0;  ///< world units; 0 = derived from surfel_count
    int64_t surfel_count = 0;     ///< target surfel count; 0 = the default (kDefaultSurfels)
    int leaf_size = 8;            ///< max surfels per octree leaf
    /// Triangles far smaller than the spacing share surfels when one surfel per triangle would
    /// overshoot surfel_count (pointcloud/triangle_groups.h); off: at least one per triangle.
    bool group_small_triangles = false;
    bool cluster_sh = true;      ///< SH clusters where radiance varies (false: disks everywhere)
    double sh_tolerance = 0.05;  ///< relative radiance spread below which a node keeps a disk
    NonDiffuseMode nondiffuse = NonDiffuseMode::Vmf;
    int vmf_lobes = 3;  ///< most vMF lobes per glossy surfel and per octree node (1..8)

    // Step I's photon route (cloud_light=photons; render/photon_light.h).
    CloudLight cloud_light = CloudLight::Gather;
    int64_t photon_count = 100'000;  ///< photons emitted over all emitters
    int photon_k = 100;              ///< nearest photons per surfel estimate
    double photon_radius = 6.0;      ///< most estimate radius, in mean surfel spacings
    /// Density estimates at receivers this many mean surfel spacings apart, interpolated between
    /// (render/bounce_receivers.h); cheaper than gathers, so denser than bounce_spacing
    double photon_spacing = 3.0;

    // Step II: the gather.
    double max_solid_angle = 0.03;  ///< cut: clusters below this solid angle (sr) are splatted
    int microbuffer_res = 8;        ///< pixels per cube-face side
    AreaLightMode area_lights = AreaLightMode::Sampled;
    /// Step I's surfel bounces (bounces >= 2) gather at receivers this many mean surfel spacings
    /// apart and interpolate the rest on the same surface (1 = at every surfel): about
    /// 1/bounce_spacing^2 of the surfels gather.
    double bounce_spacing = 6.0;
    int gather_spacing = 2;  ///< camera gathers at every Nth pixel, interpolated (1 = every sample)
    /// Anchors serve samples within this x the harmonic mean distance their gather saw
    /// (render/screen_irradiance.h); 0 refines down to every pixel.
    double gather_tolerance = 0.3;

    // Camera sampling.
    /// Adaptive sampling: a pixel stops once its relative standard error (relMSE's scale) is
    /// below this; spp is then the maximum. 0 = every pixel takes spp samples.
    double noise_threshold = 0.0;

    // Output.
    bool half_float = false;  ///< EXR as 16-bit half
    bool aovs = true;         ///< EXR carries direct, indirect, albedo, normal, depth layers

    std::string preset;  ///< the preset applied first, if any (informational)

    static constexpr int64_t kDefaultSurfels = 60000;
};

/// One setting's value, typed by its row: Int rows hold int64_t, Double rows double, Bool rows
/// bool, Enum and String rows the text (an Enum's choice by name).
using SettingValue = std::variant<bool, int64_t, double, std::string>;
/// Typed key/value pairs: settings as they travel from a request to the render, parsed once.
using SettingList = std::vector<std::pair<std::string, SettingValue>>;

/// Parses key=value pairs (values as text: `0.01`, `true`, `surfels`). A `preset` key is applied
/// first; explicit keys override it. Throws InvalidSettings naming the key.
RenderSettings parse_settings(const std::vector<std::pair<std::string, std::string>>& pairs,
                              RenderSettings base = {});

/// Applies typed values like parse_settings: a `preset` first, then the others in order. Each
/// value is validated (check_setting). Throws InvalidSettings naming the key.
RenderSettings apply_settings(const SettingList& values, RenderSettings base = {});

/// The typed value of `text` for `key` (`preset` or a table row), validated. Throws
/// InvalidSettings for an unknown key or a bad value.
SettingValue parse_setting(const std::string& key, const std::string& text);

/// `value` validated for `key` and converted to its row's type (an integral 4.0 for an Int row,
/// 2 for a Double row; text is parsed as parse_setting does). Throws InvalidSettings.
SettingValue check_setting(const std::string& key, const SettingValue& value);

/// Applies one key to `s`; throws InvalidSettings for an unknown key or bad value.
void apply_setting(RenderSettings& s, const std::string& key, const std::string& value);
/// Applies one typed value to `s` (validated as check_setting does).
void apply_setting(RenderSettings& s, const std::string& key, const SettingValue& value);

/// Applies a named preset (draft, preview, final); throws InvalidSettings for another name.
void apply_preset(RenderSettings& s, const std::string& name);

/// The preset names apply_preset accepts.
const std::vector<std::string>& preset_names();

/// The accepted keys (`preset`, then the table's rows in order), for help texts and errors.
std::vector<std::string> setting_keys();

/// The canonical typed form of `s`: `preset` when one was applied, then every row in table
/// order. apply_settings(canonical_settings(s)) == s.
SettingList canonical_settings(const RenderSettings& s);

/// The text of a value as parse_setting reads it back: true/false, integers, shortest
/// round-trip decimals, names.
std::string setting_text(const SettingValue& value);

/// Whether a render of `s` needs Step I's point cloud (PBGI with at least one bounce). The
/// renderer and the daemon's cache both ask this.
bool needs_point_cloud(const RenderSettings& s);

/// Whether Step I itself gathers (bounces > 1: the extra bounces run gathers over the cloud), so
/// that the gather-stage settings shape the lit cloud and enter lighting_bake_key.
bool bake_gathers(const RenderSettings& s);

/// Whether Step I lights its bounces from a photon map (cloud_light=photons and bounces > 1), so
/// that the photon-stage settings enter lighting_bake_key.
bool bake_photons(const RenderSettings& s);

/// Canonical text of the settings Step I depends on (cache key material): the geometry part,
/// then the lighting part.
std::string bake_key(const RenderSettings& s);
/// The settings Step I's geometry stage depends on: the table's geometry-stage rows.
std::string geometry_bake_key(const RenderSettings& s);
/// The settings Step I's lighting stage depends on: the lighting-stage rows, the gather-stage
/// rows when bake_gathers(s), and the photon-stage rows when bake_photons(s).
std::string lighting_bake_key(const RenderSettings& s);

/// Canonical text of all settings (key=value for each of canonical_settings), for logs and stats.
std::string describe(const RenderSettings& s);

}  // namespace pbgi
