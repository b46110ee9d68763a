#include "access_log.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "log_context.h"

namespace pbgi::server {

void log_access(const AccessRecord& r) {
    if (!spdlog::should_log(spdlog::level::info)) return;
    const double ms = std::round(r.seconds * 1e6) / 1e3;  // microsecond resolution
    // Fields of an enclosing scope (a handler's job) stay; these win over any of the same key.
    LogScope scope({{"method", r.method},
                    {"route", r.route},
                    {"path", r.path},
                    {"status", r.status},
                    {"bytes", r.bytes},
                    {"duration_ms", ms},
                    {"remote", r.remote}});
    // "METHOD PATH -> STATUS" first: tests and people grep for it.
    spdlog::info("{} {} -> {} (route {}, {} B, {} ms, {})", r.method, r.path, r.status,
                 r.route.empty() ? "none" : r.route, r.bytes, ms, r.remote);
}

}  // namespace pbgi::server
