#pragma once
/// One log line per HTTP request: method, route, path, status, bytes, duration and the client's
/// address, as JSON fields (--log-format json) and in the message.
#include <cstdint>
#include <string>

namespace pbgi::server {

/// What the access log records about one finished request.
struct AccessRecord {
    std::string method;
    std::string route;  ///< the route table's pattern (`/v1/jobs/{id}`); "" when none matched
    std::string path;   ///< the request path, without the query
    int status = 0;
    uint64_t bytes = 0;  ///< response body bytes
    double seconds = 0;  ///< from the request's arrival to its response
    std::string remote;  ///< the client's address
};

/// Logs `r` at info: `GET /v1/jobs/ab12 -> 200 (route /v1/jobs/{id}, 512 B, 1.3 ms, 127.0.0.1)`.
void log_access(const AccessRecord& r);

}  // namespace pbgi::server
