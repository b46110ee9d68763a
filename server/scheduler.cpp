#include "scheduler.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "api_error.h"
#include "image/image.h"
#include "image_metadata.h"
#include "job_view.h"
#include "log_context.h"
#include "output_files.h"
#include "render/renderer.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi::server {

namespace {

JobRunner make_runner(const Config& c, SceneStore& scenes, CloudCache& cache, Metrics& metrics,
                      Database& db) {
    return {c, scenes, cache, metrics, db, RequestLimits{c.max_dimension, c.max_samples}};
}

}  // namespace

// The runner's view of the scheduler for one run: the cache status goes into the job's live
// fields, and a cancel's reason is read from the flags stop() and the watchdog set.
class Scheduler::Observer : public RunObserver {
  public:
    Observer(Scheduler& s, Active& a) : s_(s), a_(a) {}
    void cache_known(const Json& cache) override {
        MutexLock lock(s_.mutex_);
        a_.live["cache"] = cache;
    }
    StopReason stop_reason() override {
        MutexLock lock(s_.mutex_);
        if (a_.shutdown) return StopReason::Shutdown;
        return a_.timed_out ? StopReason::Timeout : StopReason::Request;
    }

  private:
    Scheduler& s_;
    Active& a_;
};

Scheduler::Scheduler(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
                     Metrics& metrics)
    : config_(config), db_(db), runner_(make_runner(config, scenes, cache, metrics, db)) {}

Scheduler::~Scheduler() { stop(); }

void Scheduler::start() {
    if (shared_) return start_cluster();  // the queue is the cluster's database (issue 17)
    // A job still marked running was interrupted by a crash: rerun it, unless it has already
    // had all its attempts (then it probably crashes the daemon: fail it with the reason).
    for (JobRow row : db_.jobs_in_state(JobState::Running)) {
        if (row.attempt >= config_.max_attempts) {
            row.state = JobState::Failed;
            row.finished_ms = now_ms();
            row.error = error_json("crash_loop",
                                   "the daemon stopped " + std::to_string(row.attempt) +
                                       " times while running this job",
                                   "")["error"];
            spdlog::warn("job {} failed after {} interrupted attempts", row.id, row.attempt);
        } else {
            row.state = JobState::Queued;
            spdlog::info("job {} was running when the daemon stopped (attempt {}); requeued",
                         row.id, row.attempt);
        }
        db_.update_job(row);
    }
    MutexLock stop_lock(stop_mutex_);
    MutexLock lock(mutex_);
    for (JobRow& row : db_.jobs_in_state(JobState::Queued)) {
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
    MutexLock stop_lock(stop_mutex_);
    {
        MutexLock lock(mutex_);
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
    MutexLock submit_lock(submit_mutex_);
    if (!idem_key.empty()) {
        // A replay is answered even when the queue is full.
        if (auto existing = db_.find_job_by_key(idem_key)) {
            *replayed = true;
            return same_request(*existing);
        }
    }
    {
        MutexLock lock(mutex_);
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
    row.state = JobState::Queued;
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
        MutexLock lock(mutex_);
        active_[row.id] = a;
        queue_.emplace(-row.priority, row.seq, row.id);
    }
    work_cv_.notify_one();
    LogScope job_scope({{"job", row.id}, {"scene", scene}});
    spdlog::info("job {} queued: scene {} priority {}", row.id, scene, row.priority);
    return row;
}

void Scheduler::worker_loop(int index) {
    MutexLock lock(mutex_);
    for (;;) {
        if (stopping_) return;
        if (std::chrono::steady_clock::now() < retry_at_) {
            work_cv_.wait_until(lock.native(), retry_at_);
            continue;
        }
        if (!unrecorded_.empty()) {
            record_pending();
            continue;
        }
        if (queue_.empty()) {
            work_cv_.wait(lock.native());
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
            spdlog::error("worker {}: job {}: {}", index, before.id, e.what());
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

void Scheduler::record_pending() {
    std::vector<JobRow> rows;
    for (const std::string& id : unrecorded_) rows.push_back(active_.at(id)->row);
    mutex_.unlock();  // the caller's MutexLock holds it again on return
    std::vector<std::string> recorded;
    bool failed = false;
    for (const JobRow& row : rows) {
        try {
            db_.update_job(row);
            recorded.push_back(row.id);
        } catch (const std::exception& e) {
            spdlog::warn("job {} still not recorded as {}: {}", row.id, state_name(row.state),
                         e.what());
            failed = true;
            break;
        }
    }
    if (!recorded.empty()) {
        spdlog::info("{} jobs recorded once the database could be written again", recorded.size());
        prune_jobs();
    }
    mutex_.lock();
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
    MutexLock lock(mutex_);
    while (!stopping_) {
        watchdog_cv_.wait_for(lock.native(), std::chrono::milliseconds(250));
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
        MutexLock lock(mutex_);
        a->row.state = JobState::Running;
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

    Observer observer(*this, *a);
    Timer total;
    row = runner_.run(row, a->progress, observer);
    bool recorded = true;
    try {
        if (!db_.finish_job(row, attempt)) return Outcome::Recorded;  // fenced out: not ours
    } catch (const std::exception& e) {
        // Kept in memory (the API shows the final state) and written by record_pending.
        spdlog::error("cannot record job {} as {} yet: {}", row.id, state_name(row.state),
                      e.what());
        recorded = false;
    }
    {
        MutexLock lock(mutex_);
        a->row = row;
    }
    if (recorded && row.state != JobState::Queued) prune_jobs();
    if (row.state == JobState::Failed)
        spdlog::warn("job {} failed: {}", row.id, row.error.value("message", ""));
    else
        spdlog::info("job {} {} in {:.0f} ms (cache {})", row.id, state_name(row.state), total.ms(),
                     row.result.value("cache", Json::object()).value("point_cloud", "-"));
    return recorded ? Outcome::Recorded : Outcome::EndNotRecorded;
}

void Scheduler::prune_jobs() {
    if (config_.job_retention_count <= 0 && config_.job_retention_ms <= 0) return;
    try {
        const int64_t before =
            config_.job_retention_ms > 0 ? now_ms() - config_.job_retention_ms : 0;
        for (const std::string& id : db_.prunable_jobs(config_.job_retention_count, before)) {
            remove_outputs(config_, db_, id);  // a shared file stays while another job uses it
            db_.delete_job(id);
            spdlog::debug("job {} pruned (--job-retention)", id);
        }
    } catch (const std::exception& e) {
        spdlog::warn("cannot prune finished jobs: {}", e.what());
    }
}

Json Scheduler::view_locked(const JobRow& row, const Active* active) {
    const bool running = active && active->running;
    return job_view(row, running ? &active->progress : nullptr,
                    active ? active->live : Json::object());
}

Json Scheduler::view_of(const JobRow& row) {
    MutexLock lock(mutex_);
    auto it = active_.find(row.id);
    if (it != active_.end()) return view_locked(it->second->row, it->second.get());
    return view_locked(row, nullptr);
}

std::optional<Json> Scheduler::view(const std::string& id) {
    {
        MutexLock lock(mutex_);
        auto it = active_.find(id);
        if (it != active_.end()) return view_locked(it->second->row, it->second.get());
    }
    auto row = db_.get_job(id);
    if (!row) return std::nullopt;
    overlay_remote_progress(*row);  // cluster: a run on another node, as it last reported
    return view_of(*row);
}

std::optional<JobRow> Scheduler::row(const std::string& id) {
    {
        MutexLock lock(mutex_);
        auto it = active_.find(id);
        if (it != active_.end()) return it->second->row;
    }
    return db_.get_job(id);
}

Json Scheduler::cancel(const std::string& id) {
    {
        MutexLock lock(mutex_);
        auto it = active_.find(id);
        if (it != active_.end()) {
            std::shared_ptr<Active> a = it->second;
            if (is_finished(a->row.state)) {
                // Finished, its record still waiting for disk space (unrecorded_).
                const JobRow row = a->row;
                lock.unlock();
                if (row.state != JobState::Canceled)
                    throw ApiError(409, "conflict",
                                   "job " + id + " already " + state_name(row.state), "state");
                return view_of(row);
            }
            if (!a->running) {
                JobRow row = a->row;
                row.state = JobState::Canceled;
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
            const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
            while (active_.count(id) &&
                   done_cv_.wait_until(lock.native(), until) != std::cv_status::timeout) {
            }
        }
    }
    if (shared_) return cluster_cancel(id);  // queued, or running on another node
    auto row = db_.get_job(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    if (row->state == JobState::Completed || row->state == JobState::Failed)
        throw ApiError(409, "conflict", "job " + id + " already " + state_name(row->state),
                       "state");
    return view_of(*row);
}

void Scheduler::refuse_priority_change(const std::string& id) {
    auto row = db_.get_job(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    throw ApiError(409, "conflict",
                   std::string("only a queued job's priority can change; this one is ") +
                       state_name(row->state),
                   "state");
}

Json Scheduler::set_priority(const std::string& id, int priority) {
    if (shared_) return cluster_set_priority(id, priority);
    MutexLock lock(mutex_);
    auto it = active_.find(id);
    if (it == active_.end() || it->second->running || it->second->row.state != JobState::Queued) {
        lock.unlock();
        refuse_priority_change(id);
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
    MutexLock lock(mutex_);
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (!stopping_ && active_.count(id))
        if (done_cv_.wait_until(lock.native(), until) == std::cv_status::timeout)
            return stopping_ || !active_.count(id);
    return true;
}

bool Scheduler::stopping() {
    MutexLock lock(mutex_);
    return stopping_;
}

size_t Scheduler::queue_length() {
    MutexLock lock(mutex_);
    return queue_.size();
}

size_t Scheduler::running() {
    MutexLock lock(mutex_);
    return active_.size() - queue_.size() - unrecorded_.size();
}

}  // namespace pbgi::server
