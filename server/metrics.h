#pragma once
/// Process counters for /metrics (Prometheus text format 0.0.4).
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

namespace pbgi::server {

/// Counters the request path and the workers bump; the exposition is assembled in the HTTP layer
/// together with the database and cache figures.
class Metrics {
  public:
    static constexpr std::array<double, 11> kRenderBuckets = {0.05, 0.1, 0.25, 0.5, 1,  2.5,
                                                              5,    10,  30,   60,  300};
    /// Records one finished render (seconds from start to outputs written).
    void observe_render(double seconds);
    /// Counts one HTTP response by status code.
    void count_response(int status);

    /// The render-seconds histogram and HTTP counters as Prometheus text.
    std::string render_text() const;

  private:
    mutable std::mutex mutex_;
    std::array<uint64_t, kRenderBuckets.size()> buckets_{};
    uint64_t render_count_ = 0;
    double render_sum_ = 0.0;
    std::map<int, uint64_t> responses_;
};

}  // namespace pbgi::server
