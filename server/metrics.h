#pragma once
/// Process counters for /metrics (Prometheus text format 0.0.4).
#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace pbgi::server {

/// A Prometheus histogram's counts over fixed upper bounds (plus +Inf); not locked itself.
class Histogram {
  public:
    explicit Histogram(std::vector<double> bounds);
    void observe(double v);
    /// The `_bucket` (cumulative), `_sum` and `_count` samples; `labels` is `a="x",b="y"` or "".
    void write(std::ostream& o, const std::string& name, const std::string& labels) const;
    uint64_t count() const { return count_; }

  private:
    std::vector<double> bounds_;
    std::vector<uint64_t> counts_;  // per bucket, not cumulative
    uint64_t count_ = 0;
    double sum_ = 0.0;
};

/// Counters the request path and the workers bump; the exposition is assembled in the HTTP layer
/// together with the database and cache figures.
class Metrics {
  public:
    /// Render seconds up to --max-job-seconds' default (4 h), so long final renders land in a
    /// bucket of their own instead of +Inf.
    static constexpr std::array<double, 16> kRenderBuckets = {
        0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300, 600, 1800, 3600, 7200, 14400};
    /// Request seconds: /livez answers in well under a millisecond, POST /v1/render and
    /// /events streams last as long as a render.
    static constexpr std::array<double, 17> kRequestBuckets = {
        0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
        0.5,    1,     2.5,    5,     10,   30,    60,   300};

    Metrics();
    /// Records one finished render (seconds from start to outputs written).
    void observe_render(double seconds);
    /// Counts one HTTP response by status code.
    void count_response(int status);
    /// Records one request's duration under its route's pattern (`/v1/jobs/{id}`, never the
    /// raw path, so the label set stays as small as the route table) and method.
    void observe_request(const std::string& method, const std::string& route, double seconds);

    /// Everything this object knows as Prometheus text: build info, the process_* figures, the
    /// render and request histograms and the HTTP counters.
    std::string render_text() const;

  private:
    mutable std::mutex mutex_;
    Histogram render_;
    std::map<int, uint64_t> responses_;
    std::map<std::pair<std::string, std::string>, Histogram> requests_;  // (route, method)
};

/// `pbgid_build_info{version,commit,compiler,build_type} 1` (build_info.cpp).
std::string build_info_text();

/// A label value escaped for the text format (backslash, quote, newline).
std::string prometheus_label(const std::string& value);

}  // namespace pbgi::server
