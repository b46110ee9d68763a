#pragma once
/// The job queue and its render workers. Jobs run in priority order (then submission order) on
/// `--workers` threads of their own, never on the HTTP threads. Every state change is written to
/// the database before it is visible, so a restart picks up exactly where the process died.
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "job_request.h"
#include "metrics.h"
#include "scene_store.h"
#include "util/progress.h"

namespace pbgi::server {

class PgDatabase;

/// Progress sink of one running job: the current phase, its fraction, and the phases seen.
class JobProgress : public Progress {
  public:
    void phase(const std::string& name) override;
    /// Monotonic within a phase.
    void fraction(double done) override;
    std::string current_phase() const;
    std::vector<std::string> phases() const;
    double current_fraction() const { return fraction_.load(); }

  private:
    mutable std::mutex mutex_;
    std::string phase_;
    std::vector<std::string> phases_;
    std::atomic<double> fraction_{0.0};
};

class Scheduler {
  public:
    Scheduler(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
              Metrics& metrics);
    ~Scheduler();

    /// Cluster mode (issue 17, pg_scheduler.cpp): the workers claim jobs from `db`'s shared
    /// queue under leases of `lease_ms` instead of this process's queue. Call before start().
    void set_shared_queue(PgDatabase* db, int64_t lease_ms);

    /// Recovers jobs left queued or running by the last process, then starts the workers.
    void start();
    /// Stops the workers; running jobs are interrupted and stay queued for the next start.
    void stop();

    /// Accepts a normalized request. A known idempotency key returns the first job with
    /// `*replayed` when the scene and request are the same, else throws ApiError 422
    /// idempotency_mismatch. Throws ApiError 429 when the queue is full, pbgi::Error not_found
    /// when the scene is gone (checked in the insert's transaction).
    JobRow submit(const std::string& scene, const Json& request, const std::string& idem_key,
                  bool* replayed);
    /// The API view of a job (live phase and progress while it runs), or nullopt.
    std::optional<Json> view(const std::string& id);
    /// The stored row with the live fields folded into `result`.
    std::optional<JobRow> row(const std::string& id);
    /// Cancels a queued job at once, or a running one (it stops within a tile); returns its view.
    /// Throws ApiError 404 or 409 (already completed or failed).
    Json cancel(const std::string& id);
    /// Changes a queued job's priority. Throws ApiError 404 or 409 (not queued).
    Json set_priority(const std::string& id, int priority);
    /// Waits until the job is no longer queued or running, or the scheduler stops; false on
    /// timeout.
    bool wait_terminal(const std::string& id, int timeout_ms);
    /// True once stop() began (long-lived requests end then).
    bool stopping();

    size_t queue_length();
    size_t running();
    /// The API view of a stored row.
    Json view_of(const JobRow& row);

  private:
    struct Active {
        JobRow row;
        JobProgress progress;
        bool running = false;
        bool shutdown = false;       ///< interrupted by stop(): requeue, do not count the attempt
        bool timed_out = false;      ///< canceled by the watchdog (--max-job-seconds)
        int64_t deadline_ms = 0;     ///< when the watchdog cancels this run; 0 = never
        Json live = Json::object();  ///< cache status etc. known so far
    };
    using QueueKey = std::tuple<int, int64_t, std::string>;  // (-priority, seq, id)
    /// How a run ended for the database: recorded, or a write that failed (a full disk).
    enum class Outcome { Recorded, StartNotRecorded, EndNotRecorded };

    void worker_loop(int index);
    /// Deletes finished jobs beyond --job-retention, with their outputs.
    void prune_jobs();
    Outcome run(const std::shared_ptr<Active>& job);
    /// Writes the final rows that could not be recorded; unlocks `lock` meanwhile.
    void record_pending(std::unique_lock<std::mutex>& lock);
    /// Workers pause after a failed database write (doubling up to 5 s), and resume at once
    /// after one that succeeds.
    void storage_failed_locked();
    void storage_ok_locked();
    /// Cancels runs past their deadline (--max-job-seconds), polled 4 times a second.
    void watchdog_loop();
    Json view_locked(const JobRow& row, const Active* active);

    // Cluster mode (pg_scheduler.cpp).
    void start_cluster();
    void cluster_worker_loop(int index);
    /// Renews the leases of this node's runs, stops those it lost or that were canceled
    /// elsewhere, and requeues other nodes' expired leases.
    void cluster_lease_loop();
    Json cluster_cancel(const std::string& id);
    Json cluster_set_priority(const std::string& id, int priority);
    bool cluster_wait_terminal(const std::string& id, int timeout_ms);
    PgDatabase* shared_ = nullptr;
    int64_t lease_ms_ = 10000;
    std::thread lease_thread_;

    const Config& config_;
    Database& db_;
    SceneStore& scenes_;
    CloudCache& cache_;
    Metrics& metrics_;
    RequestLimits limits_;

    std::mutex mutex_;
    std::condition_variable work_cv_, done_cv_;
    std::map<std::string, std::shared_ptr<Active>> active_;
    std::set<QueueKey> queue_;
    /// Jobs that ran to an end their database write could not record (a full disk): kept in
    /// active_ with their final row until a later write succeeds.
    std::set<std::string> unrecorded_;
    std::chrono::steady_clock::time_point retry_at_{};
    std::chrono::milliseconds backoff_{250};
    bool stopping_ = false;
    std::vector<std::thread> workers_;
    std::thread watchdog_;
    std::condition_variable watchdog_cv_;
    std::mutex submit_mutex_;
    std::mutex stop_mutex_;  ///< stop() runs from the signal thread and from main
};

}  // namespace pbgi::server
