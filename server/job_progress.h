#pragma once
/// Progress sink of one running job: the current phase, its fraction, and the phases seen.
#include <atomic>
#include <string>
#include <vector>

#include "thread_safety.h"
#include "util/progress.h"

namespace pbgi::server {

class JobProgress : public Progress {
  public:
    void phase(const std::string& name) override PBGI_EXCLUDES(mutex_);
    /// Monotonic within a phase.
    void fraction(double done) override;
    std::string current_phase() const PBGI_EXCLUDES(mutex_);
    std::vector<std::string> phases() const PBGI_EXCLUDES(mutex_);
    double current_fraction() const { return fraction_.load(); }

  private:
    mutable Mutex mutex_;
    std::string phase_ PBGI_GUARDED_BY(mutex_);
    std::vector<std::string> phases_ PBGI_GUARDED_BY(mutex_);
    std::atomic<double> fraction_{0.0};
};

}  // namespace pbgi::server
