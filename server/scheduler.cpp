#include "scheduler.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "api_error.h"
#include "image/image.h"
#include "image_metadata.h"
#include "log_context.h"
#include "render/renderer.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi::server {

void JobProgress::phase(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    phase_ = name;
    phases_.push_back(name);
    fraction_.store(0.0);
}

void JobProgress::fraction(double done) {
    // Parallel chunks report out of order: keep the highest, so progress never goes back.
    double seen = fraction_.load();
    while (done > seen && !fraction_.compare_exchange_weak(seen, done)) {
    }
}

std::string JobProgress::current_phase() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return phase_;
}

std::vector<std::string> JobProgress::phases() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return phases_;
}

namespace {

// Overall progress from the phase and its fraction. A job that bakes spends about as long baking
// as gathering (the README's Cornell figures), so the bake gets the first half.
double overall_progress(const std::string& phase, double f, bool baked) {
    f = std::clamp(f, 0.0, 1.0);
    if (phase == "loading") return 0.02;
    if (phase == "baking") return 0.03 + 0.47 * f;
    if (phase == "gathering") return baked ? 0.5 + 0.45 * f : 0.05 + 0.9 * f;
    if (phase == "encoding") return 0.96;
    return 0.0;
}

Json map_json(const std::map<std::string, double>& m) {
    Json j = Json::object();
    for (const auto& [k, v] : m) j[k] = std::isfinite(v) ? Json(v) : Json(nullptr);
    return j;
}

// Counts are whole numbers kept as doubles (RenderStats): sent as JSON integers (`59943`, not
// `59943.0`). Also applied to rows recorded before, in view_locked.
Json counts_json(const Json& counts) {
    Json j = Json::object();
    for (const auto& [k, v] : counts.items()) {
        const double x = v.is_number() ? v.get<double>() : 0.0;
        j[k] =
            v.is_number_float() && std::abs(x) < 9e15 && x == std::floor(x) ? Json(int64_t(x)) : v;
    }
    return j;
}

}  // namespace

Scheduler::Scheduler(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
                     Metrics& metrics)
    : config_(config), db_(db), scenes_(scenes), cache_(cache), metrics_(metrics) {
    limits_.max_dimension = config.max_dimension;
    limits_.max_samples = config.max_samples;
}

Scheduler::~Scheduler() { stop(); }

void Scheduler::start() {
    if (shared_) return start_cluster();  // the queue is the cluster's database (issue 17)
    // A job still marked running was interrupted by a crash: rerun it, unless it has already
    // had all its attempts (then it probably crashes the daemon: fail it with the reason).
    for (JobRow row : db_.jobs_in_state("running")) {
        if (row.attempt >= config_.max_attempts) {
            row.state = "failed";
            row.finished_ms = now_ms();
            row.error = error_json("crash_loop",
                                   "the daemon stopped " + std::to_string(row.attempt) +
                                       " times while running this job",
                                   "")["error"];
            spdlog::warn("job {} failed after {} interrupted attempts", row.id, row.attempt);
        } else {
            row.state = "queued";
            spdlog::info("job {} was running when the daemon stopped (attempt {}); requeued",
                         row.id, row.attempt);
        }
        db_.update_job(row);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    for (JobRow& row : db_.jobs_in_state("queued")) {
        auto a = std::make_shared<Active>();
        a->row = row;
        queue_.emplace(-row.priority, row.seq, row.id);
        active_[row.id] = a;
    }
    if (!queue_.empty()) spdlog::info("{} queued jobs recovered", queue_.size());
    prune_jobs();
    stopping_ = false;
    for (int i = 0; i < std::max(1, config_.workers); ++i)
        workers_.emplace_back([this, i] { worker_loop(i); });
    if (config_.max_job_seconds > 0) watchdog_ = std::thread([this] { watchdog_loop(); });
}

void Scheduler::stop() {
    std::lock_guard<std::mutex> stop_lock(stop_mutex_);
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stopping_ && workers_.empty()) return;
        stopping_ = true;
        for (auto& [id, a] : active_) {
            if (a->running) {
                a->shutdown = true;
                a->progress.cancel();
            }
        }
    }
    work_cv_.notify_all();
    done_cv_.notify_all();
    watchdog_cv_.notify_all();
    for (std::thread& t : workers_) t.join();
    workers_.clear();
    if (watchdog_.joinable()) watchdog_.join();
    if (lease_thread_.joinable()) lease_thread_.join();
}

JobRow Scheduler::submit(const std::string& scene, const Json& request, const std::string& idem_key,
                         bool* replayed) {
    // A key names one request: the same key with another scene or body is the client's
    // mistake, refused rather than answered with a job it did not ask for.
    auto same_request = [&](const JobRow& existing) {
        if (existing.scene != scene || existing.request != request)
            throw ApiError(422, "idempotency_mismatch",
                           "Idempotency-Key '" + idem_key + "' was used for job " + existing.id +
                               " with another scene or request; use a new key for a new job",
                           "Idempotency-Key");
        return existing;
    };
    std::lock_guard<std::mutex> submit_lock(submit_mutex_);
    if (!idem_key.empty()) {
        // A replay is answered even when the queue is full.
        if (auto existing = db_.find_job_by_key(idem_key)) {
            *replayed = true;
            return same_request(*existing);
        }
    }
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stopping_) throw ApiError(503, "shutting_down", "the daemon is stopping", "", 5);
        if (int(queue_.size()) >= config_.max_queue)
            throw ApiError(
                429, "queue_full",
                "the queue holds " + std::to_string(queue_.size()) + " jobs (--max-queue)", "",
                5 + int(queue_.size()) / std::max(1, config_.workers) / 10);
    }
    JobRow row;
    row.id = random_hex(16);
    row.scene = scene;
    row.state = "queued";
    row.priority = request.value("priority", 50);
    row.request = request;
    row.idempotency_key = idem_key;
    row.created_ms = now_ms();
    row = db_.insert_job(row, replayed);
    if (*replayed) return same_request(row);
    if (shared_) return row;  // claimed from the database by any node (NOTIFY wakes them)
    auto a = std::make_shared<Active>();
    a->row = row;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        active_[row.id] = a;
        queue_.emplace(-row.priority, row.seq, row.id);
    }
    work_cv_.notify_one();
    LogScope job_scope({{"job", row.id}, {"scene", scene}});
    spdlog::info("job {} queued: scene {} priority {}", row.id, scene, row.priority);
    return row;
}

void Scheduler::worker_loop(int index) {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
        if (stopping_) return;
        if (std::chrono::steady_clock::now() < retry_at_) {
            work_cv_.wait_until(lock, retry_at_);
            continue;
        }
        if (!unrecorded_.empty()) {
            record_pending(lock);
            continue;
        }
        if (queue_.empty()) {
            work_cv_.wait(lock);
            continue;
        }
        auto top = queue_.begin();
        std::shared_ptr<Active> job = active_[std::get<2>(*top)];
        queue_.erase(top);
        job->running = true;
        if (config_.max_job_seconds > 0)
            job->deadline_ms = now_ms() + int64_t(config_.max_job_seconds) * 1000;
        const JobRow before = job->row;
        lock.unlock();
        LogScope job_scope({{"job", before.id}, {"scene", before.scene}});  // on the run's lines
        Outcome outcome = Outcome::StartNotRecorded;
        try {
            outcome = run(job);
        } catch (const std::exception& e) {
            spdlog::error("worker {}: job {}: {}", index, job->row.id, e.what());
        }
        lock.lock();
        const std::string& id = before.id;
        switch (outcome) {
            case Outcome::Recorded:
                active_.erase(id);
                storage_ok_locked();
                break;
            case Outcome::StartNotRecorded: {
                // Nothing of this run is on record: the job goes back to the queue as it was,
                // and runs once the database can be written again.
                auto fresh = std::make_shared<Active>();
                fresh->row = before;
                active_[id] = fresh;
                queue_.emplace(-before.priority, before.seq, id);
                storage_failed_locked();
                spdlog::warn("job {} back in the queue: its start could not be recorded", id);
                break;
            }
            case Outcome::EndNotRecorded:
                job->running = false;
                unrecorded_.insert(id);
                storage_failed_locked();
                break;
        }
        done_cv_.notify_all();
    }
}

void Scheduler::storage_failed_locked() {
    retry_at_ = std::chrono::steady_clock::now() + backoff_;
    backoff_ = std::min<std::chrono::milliseconds>(backoff_ * 2, std::chrono::seconds(5));
}

void Scheduler::storage_ok_locked() {
    retry_at_ = {};
    backoff_ = std::chrono::milliseconds(250);
}

void Scheduler::record_pending(std::unique_lock<std::mutex>& lock) {
    std::vector<JobRow> rows;
    for (const std::string& id : unrecorded_) rows.push_back(active_.at(id)->row);
    lock.unlock();
    std::vector<std::string> recorded;
    bool failed = false;
    for (const JobRow& row : rows) {
        try {
            db_.update_job(row);
            recorded.push_back(row.id);
        } catch (const std::exception& e) {
            spdlog::warn("job {} still not recorded as {}: {}", row.id, row.state, e.what());
            failed = true;
            break;
        }
    }
    if (!recorded.empty()) {
        spdlog::info("{} jobs recorded once the database could be written again", recorded.size());
        prune_jobs();
    }
    lock.lock();
    for (const std::string& id : recorded) {
        unrecorded_.erase(id);
        active_.erase(id);
    }
    if (failed)
        storage_failed_locked();
    else
        storage_ok_locked();
    if (!recorded.empty()) done_cv_.notify_all();
}

void Scheduler::watchdog_loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stopping_) {
        watchdog_cv_.wait_for(lock, std::chrono::milliseconds(250));
        const int64_t now = now_ms();
        for (auto& [id, a] : active_) {
            if (a->running && !a->timed_out && a->deadline_ms > 0 && now >= a->deadline_ms) {
                a->timed_out = true;
                a->progress.cancel();
                spdlog::warn("job {} ran over --max-job-seconds {}: canceled", id,
                             config_.max_job_seconds);
            }
        }
    }
}

Scheduler::Outcome Scheduler::run(const std::shared_ptr<Active>& a) {
    JobRow row;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        a->row.state = "running";
        a->row.attempt += 1;
        a->row.started_ms = now_ms();
        a->row.error = nullptr;
        row = a->row;
    }
    const int attempt = row.attempt;  // the run a shared queue's fence checks at the end
    // Written before any work, so a crash during this run counts as an attempt.
    try {
        db_.start_job(row);
    } catch (const std::exception& e) {
        spdlog::error("job {} could not be recorded as running: {}", row.id, e.what());
        return Outcome::StartNotRecorded;
    }
    spdlog::info("job {} running (attempt {})", row.id, row.attempt);

    Timer total;
    Json timings = {{"queued", double(row.started_ms - row.created_ms)},
                    {"load", 0.0},
                    {"bake", 0.0},
                    {"gather", 0.0},
                    {"encode", 0.0}};
    Json result = Json::object();
    JobProgress& progress = a->progress;
    try {
        ThreadLimit limit(config_.threads);
        progress.phase("loading");
        Timer t;
        auto entry = scenes_.prepared(row.scene);
        const PreparedScene& prepared = *entry->scene;
        RenderJob job = make_render_job(row.request, prepared.scene(), limits_);
        double load_ms = t.ms();
        std::shared_ptr<const BakedCloud> baked;
        Json cache = {{"point_cloud", "not_needed"}};
        if (needs_point_cloud(job.settings)) {
            const CloudKeys keys =
                CloudCache::keys(entry->geometry_digest, entry->lighting_digest, job.settings);
            CloudCache::Result r =
                cache_.get_or_bake(keys, row.scene, prepared, job.settings, &progress);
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
        {
            std::lock_guard<std::mutex> lock(mutex_);
            a->live["cache"] = cache;
        }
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
            const std::string path =
                config_.store_dir() + "/outputs/" + row.id + "." + o.get<std::string>();
            write_file_atomic(path, bytes.data(), bytes.size());
            // The digest is checked on every download, so a file changed on disk is never
            // served as this job's image.
            outputs[o.get<std::string>()] = {{"bytes", bytes.size()},
                                             {"sha256", sha256_hex(bytes.data(), bytes.size())},
                                             {"nonfinite_replaced", report.nonfinite_replaced},
                                             {"saturated", report.saturated}};
        }
        timings["encode"] = t.ms();
        timings["total"] = total.ms();
        result["cache"] = cache;
        result["outputs"] = outputs;
        result["stats"] = {{"counts", counts_json(map_json(rendered.stats.counts))},
                           {"timings_ms", map_json(rendered.stats.timings_ms)}};
        row.state = "completed";
        metrics_.observe_render(total.ms() / 1000.0);
    } catch (const Canceled&) {
        bool shutdown, timed_out;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            shutdown = a->shutdown;
            timed_out = a->timed_out;
            if (a->live.contains("cache")) result["cache"] = a->live["cache"];
        }
        if (timed_out && !shutdown) {
            row.state = "failed";
            row.error = error_json("job_timeout",
                                   "the run took over --max-job-seconds (" +
                                       std::to_string(config_.max_job_seconds) +
                                       " s); lower its settings or size",
                                   "")["error"];
        } else if (shutdown) {
            // A clean stop is not the job's fault: give the attempt back and leave it queued.
            row.state = "queued";
            row.attempt -= 1;
            row.started_ms = 0;
        } else {
            row.state = "canceled";
            row.error = error_json("canceled", "canceled by request", "")["error"];
        }
    } catch (...) {
        ApiError e = to_api_error(std::current_exception());
        row.state = "failed";
        row.error = error_json(e.code, e.message, e.where)["error"];
        std::lock_guard<std::mutex> lock(mutex_);
        if (a->live.contains("cache")) result["cache"] = a->live["cache"];
    }
    if (!timings.contains("total")) timings["total"] = total.ms();
    result["timings_ms"] = timings;
    result["phases"] = progress.phases();
    row.result = result;
    if (row.state != "queued") row.finished_ms = now_ms();
    bool recorded = true;
    try {
        if (!db_.finish_job(row, attempt)) return Outcome::Recorded;  // fenced out: not ours
    } catch (const std::exception& e) {
        // Kept in memory (the API shows the final state) and written by record_pending.
        spdlog::error("cannot record job {} as {} yet: {}", row.id, row.state, e.what());
        recorded = false;
    }
    {
        std::lock_guard<std::mutex> lock(mutex_);
        a->row = row;
    }
    if (recorded && row.state != "queued") prune_jobs();
    if (row.state == "failed")
        spdlog::warn("job {} failed: {}", row.id, row.error.value("message", ""));
    else
        spdlog::info("job {} {} in {:.0f} ms (cache {})", row.id, row.state, total.ms(),
                     result.value("cache", Json::object()).value("point_cloud", "-"));
    return recorded ? Outcome::Recorded : Outcome::EndNotRecorded;
}

void Scheduler::prune_jobs() {
    if (config_.job_retention_count <= 0 && config_.job_retention_ms <= 0) return;
    try {
        const int64_t before =
            config_.job_retention_ms > 0 ? now_ms() - config_.job_retention_ms : 0;
        for (const std::string& id : db_.prunable_jobs(config_.job_retention_count, before)) {
            std::error_code ec;
            for (const char* ext : {".png", ".exr"})
                std::filesystem::remove(config_.store_dir() + "/outputs/" + id + ext, ec);
            db_.delete_job(id);
            spdlog::debug("job {} pruned (--job-retention)", id);
        }
    } catch (const std::exception& e) {
        spdlog::warn("cannot prune finished jobs: {}", e.what());
    }
}

Json Scheduler::view_locked(const JobRow& row, const Active* active) {
    Json j;
    j["id"] = row.id;
    j["scene"] = row.scene;
    j["state"] = row.state;
    j["priority"] = row.priority;
    j["attempt"] = row.attempt;
    for (const char* k : {"width", "height", "camera", "settings", "outputs", "estimate"})
        j[k] = row.request.contains(k) ? row.request[k] : Json(nullptr);
    Json result = row.result;
    std::string phase;
    double progress = row.state == "completed" ? 1.0 : 0.0;
    if (active && active->running && !row.terminal()) {
        phase = active->progress.current_phase();
        const std::vector<std::string> phases = active->progress.phases();
        const bool baked = std::find(phases.begin(), phases.end(), "baking") != phases.end();
        progress = overall_progress(phase, active->progress.current_fraction(), baked);
        for (const auto& [k, v] : active->live.items()) result[k] = v;
        result["phases"] = phases;
    } else if (!row.terminal() && result.contains("live")) {
        // Running on another node of a cluster: what its last lease renewal stored.
        phase = result["live"].value("phase", "");
        progress = result["live"].value("progress", 0.0);
    }
    j["phase"] = phase.empty() ? Json(nullptr) : Json(phase);
    j["progress"] = progress;
    j["cache"] = result.value("cache", Json{{"point_cloud", nullptr}});
    Json timings = result.value("timings_ms", Json::object());
    if (!timings.contains("queued")) {
        int64_t until = row.started_ms > 0 ? row.started_ms : now_ms();
        timings["queued"] = double(until - row.created_ms);
    }
    j["timings_ms"] = timings;
    j["phases"] = result.value("phases", Json::array());
    if (result.contains("stats")) {
        j["stats"] = result["stats"];
        if (j["stats"].is_object() && j["stats"].contains("counts"))
            j["stats"]["counts"] = counts_json(j["stats"]["counts"]);
    }
    j["error"] = row.error;
    j["created_at"] = iso_time(row.created_ms);
    j["started_at"] = row.started_ms ? Json(iso_time(row.started_ms)) : Json(nullptr);
    j["finished_at"] = row.finished_ms ? Json(iso_time(row.finished_ms)) : Json(nullptr);
    j["created_ms"] = row.created_ms;
    j["started_ms"] = row.started_ms;
    j["finished_ms"] = row.finished_ms;
    Json links = {{"self", "/v1/jobs/" + row.id}, {"events", "/v1/jobs/" + row.id + "/events"}};
    for (const Json& o : row.request.value("outputs", Json::array()))
        links["output." + o.get<std::string>()] =
            "/v1/jobs/" + row.id + "/output." + o.get<std::string>();
    j["links"] = links;
    return j;
}

Json Scheduler::view_of(const JobRow& row) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = active_.find(row.id);
    if (it != active_.end()) return view_locked(it->second->row, it->second.get());
    return view_locked(row, nullptr);
}

std::optional<Json> Scheduler::view(const std::string& id) {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = active_.find(id);
        if (it != active_.end()) return view_locked(it->second->row, it->second.get());
    }
    auto row = db_.get_job(id);
    if (!row) return std::nullopt;
    return view_of(*row);
}

std::optional<JobRow> Scheduler::row(const std::string& id) {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = active_.find(id);
        if (it != active_.end()) return it->second->row;
    }
    return db_.get_job(id);
}

Json Scheduler::cancel(const std::string& id) {
    {
        std::unique_lock<std::mutex> lock(mutex_);
        auto it = active_.find(id);
        if (it != active_.end()) {
            std::shared_ptr<Active> a = it->second;
            if (a->row.terminal()) {
                // Finished, its record still waiting for disk space (unrecorded_).
                const JobRow row = a->row;
                lock.unlock();
                if (row.state != "canceled")
                    throw ApiError(409, "conflict", "job " + id + " already " + row.state, "state");
                return view_of(row);
            }
            if (!a->running) {
                JobRow row = a->row;
                row.state = "canceled";
                row.finished_ms = now_ms();
                row.error = error_json("canceled", "canceled by request", "")["error"];
                // Recorded first (under the lock, so no worker takes it meanwhile): a failed
                // write leaves the job queued, not lost from memory.
                db_.update_job(row);
                queue_.erase({-a->row.priority, a->row.seq, id});
                active_.erase(it);
                lock.unlock();
                done_cv_.notify_all();
                spdlog::info("job {} canceled while queued", id);
                return view_of(row);
            }
            a->progress.cancel();
            // The render notices within a tile; answer with the final state when it is quick.
            done_cv_.wait_for(lock, std::chrono::seconds(3), [&] { return !active_.count(id); });
        }
    }
    if (shared_) return cluster_cancel(id);  // queued, or running on another node
    auto row = db_.get_job(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    if (row->state == "completed" || row->state == "failed")
        throw ApiError(409, "conflict", "job " + id + " already " + row->state, "state");
    return view_of(*row);
}

Json Scheduler::set_priority(const std::string& id, int priority) {
    if (shared_) return cluster_set_priority(id, priority);
    std::unique_lock<std::mutex> lock(mutex_);
    auto it = active_.find(id);
    if (it == active_.end() || it->second->running || it->second->row.state != "queued") {
        lock.unlock();
        auto row = db_.get_job(id);
        if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
        throw ApiError(409, "conflict",
                       "only a queued job's priority can change; this one is " + row->state,
                       "state");
    }
    Active& a = *it->second;
    JobRow row = a.row;
    row.priority = priority;
    db_.update_job(row);  // first: a failed write changes nothing
    queue_.erase({-a.row.priority, a.row.seq, id});
    a.row.priority = priority;
    queue_.emplace(-priority, a.row.seq, id);
    return view_locked(row, &a);
}

bool Scheduler::wait_terminal(const std::string& id, int timeout_ms) {
    if (shared_) return cluster_wait_terminal(id, timeout_ms);
    std::unique_lock<std::mutex> lock(mutex_);
    return done_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                             [&] { return stopping_ || !active_.count(id); });
}

bool Scheduler::stopping() {
    std::lock_guard<std::mutex> lock(mutex_);
    return stopping_;
}

size_t Scheduler::queue_length() {
    std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
}

size_t Scheduler::running() {
    std::lock_guard<std::mutex> lock(mutex_);
    return active_.size() - queue_.size() - unrecorded_.size();
}

}  // namespace pbgi::server
