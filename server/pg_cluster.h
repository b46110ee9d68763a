#pragma once
/// The pieces of a cluster node (issue 17) outside the scheduler: its name in leases and the
/// readiness probe that follows the shared database.
#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "config.h"

namespace pbgi::server {

class PgDatabase;

/// --node, else `<host>-<pid>`: unique per process start, so a restarted node never holds the
/// leases of its previous life.
std::string cluster_node_name(const Config& config);

/// Pings the database twice a second and reports ready only while it answers; the pings also
/// drive the reconnects. Does nothing without a database (`db` null).
class ReadinessProbe {
  public:
    ReadinessProbe(PgDatabase* db, std::function<void(bool)> set_ready);
    ~ReadinessProbe();
    /// Stops the pings (before the node reports not ready to stop).
    void stop();

  private:
    PgDatabase* db_;
    std::function<void(bool)> set_ready_;
    std::mutex mutex_;
    std::condition_variable cv_;
    bool stopping_ = false;
    std::thread thread_;
};

}  // namespace pbgi::server
