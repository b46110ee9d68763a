#pragma once
/// The options `pbgi render` and `pbgi submit` share (scene, output, size, camera, settings,
/// progress), defined once so both take the same flags with the same defaults, and the checks
/// that can run before any work: the settings parse and the output file can be written.
#include <string>
#include <vector>

#include "image/image.h"
#include "render/settings.h"

namespace CLI {
class App;
}

namespace pbgi {

/// How a command reports progress on stderr.
enum class ProgressMode { Auto, Json, Quiet };

/// What `render` and `submit` were asked.
struct RenderOptions {
    std::string scene;          ///< .gltf or .glb
    std::string output;         ///< .exr or .png (submit: default SCENE.png)
    std::string settings_file;  ///< a JSON settings object
    std::string stats_file;     ///< timings and counts as JSON
    std::string preset;         ///< --preset, as --set preset=...
    std::string method;         ///< --method, as --set method=...
    std::vector<std::string> sets;
    int width = 512, height = 512, camera = -1, spp = 0;
    std::string progress = "auto";  ///< auto (a bar when stderr is a terminal), json or none
    bool quiet = false;

    /// The progress mode: --quiet wins over --progress.
    ProgressMode progress_mode() const;
};

/// Registers the shared options on `cmd`. `output_required`: render needs -o, submit defaults it.
void add_render_options(CLI::App* cmd, RenderOptions& options, bool output_required);

/// The typed settings: the --settings file, then --preset and --method, then each --set, then
/// --spp (a later value overrides an earlier one; a preset is applied first whatever its place).
/// Throws InvalidSettings naming the key or the file.
SettingList collect_settings(const RenderOptions& options);

/// Checks that `path` can be written: its folder exists and is writable, and it is not a folder.
/// Throws OutputError naming the path.
void check_output_folder(const std::string& path);

/// The format of `path` from its extension, after checking that its folder exists and is
/// writable and that it is not a folder itself, so a render never runs for an output it cannot
/// write. Throws OutputError naming the path.
ImageFormat check_output_path(const std::string& path);

}  // namespace pbgi
