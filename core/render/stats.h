#pragma once
/// Named timings and counts a render reports (`--stats`, the daemon's job record).
#include <map>
#include <string>

namespace pbgi {

/// Timings in milliseconds and counts, keyed by name; ordered so reports are stable.
struct RenderStats {
    std::map<std::string, double> timings_ms;
    std::map<std::string, double> counts;
    void merge(const RenderStats& o) {
        for (const auto& [k, v] : o.timings_ms) timings_ms[k] += v;
        for (const auto& [k, v] : o.counts) counts[k] = v;
    }
};

}  // namespace pbgi
