#pragma once
/// Serves the routes registered on an httplib::Server through the event transport: its
/// pre-routing check, routing (HEAD as GET, content-reader routes, regex matches), error handler
/// and logger run exactly as its own connection threads would run them, so the one route table
/// (http_api.cpp) serves either transport and --http-transport=httplib stays a fallback.
#include <httplib.h>

#include "http_handlers.h"

namespace pbgi::server {

/// HttpHandlers over `svr`'s routes. `on_loop` answers the routes that must not wait for a
/// handler thread (/livez); `error` fills the transport's own errors. `svr` must outlive them.
HttpHandlers handlers_from_httplib(
    httplib::Server& svr,
    std::function<bool(const httplib::Request&, httplib::Response&)> on_loop,
    std::function<void(httplib::Response&, int, const std::string&, const std::string&,
                       const std::string&)>
        error);

}  // namespace pbgi::server
