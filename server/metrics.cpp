#include "metrics.h"

#include <sstream>

namespace pbgi::server {

void Metrics::observe_render(double seconds) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (size_t i = 0; i < kRenderBuckets.size(); ++i)
        if (seconds <= kRenderBuckets[i]) ++buckets_[i];
    ++render_count_;
    render_sum_ += seconds;
}

void Metrics::count_response(int status) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++responses_[status];
}

std::string Metrics::render_text() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::ostringstream o;
    o << "# HELP pbgid_render_seconds Wall time of finished renders, from start to outputs "
         "written.\n"
         "# TYPE pbgid_render_seconds histogram\n";
    for (size_t i = 0; i < kRenderBuckets.size(); ++i)
        o << "pbgid_render_seconds_bucket{le=\"" << kRenderBuckets[i] << "\"} " << buckets_[i]
          << "\n";
    o << "pbgid_render_seconds_bucket{le=\"+Inf\"} " << render_count_ << "\n";
    o << "pbgid_render_seconds_sum " << render_sum_ << "\n";
    o << "pbgid_render_seconds_count " << render_count_ << "\n";
    o << "# HELP pbgid_http_responses_total HTTP responses by status code.\n"
         "# TYPE pbgid_http_responses_total counter\n";
    for (const auto& [status, n] : responses_)
        o << "pbgid_http_responses_total{code=\"" << status << "\"} " << n << "\n";
    return o.str();
}

}  // namespace pbgi::server
