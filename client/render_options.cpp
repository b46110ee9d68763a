// The options `pbgi render` and `pbgi submit` share, and the checks before any work.
#include "render_options.h"

#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "settings_json.h"
#include "util/error.h"

namespace pbgi {

ProgressMode RenderOptions::progress_mode() const {
    if (quiet || progress == "none") return ProgressMode::Quiet;
    return progress == "json" ? ProgressMode::Json : ProgressMode::Auto;
}

void add_render_options(CLI::App* cmd, RenderOptions& o, bool output_required) {
    cmd->add_option("scene", o.scene, "scene file (.gltf or .glb)")->required();
    CLI::Option* out = cmd->add_option(
        "-o,--output", o.output,
        output_required ? "output image (.exr or .png)"
                        : "output image (.exr or .png; default SCENE.png in this folder)");
    if (output_required) out->required();
    cmd->add_option("--width", o.width, "image width in pixels")
        ->check(CLI::Range(1, 65536))
        ->capture_default_str();
    cmd->add_option("--height", o.height, "image height in pixels")
        ->check(CLI::Range(1, 65536))
        ->capture_default_str();
    cmd->add_option("--camera", o.camera,
                    "camera index in the scene (default: the first, or one framing the scene)");
    cmd->add_option("--spp", o.spp, "camera samples per pixel (as --set spp=N)")
        ->check(CLI::Range(1, 65536));
    cmd->add_option("--preset", o.preset, "draft, preview or final (as --set preset=NAME)");
    cmd->add_option("--method", o.method, "pbgi or pathtrace (as --set method=NAME)");
    cmd->add_option("--set", o.sets, "setting key=value (repeatable; `pbgi settings` lists them)");
    cmd->add_option("--settings", o.settings_file, "settings JSON file");
    cmd->add_option("--stats", o.stats_file, "write timings and counts as JSON");
    cmd->add_option("--progress", o.progress,
                    "auto: a progress line when stderr is a terminal; json: one JSON object per "
                    "line and update; none")
        ->check(CLI::IsMember({"auto", "json", "none"}))
        ->capture_default_str();
    cmd->add_flag("-q,--quiet", o.quiet, "no progress and no summary on stderr");
}

SettingList collect_settings(const RenderOptions& o) {
    SettingList values;
    if (!o.settings_file.empty()) {
        std::ifstream f(o.settings_file);
        if (!f) throw InvalidSettings(o.settings_file, "cannot open settings file");
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(f);
        } catch (const nlohmann::json::exception& e) {
            throw InvalidSettings(o.settings_file, std::string("not valid JSON: ") + e.what());
        }
        values = settings_from_json(j);
    }
    if (!o.preset.empty()) values.emplace_back("preset", parse_setting("preset", o.preset));
    if (!o.method.empty()) values.emplace_back("method", parse_setting("method", o.method));
    for (const std::string& kv : o.sets) {
        auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0) throw InvalidSettings(kv, "--set takes key=value");
        const std::string key = kv.substr(0, eq);
        values.emplace_back(key, parse_setting(key, kv.substr(eq + 1)));
    }
    if (o.spp > 0) values.emplace_back("spp", int64_t(o.spp));
    return values;
}

void check_output_folder(const std::string& path) {
    const auto slash = path.find_last_of('/');
    const std::string dir =
        slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    struct stat st {};
    if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
        throw OutputError(path, "folder " + dir + " does not exist");
    // W_OK and X_OK: the output is written to a temporary file in the folder, then renamed.
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
        throw OutputError(path, "folder " + dir + " is not writable");
    if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
        throw OutputError(path, "is a folder");
}

ImageFormat check_output_path(const std::string& path) {
    const ImageFormat format = format_from_path(path);
    check_output_folder(path);
    return format;
}

}  // namespace pbgi
