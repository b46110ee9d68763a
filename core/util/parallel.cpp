#include "util/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>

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
    // An arena per call keeps one render's thread limit from leaking into another's.
    tbb::task_arena arena(threads);
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<int64_t>(0, count, grain),
            [&](const tbb::blocked_range<int64_t>& r) { body(r.begin(), r.end()); },
            tbb::simple_partitioner());
    });
}

}  // namespace pbgi
