#pragma once
/// Event streams (`/v1/jobs/{id}/events`) hold an HTTP thread each for as long as they are open
/// (cpp-httplib 0.11 serves a connection on one thread): 500 of them took every thread and
/// /livez with them. This counts open streams, in all and per client address, so they never
/// take more than --max-event-streams threads, nor one client more than its share.
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "thread_safety.h"

namespace pbgi::server {

class StreamLimit {
  public:
    StreamLimit(int max_total, int max_per_client);

    /// A ticket that holds one stream slot until it is destroyed, or null when a cap is reached
    /// (`*per_client` then says whether it was the client's).
    std::shared_ptr<void> acquire(const std::string& client, bool* per_client)
        PBGI_EXCLUDES(mutex_);
    int open() PBGI_EXCLUDES(mutex_);  ///< streams open now
    /// Streams admitted, and refused at the per-client and at the total cap, since start.
    struct Totals {
        uint64_t admitted = 0, refused_per_client = 0, refused_total = 0;
    };
    Totals totals() PBGI_EXCLUDES(mutex_);

  private:
    void release(const std::string& client) PBGI_EXCLUDES(mutex_);

    const int max_total_, max_per_client_;
    Mutex mutex_;
    std::map<std::string, int> per_client_ PBGI_GUARDED_BY(mutex_);
    int total_ PBGI_GUARDED_BY(mutex_) = 0;
    Totals totals_ PBGI_GUARDED_BY(mutex_);
};

}  // namespace pbgi::server
