#pragma once
/// The HTTP thread pool. cpp-httplib 0.11.4 gives every connection one pool thread for its whole
/// life and its timeouts apply to each recv(), not to a request: a client that sends its headers
/// one byte a second holds a thread for as long as it likes. With the library's fixed pool, 20
/// such clients delayed /livez by 12.5 s. This pool keeps `min_threads` and adds threads while
/// connections wait (up to `max_threads`), so slow clients cost a thread each, not the service;
/// threads idle for `idle_exit` above the minimum exit again.
#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <list>
#include <thread>
#include <vector>

#include "thread_safety.h"

namespace pbgi::server {

class ElasticTaskQueue : public httplib::TaskQueue {
  public:
    /// `grow_after` > 0: a thread is added only once the oldest queued task has waited that
    /// long (checked at each enqueue and grow_if_stalled()), so a burst of short tasks waits a
    /// moment for the threads there are instead of starting one each.
    ElasticTaskQueue(size_t min_threads, size_t max_threads,
                     std::chrono::milliseconds idle_exit = std::chrono::seconds(30),
                     std::chrono::milliseconds grow_after = std::chrono::milliseconds(0));
    ~ElasticTaskQueue() override;

    /// Queues `fn`; starts a thread when every thread is busy and fewer than max_threads run.
    void enqueue(std::function<void()> fn) override PBGI_EXCLUDES(mutex_);
    /// Runs what is queued, then joins every thread. Later enqueues are dropped.
    void shutdown() override PBGI_EXCLUDES(mutex_);
    /// Adds a thread when tasks have waited past `grow_after` (call it every few ms).
    void grow_if_stalled() PBGI_EXCLUDES(mutex_);

    size_t threads() PBGI_EXCLUDES(mutex_);  ///< threads alive now
    size_t peak() PBGI_EXCLUDES(mutex_);     ///< most threads alive at once
    size_t queued() PBGI_EXCLUDES(mutex_);   ///< tasks waiting for a thread

  private:
    using Slot = std::list<std::thread>::iterator;
    void worker(Slot self) PBGI_EXCLUDES(mutex_);
    /// Joins the threads that exited; lets go of mutex_ meanwhile.
    void reap() PBGI_REQUIRES(mutex_);
    void maybe_grow() PBGI_REQUIRES(mutex_);

    const size_t min_threads_, max_threads_;
    const std::chrono::milliseconds idle_exit_, grow_after_;
    Mutex mutex_;
    std::condition_variable cv_;
    std::deque<std::function<void()>> tasks_ PBGI_GUARDED_BY(mutex_);
    std::deque<std::chrono::steady_clock::time_point> queued_at_
        PBGI_GUARDED_BY(mutex_);                              ///< beside tasks_
    std::list<std::thread> threads_ PBGI_GUARDED_BY(mutex_);  ///< running or waiting
    /// Exited after idling, not yet joined.
    std::vector<std::thread> finished_ PBGI_GUARDED_BY(mutex_);
    size_t idle_ PBGI_GUARDED_BY(mutex_) = 0;
    size_t peak_ PBGI_GUARDED_BY(mutex_) = 0;
    bool shutdown_ PBGI_GUARDED_BY(mutex_) = false;
};

}  // namespace pbgi::server
