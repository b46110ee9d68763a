#pragma once
/// A cluster node's LISTEN connection (issue 17): one thread waits on `pbgi_work` (new or
/// requeued jobs: wakes the idle workers) and `pbgi_jobs` (the progress and state changes of jobs
/// running on any node, JSON payloads), reconnecting with backoff when the database goes away.
/// The latest progress of every job running elsewhere is kept here for the API's views, so
/// `/events` on any node streams a job running on any other.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "thread_safety.h"
#include "util.h"

namespace pbgi::server {

class PgListener {
  public:
    explicit PgListener(std::string conninfo);
    ~PgListener();
    PgListener(const PgListener&) = delete;
    PgListener& operator=(const PgListener&) = delete;

    /// Waits up to `timeout_ms` for a NOTIFY on `pbgi_work` since the last call; true when one
    /// came (or the connection was remade: a notification may have been lost meanwhile).
    bool wait_for_work(int timeout_ms) PBGI_EXCLUDES(mutex_);
    /// The last progress another node sent for run `attempt` of job `id` ({phase, progress,
    /// cache, node}), or nullopt: none, another attempt, or older than kStaleMs.
    std::optional<Json> live(const std::string& id, int attempt) PBGI_EXCLUDES(mutex_);
    /// Progress payloads received (for the metrics and the tests).
    int64_t received() const { return received_.load(); }

    /// A job's entry is dropped when nothing came for it this long (its node died or a state
    /// change was lost in a reconnect): the view falls back to the job's row.
    static constexpr int64_t kStaleMs = 3000;

  private:
    void loop();
    void on_job(const std::string& payload) PBGI_EXCLUDES(mutex_);
    struct Entry {
        int attempt = 0;
        Json live;
        std::chrono::steady_clock::time_point at;
    };

    const std::string conninfo_;
    std::atomic<int64_t> received_{0};
    // Lock order: mutex_ is a leaf (the thread calls no other lock while holding it).
    Mutex mutex_;
    std::condition_variable work_cv_;
    int64_t work_seq_ PBGI_GUARDED_BY(mutex_) = 0;  ///< NOTIFYs on pbgi_work so far
    int64_t seen_seq_ PBGI_GUARDED_BY(mutex_) = 0;  ///< the last one a worker consumed
    bool stopping_ PBGI_GUARDED_BY(mutex_) = false;
    std::map<std::string, Entry> jobs_ PBGI_GUARDED_BY(mutex_);
    std::thread thread_;
};

}  // namespace pbgi::server
