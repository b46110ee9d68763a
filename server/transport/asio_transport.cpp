#include "asio_transport.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "api_error.h"
#include "asio_server.h"
#include "http_api.h"
#include "http_response.h"

namespace pbgi::server {

AsioTransport::AsioTransport(HttpApi& api) : api_(api) {
    const Config& config = api.config();
    TransportOptions o;
    o.host = config.host;
    o.port = config.port;
    o.min_threads = size_t(std::max(4, config.http_threads));
    o.max_threads = std::max<size_t>(256, 16 * o.min_threads);
    o.head_timeout = std::chrono::seconds(config.head_timeout_s);
    o.body_timeout = o.head_timeout;  // plus the body's size at the minimum upload rate
    o.keep_alive = std::chrono::seconds(config.keep_alive_s);
    o.min_body_rate = config.min_upload_rate;
    o.max_head_bytes = size_t(std::max(64 << 10, config.max_target_bytes * 4));
    const uint64_t files = raise_open_file_limit();
    // Files for the database, scenes, outputs and cache beside the connections.
    o.max_connections = int(std::min<uint64_t>(uint64_t(config.max_connections),
                                               files > 256 ? files - 128 : files / 2));
    o.max_connections_per_client = config.max_connections_per_client;

    HttpHandlers h;
    HttpApi* a = &api;
    h.precheck = [a](const Request& req, Response& res) {
        return a->admit(a->routes().find(req.method, req.path), req, res);
    };
    // Liveness and readiness never wait behind handler work: their handlers only read a flag.
    h.on_loop = [a](const Request& req, Response& res) {
        if (req.path != "/livez" && req.path != "/readyz") return false;
        const Route* r = a->routes().find(req.method, req.path);
        if (!r) return false;
        dispatch(*r, req, res);
        return true;
    };
    h.handle = [a](Request& req, Response& res) {
        const Route* r = a->routes().find(req.method, req.path, &req.matches);
        if (r)
            dispatch(*r, req, res);
        else
            res.status = 404;
        if (res.status == -1) res.status = 200;
        if (res.status >= 400 && res.body.empty()) a->answer_unrouted(req, res);
    };
    h.error = [](Response& res, int status, const std::string& code, const std::string& message,
                 const std::string& where) {
        send_error(res,
                   ApiError(status, code, message, where, status == 429 || status == 503 ? 5 : 0));
    };
    h.log = [a](const Request& req, const Response& res, double seconds) {
        a->on_response(req.method.empty() ? nullptr : a->routes().find(req.method, req.path), req,
                       res, seconds);
    };
    server_ = std::make_unique<AsioServer>(o, std::move(h));
    spdlog::debug("HTTP: event loop, {} connections at most ({} per client; {} open files)",
                  o.max_connections, o.max_connections_per_client, files);
}

AsioTransport::~AsioTransport() = default;

int AsioTransport::bind() { return server_->bind(); }

bool AsioTransport::serve() { return server_->serve(); }

void AsioTransport::stop() { server_->stop(); }

}  // namespace pbgi::server
