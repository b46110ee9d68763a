#include "util/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

// Under ThreadSanitizer (the `tsan` preset) parallel_for runs on std::thread instead of TBB:
// Debian's libtbb is not instrumented, so TSan cannot see the hand-off of work and results
// between its workers and would report races that are not there. std::thread's start and join
// are visible, so every report left is about core's own code. Same chunks, same results.
#if defined(__SANITIZE_THREAD__)
#define PBGI_PARALLEL_STD_THREADS 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define PBGI_PARALLEL_STD_THREADS 1
#endif
#endif

namespace pbgi {
namespace {
thread_local int g_thread_limit = 0;  // 0 = all cores
}

int max_threads() { return g_thread_limit > 0 ? g_thread_limit : tbb::info::default_concurrency(); }

ThreadLimit::ThreadLimit(int threads) : previous_(g_thread_limit) { g_thread_limit = threads; }
ThreadLimit::~ThreadLimit() { g_thread_limit = previous_; }

void parallel_for(int64_t count, int64_t grain, const std::function<void(int64_t, int64_t)>& body) {
    if (count <= 0) return;
    grain = std::max<int64_t>(1, grain);
    int threads = max_threads();
    if (threads <= 1 || count <= grain) {
        body(0, count);
        return;
    }
#ifdef PBGI_PARALLEL_STD_THREADS
    const int64_t chunks = (count + grain - 1) / grain;
    std::atomic<int64_t> next{0};
    std::exception_ptr first_error;
    std::mutex error_mutex;
    auto work = [&] {
        for (int64_t c; (c = next.fetch_add(1)) < chunks;) {
            try {
                body(c * grain, std::min(count, (c + 1) * grain));
            } catch (...) {
                std::lock_guard<std::mutex> lock(error_mutex);
                if (!first_error) first_error = std::current_exception();
                next = chunks;  // stop handing out chunks, as TBB cancels the group
            }
        }
    };
    std::vector<std::thread> workers;
    for (int64_t i = 1; i < std::min<int64_t>(threads, chunks); ++i) {
        workers.emplace_back([&] {
            ThreadLimit serial(1);  // a nested parallel_for runs on its caller's thread
            work();
        });
    }
    work();
    for (auto& t : workers) t.join();
    if (first_error) std::rethrow_exception(first_error);
#else
    // An arena per call keeps one render's thread limit from leaking into another's.
    tbb::task_arena arena(threads);
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<int64_t>(0, count, grain),
            [&](const tbb::blocked_range<int64_t>& r) { body(r.begin(), r.end()); },
            tbb::simple_partitioner());
    });
#endif
}

}  // namespace pbgi
