// `pbgi submit`: the checks `render` makes, then upload (a .gltf with external files packed
// into a GLB first; skipped when the daemon has the scene), submit, follow, download.
#include "submit.h"

#include <cstdio>
#include <fstream>

#include "glb_pack.h"
#include "job_follow.h"
#include "settings_json.h"
#include "sha256.h"
#include "util/error.h"

namespace pbgi {

using Json = nlohmann::json;

int run_submit(const ServerArgs& a) {
    const RenderOptions& o = a.render;
    // Everything that can be refused is refused before the upload.
    const SettingList values = collect_settings(o);
    apply_settings(values);
    std::string output = o.output;
    if (output.empty()) {
        std::string stem = o.scene.substr(o.scene.find_last_of('/') + 1);
        output = stem.substr(0, stem.find_last_of('.')) + ".png";
    }
    const std::string format = check_output_path(output) == ImageFormat::Exr ? "exr" : "png";
    if (!o.stats_file.empty()) check_output_folder(o.stats_file);
    const ProgressMode mode = o.progress_mode();
    const bool quiet = mode == ProgressMode::Quiet;
    // Informational lines only where they do not break a JSON-lines reader.
    const bool chatty = mode == ProgressMode::Auto;
    bool packed = false;
    const std::string scene = scene_upload_bytes(o.scene, &packed);

    PbgidClient http(a.connection);
    const std::string id = sha256_hex(scene);
    HttpReply head = http.head("/v1/scenes/" + id);
    if (head.status == 404) {
        const bool glb = scene.compare(0, 4, "glTF") == 0;
        HttpReply up =
            http.post("/v1/scenes", scene, glb ? "model/gltf-binary" : "model/gltf+json");
        if (up.status != 201 && up.status != 200) throw_reply(up, "upload");
        if (chatty)
            std::fprintf(stderr, "uploaded %s (%zu bytes%s)\n", id.c_str(), scene.size(),
                         packed ? ", packed into a GLB" : "");
    } else if (head.status != 200) {
        throw_reply(head, "scene lookup");
    }

    Json body = {{"scene", id},         {"width", o.width},
                 {"height", o.height},  {"settings", settings_to_json(values)},
                 {"outputs", {format}}, {"priority", a.priority}};
    if (o.camera >= 0) body["camera"] = o.camera;
    HttpReply sub = http.post("/v1/jobs", body.dump(), "application/json");
    if (sub.status != 202 && sub.status != 200) throw_reply(sub, "submit");
    const std::string job_id = sub.json().value("id", "");
    if (chatty) std::fprintf(stderr, "job %s\n", job_id.c_str());
    const Json job = follow_job(http, job_id, mode);
    if (job.value("state", "") != "completed") return report_unfinished(job);
    download_output(http, job_id, output);
    if (!o.stats_file.empty()) {
        // The daemon's view of the finished job: timings_ms, counts, cache, settings.
        std::ofstream st(o.stats_file);
        st << job.dump(2) << "\n";
        if (!st) throw OutputError(o.stats_file, "cannot write stats");
    }
    const Json t = job.value("timings_ms", Json::object());
    const Json cache = job.value("cache", Json::object());
    if (mode == ProgressMode::Json)
        std::fprintf(stderr, "%s\n",
                     Json({{"phase", "done"}, {"output", output}, {"job", job_id}}).dump().c_str());
    else if (!quiet)
        std::fprintf(stderr, "wrote %s (cache %s; bake %.0f ms, gather %.0f ms, total %.0f ms)\n",
                     output.c_str(), cache.value("point_cloud", "-").c_str(), t.value("bake", 0.0),
                     t.value("gather", 0.0), t.value("total", 0.0));
    return 0;
}

bool ServerArgs::selected() const {
    for (CLI::App* c : {submit, wait, get, jobs, cancel})
        if (c && *c) return true;
    return false;
}

namespace {

void add_connection_options(CLI::App* c, ServerArgs& a) {
    c->add_option("--server", a.connection.server,
                  "pbgid URL (default $PBGI_SERVER or http://127.0.0.1:8642)");
    c->add_option("--token-file", a.connection.token_file,
                  "bearer token file (default $PBGI_TOKEN_FILE)");
}

void add_progress_options(CLI::App* c, ServerArgs& a) {
    c->add_option("--progress", a.progress,
                  "auto: a progress line when stderr is a terminal; json: one JSON object per "
                  "line and update; none")
        ->check(CLI::IsMember({"auto", "json", "none"}))
        ->capture_default_str();
    c->add_flag("-q,--quiet", a.quiet, "no progress on stderr");
}

}  // namespace

void add_server_commands(CLI::App& app, ServerArgs& a) {
    a.submit = app.add_subcommand("submit",
                                  "render a scene on pbgid: upload (if new), submit, "
                                  "show progress, download");
    add_render_options(a.submit, a.render, false);
    a.submit->add_option("--priority", a.priority, "0-100, higher runs first")
        ->check(CLI::Range(0, 100));
    add_connection_options(a.submit, a);
    a.wait = app.add_subcommand("wait",
                                "follow a pbgid job until it ends (exit 1 unless it "
                                "completes)");
    a.wait->add_option("job", a.job, "job id")->required();
    add_progress_options(a.wait, a);
    add_connection_options(a.wait, a);
    a.get = app.add_subcommand("get", "download a pbgid job's image (waiting for it to end)");
    a.get->add_option("job", a.job, "job id")->required();
    a.get->add_option("-o,--output", a.output, "output image (.exr or .png, as submitted)")
        ->required();
    add_progress_options(a.get, a);
    add_connection_options(a.get, a);
    a.jobs = app.add_subcommand("jobs", "list pbgid's jobs, newest first");
    a.jobs->add_option("--state", a.state, "only jobs in this state")
        ->check(CLI::IsMember({"queued", "running", "completed", "failed", "canceled"}));
    a.jobs->add_option("--limit", a.limit, "list at most this many (0 = all, following every page)")
        ->check(CLI::Range(0, 100000000))
        ->capture_default_str();
    a.jobs->add_option("--page-size", a.page_size, "jobs per request (the daemon's most is 1000)")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    add_connection_options(a.jobs, a);
    a.cancel = app.add_subcommand("cancel", "cancel a pbgid job");
    a.cancel->add_option("job", a.job, "job id")->required();
    add_connection_options(a.cancel, a);
}

int run_server_command(const ServerArgs& a) {
    if (a.submit && *a.submit) return run_submit(a);
    if (a.wait && *a.wait) return run_wait(a);
    if (a.get && *a.get) return run_get(a);
    if (a.jobs && *a.jobs) return run_jobs(a);
    if (a.cancel && *a.cancel) return run_cancel(a);
    return 0;
}

}  // namespace pbgi
