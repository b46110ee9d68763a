#pragma once
/// The one place core runs work in parallel. Callers write results by index, so output is
/// bit-identical for any thread count.
#include <cstdint>
#include <functional>

namespace pbgi {

/// Calls `body(begin, end)` on disjoint chunks of [0, count) of about `grain` items each, on up to
/// `max_threads()` threads. Exceptions thrown by `body` propagate to the caller (the first one).
void parallel_for(int64_t count, int64_t grain,
                  const std::function<void(int64_t begin, int64_t end)>& body);

/// Limits parallel_for to `threads` worker threads (0 = all cores) for the calling thread's
/// scope; restores the previous limit on destruction.
class ThreadLimit {
  public:
    explicit ThreadLimit(int threads);
    ~ThreadLimit();
    ThreadLimit(const ThreadLimit&) = delete;
    ThreadLimit& operator=(const ThreadLimit&) = delete;

  private:
    int previous_;
};

/// The thread count parallel_for uses now on this thread.
int max_threads();

}  // namespace pbgi
