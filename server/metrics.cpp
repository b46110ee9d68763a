#include "metrics.h"

#include <algorithm>
#include <sstream>

#include "process_metrics.h"

namespace pbgi::server {

Histogram::Histogram(std::vector<double> bounds)
    : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::observe(double v) {
    const size_t i = size_t(std::lower_bound(bounds_.begin(), bounds_.end(), v) - bounds_.begin());
    ++counts_[i];  // le is inclusive: v == bound lands in that bound's bucket
    ++count_;
    sum_ += v;
}

void Histogram::write(std::ostream& o, const std::string& name, const std::string& labels) const {
    const std::string sep = labels.empty() ? "" : ",";
    uint64_t cumulative = 0;
    for (size_t i = 0; i < bounds_.size(); ++i) {
        cumulative += counts_[i];
        o << name << "_bucket{" << labels << sep << "le=\"" << bounds_[i] << "\"} " << cumulative
          << "\n";
    }
    o << name << "_bucket{" << labels << sep << "le=\"+Inf\"} " << count_ << "\n";
    const std::string braces = labels.empty() ? "" : "{" + labels + "}";
    o << name << "_sum" << braces << " " << sum_ << "\n";
    o << name << "_count" << braces << " " << count_ << "\n";
}

std::string prometheus_label(const std::string& value) {
    std::string out;
    for (char c : value) {
        if (c == '\\' || c == '"') out += '\\';
        if (c == '\n') {
            out += "\\n";
            continue;
        }
        out += c;
    }
    return out;
}

Metrics::Metrics() : render_({kRenderBuckets.begin(), kRenderBuckets.end()}) {}

void Metrics::observe_render(double seconds) {
    std::lock_guard<std::mutex> lock(mutex_);
    render_.observe(seconds);
}

void Metrics::count_response(int status) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++responses_[status];
}

void Metrics::observe_request(const std::string& method, const std::string& route, double seconds) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = requests_.find({route, method});
    if (it == requests_.end())
        it = requests_
                 .emplace(std::make_pair(route, method),
                          Histogram({kRequestBuckets.begin(), kRequestBuckets.end()}))
                 .first;
    it->second.observe(seconds);
}

std::string Metrics::render_text() const {
    std::ostringstream o;
    o.precision(12);  // sums of seconds over days keep their milliseconds
    o << build_info_text() << process_metrics_text(read_process_stats());
    std::lock_guard<std::mutex> lock(mutex_);
    o << "# HELP pbgid_render_seconds Wall time of finished renders, from start to outputs "
         "written.\n"
         "# TYPE pbgid_render_seconds histogram\n";
    render_.write(o, "pbgid_render_seconds", "");
    o << "# HELP pbgid_http_request_duration_seconds Time from a request's arrival to its "
         "response, by route pattern and method.\n"
         "# TYPE pbgid_http_request_duration_seconds histogram\n";
    for (const auto& [key, h] : requests_)
        h.write(o, "pbgid_http_request_duration_seconds",
                "route=\"" + prometheus_label(key.first) + "\",method=\"" +
                    prometheus_label(key.second) + "\"");
    o << "# HELP pbgid_http_responses_total HTTP responses by status code.\n"
         "# TYPE pbgid_http_responses_total counter\n";
    for (const auto& [status, n] : responses_)
        o << "pbgid_http_responses_total{code=\"" << status << "\"} " << n << "\n";
    return o.str();
}

}  // namespace pbgi::server
