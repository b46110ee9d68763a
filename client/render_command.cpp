// `pbgi render`: everything that can be checked is checked before the scene loads (settings,
// size limits, the output's format and folder); progress goes to stderr through core's Progress.
#include "render_command.h"

#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "farm_cache.h"
#include "image_metadata.h"
#include "progress_reporter.h"
#include "render/camera.h"
#include "render/renderer.h"
#include "scene/gltf_loader.h"
#include "settings_json.h"
#include "sha256.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi {
namespace {

/// CPU time of this process (all threads, user + system), in ms. Under load on shared cores it
/// measures a render's work where wall time also counts the waiting (bench/trade).
double process_cpu_ms() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    auto ms = [](const timeval& t) { return double(t.tv_sec) * 1e3 + double(t.tv_usec) * 1e-3; };
    return ms(u.ru_utime) + ms(u.ru_stime);
}

}  // namespace

CLI::App* add_render_command(CLI::App& app, RenderCommandArgs& args) {
    CLI::App* cmd = app.add_subcommand("render", "render a glTF scene to EXR or PNG");
    add_render_options(cmd, args.options, true);
    cmd->add_option("--threads", args.threads, "threads (0 = all cores)")
        ->check(CLI::Range(0, 1024));
    cmd->add_option("--cache-dir", args.cache_dir,
                    "read and write baked point clouds in this folder, baking each once between "
                    "processes (farm tasks; pbgid's cache format)");
    return cmd;
}

int run_render(const RenderCommandArgs& args) {
    const RenderOptions& o = args.options;
    ThreadLimit limit(args.threads);
    Timer total;
    RenderJob job;
    job.settings = apply_settings(collect_settings(o));
    job.width = o.width;
    job.height = o.height;
    check_job_limits(job);
    const ImageFormat format = check_output_path(o.output);
    if (!o.stats_file.empty()) check_output_folder(o.stats_file);
    ProgressReporter progress(o.progress_mode());

    progress.phase("loading");
    Timer t;
    Scene scene = load_gltf_file(o.scene);
    const double load_ms = t.ms();
    job.camera = select_camera(scene, o.camera);
    t = Timer();
    PreparedScene prepared(std::move(scene));
    const double bvh_ms = t.ms();
    for (const std::string& w : prepared.scene().warnings) {
        progress.finish();
        std::fprintf(stderr, "warning: %s\n", w.c_str());
    }

    const double cpu_before_render = process_cpu_ms();
    t = Timer();
    FarmCloud farm;
    if (!args.cache_dir.empty() && needs_point_cloud(job.settings))
        farm = farm_cloud(args.cache_dir, prepared, job.settings, &progress);
    RenderResult result = render(prepared, job, farm.cloud, &progress);
    const double render_ms = t.ms();
    const double render_cpu_ms = process_cpu_ms() - cpu_before_render;

    progress.phase("encoding");
    t = Timer();
    set_render_metadata(result.image, job, render_ms * 1e-3, sha256_file_hex(o.scene),
                        PBGI_VERSION);
    EncodeOptions enc;
    enc.format = format;
    enc.half = job.settings.half_float;
    enc.write_aovs = job.settings.aovs;
    EncodeReport report;
    write_image(result.image, o.output, enc, &report);
    const double encode_ms = t.ms();
    progress.fraction(1.0);
    progress.finish();
    if (report.saturated > 0)
        std::fprintf(stderr,
                     "warning: %lld half-float channel values saturated at 65504; use "
                     "half_float=false for exact values\n",
                     report.saturated);

    if (!o.stats_file.empty()) {
        nlohmann::json s;
        s["timings_ms"] = result.stats.timings_ms;
        s["timings_ms"]["load"] = load_ms;
        s["timings_ms"]["bvh"] = bvh_ms;
        s["timings_ms"]["encode"] = encode_ms;
        s["timings_ms"]["wall"] = total.ms();
        s["cpu_ms"] = {{"render", render_cpu_ms}, {"process", process_cpu_ms()}};
        s["counts"] = result.stats.counts;
        const Scene& sc = prepared.scene();
        s["counts"]["triangles"] = sc.stats.triangles;
        s["counts"]["dropped_degenerate_triangles"] = sc.stats.dropped_degenerate;
        s["counts"]["lights"] = sc.lights.size();
        s["counts"]["emissive_triangles"] = sc.stats.emissive_triangles;
        s["peak_memory_bytes"] = peak_rss_bytes();
        s["settings"] = describe(job.settings);
        s["threads"] = max_threads();
        if (!args.cache_dir.empty())
            s["cache"] = {{"point_cloud", farm.key.empty() ? "not_needed"
                                          : farm.baked     ? "miss"
                                                           : "hit"},
                          {"key", farm.key},
                          {"baked", farm.baked},
                          {"waited", farm.waited},
                          {"corrupt_found", farm.corrupt_found},
                          {"lock_ms", farm.lock_ms},
                          {"load_ms", farm.load_ms},
                          {"bake_ms", farm.bake_ms}};
        std::ofstream f(o.stats_file);
        f << s.dump(2) << "\n";
        if (!f) throw OutputError(o.stats_file, "cannot write stats");
    }
    if (o.progress_mode() == ProgressMode::Json)
        std::fprintf(stderr, "%s\n",
                     nlohmann::json({{"phase", "done"},
                                     {"output", o.output},
                                     {"elapsed_s", std::round(total.ms()) / 1e3}})
                         .dump()
                         .c_str());
    else if (!o.quiet)
        std::fprintf(stderr, "wrote %s (%dx%d) in %.0f ms\n", o.output.c_str(), job.width,
                     job.height, total.ms());
    return 0;
}

}  // namespace pbgi
