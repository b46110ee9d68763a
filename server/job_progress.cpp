#include "job_progress.h"

namespace pbgi::server {

void JobProgress::phase(const std::string& name) {
    MutexLock lock(mutex_);
    phase_ = name;
    phases_.push_back(name);
    fraction_.store(0.0);
}

void JobProgress::fraction(double done) {
    // Parallel chunks report out of order: keep the highest, so progress never goes back.
    double seen = fraction_.load();
    while (done > seen && !fraction_.compare_exchange_weak(seen, done)) {
    }
}

std::string JobProgress::current_phase() const {
    MutexLock lock(mutex_);
    return phase_;
}

std::vector<std::string> JobProgress::phases() const {
    MutexLock lock(mutex_);
    return phases_;
}

}  // namespace pbgi::server
