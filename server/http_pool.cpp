#include "http_pool.h"

#include <algorithm>

namespace pbgi::server {

ElasticTaskQueue::ElasticTaskQueue(size_t min_threads, size_t max_threads,
                                   std::chrono::milliseconds idle_exit,
                                   std::chrono::milliseconds grow_after)
    : min_threads_(std::max<size_t>(1, min_threads)),
      max_threads_(std::max(max_threads, std::max<size_t>(1, min_threads))),
      idle_exit_(idle_exit),
      grow_after_(grow_after) {
    MutexLock lock(mutex_);
    for (size_t i = 0; i < min_threads_; ++i) {
        threads_.emplace_back();
        Slot slot = std::prev(threads_.end());
        *slot = std::thread([this, slot] { worker(slot); });
    }
    peak_ = threads_.size();
}

ElasticTaskQueue::~ElasticTaskQueue() { shutdown(); }

void ElasticTaskQueue::enqueue(std::function<void()> fn) {
    MutexLock lock(mutex_);
    if (shutdown_) return;
    tasks_.push_back(std::move(fn));
    queued_at_.push_back(std::chrono::steady_clock::now());
    maybe_grow();
    cv_.notify_one();
    reap();
}

void ElasticTaskQueue::grow_if_stalled() {
    MutexLock lock(mutex_);
    if (shutdown_) return;
    maybe_grow();
    reap();
}

void ElasticTaskQueue::maybe_grow() {
    if (tasks_.size() <= idle_ || threads_.size() >= max_threads_) return;
    if (grow_after_.count() > 0 &&
        std::chrono::steady_clock::now() - queued_at_.front() < grow_after_)
        return;
    threads_.emplace_back();
    Slot slot = std::prev(threads_.end());
    // The worker takes the lock first, so it sees the assigned thread object.
    *slot = std::thread([this, slot] { worker(slot); });
    peak_ = std::max(peak_, threads_.size());
}

void ElasticTaskQueue::reap() {
    if (finished_.empty()) return;
    std::vector<std::thread> done;
    done.swap(finished_);
    mutex_.unlock();  // the caller's MutexLock holds it again on return
    for (std::thread& t : done) t.join();
    mutex_.lock();
}

void ElasticTaskQueue::worker(Slot self) {
    MutexLock lock(mutex_);
    for (;;) {
        ++idle_;
        // Wakes for a task or shutdown; false when idle_exit_ passed without either.
        bool woke = true;
        const auto until = std::chrono::steady_clock::now() + idle_exit_;
        while (!shutdown_ && tasks_.empty())
            if (cv_.wait_until(lock.native(), until) == std::cv_status::timeout) {
                woke = shutdown_ || !tasks_.empty();
                break;
            }
        --idle_;
        if (tasks_.empty()) {
            if (shutdown_) return;  // shutdown() joins us from threads_
            if (!woke && threads_.size() > min_threads_) {
                // Idle above the minimum: hand our thread object over to be joined, then end.
                finished_.push_back(std::move(*self));
                threads_.erase(self);
                return;
            }
            continue;
        }
        std::function<void()> task = std::move(tasks_.front());
        tasks_.pop_front();
        queued_at_.pop_front();
        lock.unlock();
        task();
        task = nullptr;  // release what the task holds (its socket) before waiting again
        lock.lock();
    }
}

void ElasticTaskQueue::shutdown() {
    std::list<std::thread> running;
    std::vector<std::thread> done;
    {
        MutexLock lock(mutex_);
        if (shutdown_ && threads_.empty() && finished_.empty()) return;
        shutdown_ = true;
        cv_.notify_all();
        // No thread leaves threads_ once shutdown_ is set, so the list is ours to join.
        running.swap(threads_);
        done.swap(finished_);
    }
    for (std::thread& t : running) t.join();
    for (std::thread& t : done) t.join();
}

size_t ElasticTaskQueue::threads() {
    MutexLock lock(mutex_);
    return threads_.size();
}

size_t ElasticTaskQueue::peak() {
    MutexLock lock(mutex_);
    return peak_;
}

size_t ElasticTaskQueue::queued() {
    MutexLock lock(mutex_);
    return tasks_.size();
}

}  // namespace pbgi::server
