#pragma once
/// Every user-facing render knob, in one plain struct with defaults. The CLI and the daemon both
/// parse into it through parse_settings, which rejects unknown keys and out-of-range values.
#include <cstdint>
#include <string>
#include <utility>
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

/// Render settings. Step I (bake) depends only on the fields bake_key() lists.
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

    // Step II: the gather.
    double max_solid_angle = 0.03;  ///< cut: clusters below this solid angle (sr) are splatted
    int microbuffer_res = 8;        ///< pixels per cube-face side
    AreaLightMode area_lights = AreaLightMode::Sampled;
    /// Step I's surfel bounces (bounces >= 2) gather at receivers this many mean surfel spacings
    /// apart and interpolate the rest on the same surface (1 = at every surfel): about
    /// 1/bounce_spacing^2 of the surfels gather.
    double bounce_spacing = 6.0;
    int gather_spacing = 2;  ///< camera gathers at every Nth pixel, interpolated (1 = every sample)

    // Output.
    bool half_float = false;  ///< EXR as 16-bit half
    bool aovs = true;         ///< EXR carries direct, indirect, albedo, normal, depth layers

    std::string preset;  ///< the preset applied first, if any (informational)

    static constexpr int64_t kDefaultSurfels = 60000;
};

/// Parses key=value pairs (values as text: `0.01`, `true`, `surfels`). A `preset` key is applied
/// first; explicit keys override it. Throws InvalidSettings naming the key.
RenderSettings parse_settings(const std::vector<std::pair<std::string, std::string>>& pairs,
                              RenderSettings base = {});

/// Applies one key to `s`; throws InvalidSettings for an unknown key or bad value.
void apply_setting(RenderSettings& s, const std::string& key, const std::string& value);

/// Applies a named preset (draft, preview, final); throws InvalidSettings for another name.
void apply_preset(RenderSettings& s, const std::string& name);

/// The list of accepted keys, for help texts and the API schema.
std::vector<std::string> setting_keys();

/// Canonical text of the settings Step I depends on (cache key material): the geometry part,
/// then the lighting part.
std::string bake_key(const RenderSettings& s);
/// The settings Step I's geometry stage depends on (surfel density, leaf size).
std::string geometry_bake_key(const RenderSettings& s);
/// The settings Step I's lighting stage depends on (samples, bounces, SH, area lights, seed).
std::string lighting_bake_key(const RenderSettings& s);

/// Canonical text of all settings, for logs and stats.
std::string describe(const RenderSettings& s);

}  // namespace pbgi
