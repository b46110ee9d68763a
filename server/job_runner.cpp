#include "job_runner.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "api_error.h"
#include "image/image.h"
#include "image_metadata.h"
#include "job_view.h"
#include "output_files.h"
#include "render/renderer.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi::server {
namespace {

Json map_json(const std::map<std::string, double>& m) {
    Json j = Json::object();
    for (const auto& [k, v] : m) j[k] = std::isfinite(v) ? Json(v) : Json(nullptr);
    return j;
}

}  // namespace

JobRow JobRunner::run(JobRow row, JobProgress& progress, RunObserver& observer) const {
    Timer total;
    Json timings = {{"queued", double(row.started_ms - row.created_ms)},
                    {"load", 0.0},
                    {"bake", 0.0},
                    {"gather", 0.0},
                    {"encode", 0.0}};
    Json result = Json::object();
    Json known_cache;  // the cache status once known, kept when the run ends early
    try {
        ThreadLimit limit(config.threads);
        progress.phase("loading");
        Timer t;
        auto entry = scenes.prepared(row.scene);
        const PreparedScene& prepared = *entry->scene;
        RenderJob job = make_render_job(row.request, prepared.scene(), limits);
        double load_ms = t.ms();
        std::shared_ptr<const BakedCloud> baked;
        Json cache = {{"point_cloud", "not_needed"}};
        if (needs_point_cloud(job.settings)) {
            const CloudKeys keys =
                CloudCache::keys(entry->geometry_digest, entry->lighting_digest, job.settings);
            CloudCache::Result r =
                clouds.get_or_bake(keys, row.scene, prepared, job.settings, &progress);
            baked = r.cloud;
            static const char* sources[] = {"memory", "disk", "shared", "baked", "not_needed"};
            const bool geometry_hit = r.geometry != CloudCache::Source::Baked;
            cache = {{"point_cloud", r.hit() ? "hit" : "miss"},
                     {"source", sources[int(r.source)]},
                     {"key", keys.lit},
                     {"geometry", r.hit()        ? "not_needed"
                                  : geometry_hit ? "hit"
                                                 : "miss"},
                     {"geometry_key", keys.geometry}};
            if (!r.hit()) cache["geometry_source"] = sources[int(r.geometry)];
            load_ms += r.load_ms;
            timings["bake"] = r.bake_ms;
            if (!r.hit()) {
                // The two stages, and what a geometry hit saved (its original geometry bake).
                timings["bake_geometry"] = r.geometry_ms;
                timings["bake_lighting"] = r.lighting_ms;
                timings["bake_saved"] = r.saved_ms;
            }
        }
        timings["load"] = load_ms;
        known_cache = cache;
        observer.cache_known(cache);
        progress.check();
        t = Timer();
        RenderResult rendered = render(prepared, job, baked, &progress);
        timings["gather"] = t.ms();
        set_render_metadata(rendered.image, job, timings["gather"].get<double>() * 1e-3, row.scene,
                            PBGI_VERSION);

        progress.phase("encoding");
        t = Timer();
        Json outputs = Json::object();
        for (const Json& o : row.request.at("outputs")) {
            progress.check();
            EncodeOptions enc;
            enc.format = o == "png" ? ImageFormat::Png : ImageFormat::Exr;
            enc.half = job.settings.half_float;
            enc.write_aovs = job.settings.aovs;
            EncodeReport report;
            std::vector<unsigned char> bytes = encode_image(rendered.image, enc, &report);
            const std::string digest = sha256_hex(bytes.data(), bytes.size());
            const Json stored = store_output(config, db, row.id, o, bytes, digest);
            // The digest is checked on every download, so a file changed on disk is never
            // served as this job's image.
            Json record = {{"bytes", bytes.size()},
                           {"sha256", digest},
                           {"nonfinite_replaced", report.nonfinite_replaced},
                           {"saturated", report.saturated}};
            for (const auto& [k, v] : stored.items()) record[k] = v;
            outputs[o.get<std::string>()] = record;
        }
        timings["encode"] = t.ms();
        timings["total"] = total.ms();
        result["cache"] = cache;
        result["outputs"] = outputs;
        result["stats"] = {{"counts", counts_json(map_json(rendered.stats.counts))},
                           {"timings_ms", map_json(rendered.stats.timings_ms)}};
        row.state = JobState::Completed;
        metrics.observe_render(total.ms() / 1000.0);
    } catch (const Canceled&) {
        const StopReason why = observer.stop_reason();
        if (!known_cache.is_null()) result["cache"] = known_cache;
        if (why == StopReason::Timeout) {
            row.state = JobState::Failed;
            row.error = error_json("job_timeout",
                                   "the run took over --max-job-seconds (" +
                                       std::to_string(config.max_job_seconds) +
                                       " s); lower its settings or size",
                                   "")["error"];
        } else if (why == StopReason::Shutdown) {
            // A clean stop is not the job's fault: give the attempt back and leave it queued.
            row.state = JobState::Queued;
            row.attempt -= 1;
            row.started_ms = 0;
        } else {
            row.state = JobState::Canceled;
            row.error = error_json("canceled", "canceled by request", "")["error"];
        }
    } catch (...) {
        ApiError e = to_api_error(std::current_exception());
        row.state = JobState::Failed;
        row.error = error_json(e.code, e.message, e.where)["error"];
        if (!known_cache.is_null()) result["cache"] = known_cache;
    }
    if (!timings.contains("total")) timings["total"] = total.ms();
    result["timings_ms"] = timings;
    result["phases"] = progress.phases();
    row.result = result;
    if (row.state != JobState::Queued) row.finished_ms = now_ms();
    return row;
}

}  // namespace pbgi::server
