// pbgi: render a glTF scene locally (`pbgi render`).
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "compare.h"
#include "image/image.h"
#include "render/camera.h"
#include "render/renderer.h"
#include "scene/gltf_loader.h"
#include "settings_command.h"
#include "settings_json.h"
#include "submit.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace {

/// CPU time of this process (all threads, user + system), in ms. Under load on shared cores it
/// measures a render's work where wall time also counts the waiting (bench/trade).
double process_cpu_ms() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    auto ms = [](const timeval& t) { return double(t.tv_sec) * 1e3 + double(t.tv_usec) * 1e-3; };
    return ms(u.ru_utime) + ms(u.ru_stime);
}

struct RenderArgs {
    std::string scene, output, settings_file, stats_file;
    int width = 512, height = 512, camera = -1, spp = 0, threads = 0;
    std::vector<std::string> sets;
};

// The typed settings of a render: the --settings file, then each --set, then --spp.
pbgi::SettingList collect_settings(const RenderArgs& a) {
    pbgi::SettingList values;
    if (!a.settings_file.empty()) {
        std::ifstream f(a.settings_file);
        if (!f) throw pbgi::InvalidSettings(a.settings_file, "cannot open settings file");
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(f);
        } catch (const nlohmann::json::exception& e) {
            throw pbgi::InvalidSettings(a.settings_file,
                                        std::string("not valid JSON: ") + e.what());
        }
        values = pbgi::settings_from_json(j);
    }
    for (const std::string& kv : a.sets) {
        auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0)
            throw pbgi::InvalidSettings(kv, "--set takes key=value");
        const std::string key = kv.substr(0, eq);
        values.emplace_back(key, pbgi::parse_setting(key, kv.substr(eq + 1)));
    }
    if (a.spp > 0) values.emplace_back("spp", int64_t(a.spp));
    return values;
}

int run_render(const RenderArgs& a) {
    pbgi::ThreadLimit limit(a.threads);
    pbgi::Timer total;
    pbgi::RenderJob job;
    job.settings = pbgi::apply_settings(collect_settings(a));
    job.width = a.width;
    job.height = a.height;
    const pbgi::ImageFormat format = pbgi::format_from_path(a.output);
    pbgi::check_job_limits(job);

    pbgi::Timer t;
    pbgi::Scene scene = pbgi::load_gltf_file(a.scene);
    const double load_ms = t.ms();
    job.camera = pbgi::select_camera(scene, a.camera);
    for (const std::string& w : scene.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    t = pbgi::Timer();
    pbgi::PreparedScene prepared(std::move(scene));
    const double bvh_ms = t.ms();

    const double cpu_before_render = process_cpu_ms();
    pbgi::RenderResult result = pbgi::render(prepared, job);
    const double render_cpu_ms = process_cpu_ms() - cpu_before_render;
    t = pbgi::Timer();
    pbgi::EncodeOptions enc;
    enc.format = format;
    enc.half = job.settings.half_float;
    enc.write_aovs = job.settings.aovs;
    pbgi::EncodeReport report;
    pbgi::write_image(result.image, a.output, enc, &report);
    const double encode_ms = t.ms();
    if (report.saturated > 0)
        std::fprintf(stderr,
                     "warning: %lld half-float channel values saturated at 65504; use "
                     "half_float=false for exact values\n",
                     report.saturated);

    if (!a.stats_file.empty()) {
        nlohmann::json s;
        s["timings_ms"] = result.stats.timings_ms;
        s["timings_ms"]["load"] = load_ms;
        s["timings_ms"]["bvh"] = bvh_ms;
        s["timings_ms"]["encode"] = encode_ms;
        s["timings_ms"]["wall"] = total.ms();
        s["cpu_ms"] = {{"render", render_cpu_ms}, {"process", process_cpu_ms()}};
        s["counts"] = result.stats.counts;
        const pbgi::Scene& sc = prepared.scene();
        s["counts"]["triangles"] = sc.stats.triangles;
        s["counts"]["dropped_degenerate_triangles"] = sc.stats.dropped_degenerate;
        s["counts"]["lights"] = sc.lights.size();
        s["counts"]["emissive_triangles"] = sc.stats.emissive_triangles;
        s["peak_memory_bytes"] = pbgi::peak_rss_bytes();
        s["settings"] = pbgi::describe(job.settings);
        s["threads"] = pbgi::max_threads();
        std::ofstream f(a.stats_file);
        f << s.dump(2) << "\n";
        if (!f) throw pbgi::OutputError(a.stats_file, "cannot write stats");
    }
    std::fprintf(stderr, "wrote %s (%dx%d) in %.0f ms\n", a.output.c_str(), job.width, job.height,
                 total.ms());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"pbgi: point-based global illumination renderer"};
    app.set_version_flag("--version", PBGI_VERSION);
    app.require_subcommand(1);
    RenderArgs ra;
    CLI::App* render = app.add_subcommand("render", "render a glTF scene to EXR or PNG");
    render->add_option("scene", ra.scene, "scene file (.gltf or .glb)")->required();
    render->add_option("-o,--output", ra.output, "output image (.exr or .png)")->required();
    render->add_option("--width", ra.width, "image width in pixels")->check(CLI::Range(1, 65536));
    render->add_option("--height", ra.height, "image height in pixels")
        ->check(CLI::Range(1, 65536));
    render->add_option("--camera", ra.camera,
                       "camera index in the scene (default: first, or a "
                       "camera framing the scene)");
    render->add_option("--spp", ra.spp, "camera samples per pixel")->check(CLI::Range(1, 65536));
    render->add_option("--set", ra.sets, "setting key=value (repeatable)");
    render->add_option("--settings", ra.settings_file, "settings JSON file");
    render->add_option("--stats", ra.stats_file, "write timings and counts as JSON");
    render->add_option("--threads", ra.threads, "threads (0 = all cores)")
        ->check(CLI::Range(0, 1024));
    pbgi::CompareArgs ca;
    CLI::App* compare = pbgi::add_compare_command(app, ca);
    pbgi::SettingsArgs sta;
    CLI::App* settings = pbgi::add_settings_command(app, sta);
    pbgi::ServerArgs sa;
    pbgi::add_server_commands(app, sa);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version exit 0; every usage error is bad input, 2 as documented (CLI11's
        // own codes, 105 to 109, would say which parse step failed, which no caller checks).
        return app.exit(e) == 0 ? 0 : 2;
    }
    try {
        if (*render) return run_render(ra);
        if (*compare) return pbgi::run_compare(ca);
        if (*settings) return pbgi::run_settings_command(sta);
        if (sa.selected()) return pbgi::run_server_command(sa);
    } catch (const pbgi::Error& e) {
        std::fprintf(stderr, "pbgi: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "pbgi: internal error: %s\n", e.what());
        return 3;
    }
    return 0;
}
