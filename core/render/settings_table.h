#pragma once
/// The settings table: one row per RenderSettings member (key, member, type, range or choices,
/// stage, one-line doc), in the spirit of pbrt-v4's ParameterDictionary. Parsing, validation,
/// the bake keys, describe(), the canonical typed form and the documentation (docs/settings.md,
/// OpenAPI schema: `pbgi settings --markdown / --openapi`) all read it, so a setting is one row.
#include <functional>
#include <string>
#include <vector>

#include "render/settings.h"

namespace pbgi {

/// A row's value type; it fixes the SettingValue alternative (Int: int64_t, Double: double,
/// Bool: bool, Enum and String: std::string).
enum class SettingType { Int, Double, Bool, Enum, String };

/// The earliest part of a render a setting changes. It decides the point-cloud cache keys, so
/// that a Step I setting cannot be left out of them:
enum class SettingStage {
    Geometry,  ///< Step I's surfels and octree shape: enters geometry_bake_key
    Lighting,  ///< Step I's surfel radiance: enters lighting_bake_key
    /// Every gather: the camera's, and Step I's own when it bounces, so it enters
    /// lighting_bake_key only when bake_gathers() (bounces > 1, or area_lights=surfels)
    Gather,
    /// Step I's photon map (cloud_light=photons): enters lighting_bake_key only when
    /// bake_photons() (photons and bounces > 1), so the gather route's keys are unchanged
    Photon,
    Camera,  ///< the camera pass only: in no bake key
    Output   ///< the written file only: in no bake key
};

/// One setting. `get` reads the member; `set` writes a value `check` has validated.
struct SettingSpec {
    std::string key;
    SettingType type = SettingType::Int;
    SettingStage stage = SettingStage::Camera;
    double lo = 0.0, hi = 0.0;         ///< inclusive range of Int and Double rows
    std::vector<std::string> choices;  ///< an Enum row's names, in the enum's order
    std::string doc;                   ///< one line, for docs/settings.md and the schema
    /// Its name in a bake key (short names keep the daemon's cache keys as they always were).
    std::string bake_name;
    std::function<SettingValue(const RenderSettings&)> get;
    std::function<void(RenderSettings&, const SettingValue&)> set;

    /// The value of `text`, validated; throws InvalidSettings naming the key.
    SettingValue parse(const std::string& text) const;
    /// `value` validated and converted to this row's type (text is parsed; a value of another
    /// type is read as its text, so 4.0 is an integer and 1 a boolean, as JSON gives them).
    SettingValue check(const SettingValue& value) const;
    /// The value in a default-constructed RenderSettings.
    SettingValue default_value() const { return get(RenderSettings{}); }
};

/// The rows, grouped by stage (geometry, lighting, gather, photon, camera, output). The order
/// within a stage is the order in the bake keys: append a new Step I row at the end of its stage.
const std::vector<SettingSpec>& settings_table();

/// The row for `key`, or nullptr (`preset` is not a row: it sets other rows).
const SettingSpec* find_setting(const std::string& key);

/// Lower-case name of a stage (geometry, lighting, gather, photon, camera, output).
const char* stage_name(SettingStage stage);
/// Lower-case name of a type (integer, number, boolean, enum, string).
const char* type_name(SettingType type);

}  // namespace pbgi
