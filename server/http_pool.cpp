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
    std::unique_lock<std::mutex> lock(mutex_);
    for (size_t i = 0; i < min_threads_; ++i) {
        threads_.emplace_back();
        Slot slot = std::prev(threads_.end());
        *slot = std::thread([this, slot] { worker(slot); });
    }
    peak_ = threads_.size();
}

ElasticTaskQueue::~ElasticTaskQueue() { shutdown(); }

void ElasticTaskQueue::enqueue(std::function<void()> fn) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (shutdown_) return;
    tasks_.push_back(std::move(fn));
    queued_at_.push_back(std::chrono::steady_clock::now());
    maybe_grow();
    cv_.notify_one();
    reap(lock);
}

void ElasticTaskQueue::grow_if_stalled() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (shutdown_) return;
    maybe_grow();
    reap(lock);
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

void ElasticTaskQueue::reap(std::unique_lock<std::mutex>& lock) {
    if (finished_.empty()) return;
    std::vector<std::thread> done;
    done.swap(finished_);
    lock.unlock();
    for (std::thread& t : done) t.join();
    lock.lock();
}

void ElasticTaskQueue::worker(Slot self) {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
        ++idle_;
        const bool woke =
            cv_.wait_for(lock, idle_exit_, [&] { return shutdown_ || !tasks_.empty(); });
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
        std::lock_guard<std::mutex> lock(mutex_);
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
    std::lock_guard<std::mutex> lock(mutex_);
    return threads_.size();
}

size_t ElasticTaskQueue::peak() {
    std::lock_guard<std::mutex> lock(mutex_);
    return peak_;
}

size_t ElasticTaskQueue::queued() {
    std::lock_guard<std::mutex> lock(mutex_);
    return tasks_.size();
}

}  // namespace pbgi::server
