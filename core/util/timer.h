#pragma once
/// Wall-clock timing for the stats report.
#include <chrono>

namespace pbgi {

/// Milliseconds since construction.
class Timer {
  public:
    Timer() : start_(std::chrono::steady_clock::now()) {}
    double ms() const {
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
            .count();
    }

  private:
    std::chrono::steady_clock::time_point start_;
};

/// Peak resident set size of this process in bytes (from /proc), 0 where unknown.
long long peak_rss_bytes();

}  // namespace pbgi
