#pragma once
/// The job queue and its render workers. Jobs run in priority order (then submission order) on
/// `--workers` threads of their own, never on the HTTP threads. Every state change is written to
/// the database before it is visible, so a restart picks up exactly where the process died. A
/// run itself is job_runner.*; the API's view of a job is job_view.*.
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "job_progress.h"
#include "job_request.h"
#include "job_runner.h"
#include "metrics.h"
#include "scene_store.h"
#include "thread_safety.h"

namespace pbgi::server {

class PgDatabase;

class Scheduler {
  public:
    Scheduler(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
              Metrics& metrics);
    ~Scheduler();

    /// Cluster mode (issue 17, pg_scheduler.cpp): the workers claim jobs from `db`'s shared
    /// queue under leases of `lease_ms` instead of this process's queue. Call before start().
    void set_shared_queue(PgDatabase* db, int64_t lease_ms);

    /// Recovers jobs left queued or running by the last process, then starts the workers.
    void start() PBGI_EXCLUDES(stop_mutex_, mutex_);
    /// Stops the workers; running jobs are interrupted and stay queued for the next start.
    void stop() PBGI_EXCLUDES(stop_mutex_, mutex_);

    /// Accepts a normalized request. A known idempotency key returns the first job with
    /// `*replayed` when the scene and request are the same, else throws ApiError 422
    /// idempotency_mismatch. Throws ApiError 429 when the queue is full, pbgi::Error not_found
    /// when the scene is gone (checked in the insert's transaction).
    JobRow submit(const std::string& scene, const Json& request, const std::string& idem_key,
                  bool* replayed) PBGI_EXCLUDES(submit_mutex_, mutex_);
    /// The API view of a job (live phase and progress while it runs), or nullopt.
    std::optional<Json> view(const std::string& id) PBGI_EXCLUDES(mutex_);
    /// The stored row with the live fields folded into `result`.
    std::optional<JobRow> row(const std::string& id) PBGI_EXCLUDES(mutex_);
    /// Cancels a queued job at once, or a running one (it stops within a tile); returns its view.
    /// Throws ApiError 404 or 409 (already completed or failed).
    Json cancel(const std::string& id) PBGI_EXCLUDES(mutex_);
    /// Changes a queued job's priority. Throws ApiError 404 or 409 (not queued).
    Json set_priority(const std::string& id, int priority) PBGI_EXCLUDES(mutex_);
    /// Waits until the job is no longer queued or running, or the scheduler stops; false on
    /// timeout.
    bool wait_terminal(const std::string& id, int timeout_ms) PBGI_EXCLUDES(mutex_);
    /// True once stop() began (long-lived requests end then).
    bool stopping() PBGI_EXCLUDES(mutex_);

    size_t queue_length() PBGI_EXCLUDES(mutex_);
    size_t running() PBGI_EXCLUDES(mutex_);
    /// The API view of a stored row.
    Json view_of(const JobRow& row) PBGI_EXCLUDES(mutex_);

  private:
    /// A job the scheduler holds: queued, running, or ended with its record still unwritten.
    /// Its fields are read and written under the scheduler's mutex_ (progress is thread-safe).
    struct Active {
        JobRow row;
        JobProgress progress;
        bool running = false;
        bool shutdown = false;   ///< interrupted by stop(): requeue, do not count the attempt
        bool timed_out = false;  ///< canceled by the watchdog (--max-job-seconds)
        /// cluster: the run ended but its end could not be written yet; its lease is still renewed
        bool end_pending = false;
        int64_t deadline_ms = 0;     ///< when the watchdog cancels this run; 0 = never
        Json live = Json::object();  ///< cache status etc. known so far
        std::string published;       ///< cluster: the progress payload last sent to the others
        int64_t published_ms = 0;
    };
    class Observer;
    using QueueKey = std::tuple<int, int64_t, std::string>;  // (-priority, seq, id)
    /// How a run ended for the database: recorded, or a write that failed (a full disk).
    enum class Outcome { Recorded, StartNotRecorded, EndNotRecorded };

    void worker_loop(int index) PBGI_EXCLUDES(mutex_);
    /// Deletes finished jobs beyond --job-retention, with their outputs.
    void prune_jobs();
    Outcome run(const std::shared_ptr<Active>& job) PBGI_EXCLUDES(mutex_);
    /// Writes the final rows that could not be recorded; lets go of mutex_ meanwhile.
    void record_pending() PBGI_REQUIRES(mutex_);
    /// Workers pause after a failed database write (doubling up to 5 s), and resume at once
    /// after one that succeeds.
    void storage_failed_locked() PBGI_REQUIRES(mutex_);
    void storage_ok_locked() PBGI_REQUIRES(mutex_);
    /// Cancels runs past their deadline (--max-job-seconds), polled 4 times a second.
    void watchdog_loop() PBGI_EXCLUDES(mutex_);
    Json view_locked(const JobRow& row, const Active* active) PBGI_REQUIRES(mutex_);

    // Cluster mode (pg_scheduler.cpp).
    void start_cluster() PBGI_EXCLUDES(stop_mutex_, mutex_);
    void cluster_worker_loop(int index) PBGI_EXCLUDES(mutex_);
    /// Renews the leases of this node's runs, stops those it lost or that were canceled
    /// elsewhere, and requeues other nodes' expired leases; sends the runs' progress to the
    /// other nodes (NOTIFY) 4 times a second while it changes.
    void cluster_lease_loop() PBGI_EXCLUDES(mutex_);
    /// The progress payloads of this node's runs that changed (or were last sent 1 s ago).
    std::vector<std::string> progress_payloads_locked(int64_t now) PBGI_REQUIRES(mutex_);
    /// A job running on another node: its row with the progress that node last sent.
    void overlay_remote_progress(JobRow& row);
    Json cluster_cancel(const std::string& id);
    Json cluster_set_priority(const std::string& id, int priority);
    // 404 when the job is unknown, else 409 naming the state it is in (only queued jobs move).
    [[noreturn]] void refuse_priority_change(const std::string& id);
    bool cluster_wait_terminal(const std::string& id, int timeout_ms);
    PgDatabase* shared_ = nullptr;
    int64_t lease_ms_ = 10000;
    std::thread lease_thread_;

    const Config& config_;
    Database& db_;
    const JobRunner runner_;

    // Lock order (thread_safety.h): stop_mutex_, then submit_mutex_, then mutex_.
    Mutex stop_mutex_
        PBGI_ACQUIRED_BEFORE(mutex_);  ///< stop() runs from the signal thread and main
    Mutex submit_mutex_ PBGI_ACQUIRED_BEFORE(mutex_);  ///< one submit at a time (idempotency keys)
    Mutex mutex_;                                      ///< the queue and the jobs held
    std::condition_variable work_cv_, done_cv_, watchdog_cv_;
    std::map<std::string, std::shared_ptr<Active>> active_ PBGI_GUARDED_BY(mutex_);
    std::set<QueueKey> queue_ PBGI_GUARDED_BY(mutex_);
    /// Jobs that ran to an end their database write could not record (a full disk): kept in
    /// active_ with their final row until a later write succeeds.
    std::set<std::string> unrecorded_ PBGI_GUARDED_BY(mutex_);
    std::chrono::steady_clock::time_point retry_at_ PBGI_GUARDED_BY(mutex_){};
    std::chrono::milliseconds backoff_ PBGI_GUARDED_BY(mutex_){250};
    bool stopping_ PBGI_GUARDED_BY(mutex_) = false;
    std::vector<std::thread> workers_ PBGI_GUARDED_BY(stop_mutex_);
    std::thread watchdog_ PBGI_GUARDED_BY(stop_mutex_);
};

}  // namespace pbgi::server
