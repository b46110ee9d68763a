#pragma once
/// `pbgid --queue postgresql://...` (issue 17): jobs, scenes and cloud-bake records in a
/// PostgreSQL database any number of nodes share. A node claims the oldest job of the highest
/// priority with `SELECT ... FOR UPDATE SKIP LOCKED` under a lease it renews while rendering; a
/// job whose lease runs out goes back to the queue (and fails after --max-attempts). Each run's
/// result is written only by the holder of that attempt's lease. NOTIFY on `pbgi_work` wakes idle
/// nodes. Any failed call marks the connection down; calls then fail fast with 503
/// `database_unavailable` until a reconnect (tried with backoff, 250 ms doubling to 5 s)
/// succeeds.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "database.h"
#include "file_lock.h"
#include "pg_listener.h"

namespace pbgi::server {

/// What a lease renewal found.
enum class LeaseState { Held, Lost, CancelRequested };

class PgDatabase final : public Database {
  public:
    /// Connects and creates the tables once; a database not there at start is retried later
    /// (calls answer database_unavailable meanwhile).
    /// `node` names this process in leases and in the run records.
    PgDatabase(std::string conninfo, std::string node);
    ~PgDatabase() override;
    PgDatabase(const PgDatabase&) = delete;
    PgDatabase& operator=(const PgDatabase&) = delete;

    void put_scene(const SceneRow& row) override;
    std::optional<SceneRow> get_scene(const std::string& id) override;
    std::vector<SceneRow> list_scenes() override;
    void delete_scene(const std::string& id) override;
    JobRow insert_job(JobRow row, bool* replayed) override;
    std::optional<JobRow> get_job(const std::string& id) override;
    std::optional<JobRow> find_job_by_key(const std::string& idempotency_key) override;
    std::vector<JobRow> list_jobs(std::optional<JobState> state, int limit,
                                  int64_t before_seq = 0) override;
    std::vector<JobRow> jobs_in_state(JobState state) override;
    void update_job(const JobRow& row) override;
    void start_job(const JobRow& row) override;
    bool finish_job(const JobRow& row, int attempt) override;
    std::map<std::string, int64_t> count_jobs_by_state() override;
    std::vector<std::string> prunable_jobs(int64_t keep, int64_t before_ms) override;
    void delete_job(const std::string& id) override;
    int64_t delete_scene_if_unused(const std::string& id) override;
    int64_t active_jobs_for_scene(const std::string& scene) override;

    const std::string& node() const { return node_; }

    /// Claims the next queued job for this node under a lease of `lease_ms`: running, attempt
    /// counted, owner set. nullopt when none is queued.
    std::optional<JobRow> claim(int64_t lease_ms);
    /// Extends the lease of this node's run `attempt` of job `id` and stores `live` (phase,
    /// progress) in its result for the other nodes' views.
    LeaseState renew(const std::string& id, int attempt, int64_t lease_ms, const Json& live);
    /// Requeues the running jobs whose lease ran out (attempt < max_attempts) and fails the
    /// others; returns how many it changed.
    int reap_expired(int max_attempts);
    /// Cancels a queued job at once, or asks the node running it to stop (its next renewal
    /// sees it). False when the job is not queued or running.
    bool request_cancel(const std::string& id);
    /// Changes a queued job's priority; false when it is not queued.
    bool set_priority_if_queued(const std::string& id, int priority);
    /// Waits up to `timeout_ms` for a NOTIFY on `pbgi_work` (new or requeued jobs); true when
    /// one came (PgListener, on a connection of its own).
    bool wait_for_work(int timeout_ms) { return listener_->wait_for_work(timeout_ms); }
    /// Sends the progress of this node's runs to every node (NOTIFY pbgi_jobs, one payload per
    /// job: {id, attempt, state, phase, progress, cache, node}), in one transaction without
    /// waiting for its commit to reach the disk (progress is not durable state).
    void publish_progress(const std::vector<std::string>& payloads);
    /// What another node last sent of run `attempt` of job `id`, or nullopt (PgListener::live).
    std::optional<Json> remote_live(const std::string& id, int attempt) {
        return listener_->live(id, attempt);
    }
    /// Progress payloads this node received.
    int64_t progress_received() const { return listener_->received(); }
    /// Checks the connection (SELECT 1), reconnecting when the backoff allows; true when up.
    bool ping();
    void hold_output(const std::string& file, const std::string& job) override;
    void release_outputs(const std::string& job,
                         const std::function<void(const std::string&)>& remove) override;
    std::string unavailable_reason() override PBGI_EXCLUDES(error_mutex_);
    /// True while the last call succeeded.
    bool healthy() const { return healthy_.load(); }
    /// Records a cloud this node baked (the cluster's cache metadata).
    void record_bake(const std::string& key, int64_t bytes, double bake_ms);
    /// The advisory-lock BakeLock: one bake per cloud key across the cluster.
    std::shared_ptr<BakeLock> bake_lock();
    /// Results this node wrote that the fence refused, and leases it lost.
    int64_t refused() const { return refused_.load(); }

  private:
    /// Runs `fn` on the main connection under its mutex; maps connection failures to
    /// pbgi::Error database_unavailable and marks the connection for a reconnect.
    template <typename Fn>
    auto with_connection(Fn&& fn);
    void connect_locked();
    struct Connection;  ///< a pqxx::connection, kept out of this header

    std::string conninfo_, node_;
    std::mutex mutex_;
    std::unique_ptr<Connection> conn_;
    std::chrono::steady_clock::time_point retry_at_{};
    std::chrono::milliseconds backoff_{250};
    std::atomic<bool> healthy_{false};
    void set_error(const std::string& what) PBGI_EXCLUDES(error_mutex_);
    /// A leaf lock (taken alone or under mutex_), so /readyz never waits on a slow connect.
    Mutex error_mutex_;
    std::string last_error_ PBGI_GUARDED_BY(error_mutex_);  ///< why the last connect failed
    std::atomic<int64_t> refused_{0};
    std::unique_ptr<PgListener> listener_;
};

}  // namespace pbgi::server
