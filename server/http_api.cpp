#include "http_api.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "access_log.h"
#include "api_error.h"
#include "auth.h"
#include "dashboard_routes.h"
#include "host_check.h"
#include "http_request.h"
#include "http_response.h"
#include "http_transport.h"
#include "transport/asio_transport.h"
#include "transport/connection_metrics.h"

namespace pbgi::server {

HttpApi::HttpApi(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
                 Scheduler& scheduler, Metrics& metrics)
    : config_(config),
      metrics_(metrics),
      streams_(config.max_event_streams, config.max_streams_per_client),
      context_{config, db, scenes, cache, scheduler, metrics, streams_, ready_, now_ms(), {}} {
    add_ops_routes(table_, context_);
    add_scene_routes(table_, context_);
    add_job_routes(table_, context_);
    add_render_routes(table_, context_);
    add_dashboard_routes(table_, context_);  // `/`, previews (issue 15)
    if (config.http_transport == "asio")
        asio_ = std::make_unique<AsioTransport>(*this);
    else
        transport_ = std::make_unique<HttplibTransport>(*this);
    context_.transport_metrics = [this] {
        const AsioServer::Counters t = asio_ ? asio_->counters() : AsioServer::Counters{};
        return connection_metrics_text(asio_ ? &t : nullptr, streams_.open(), streams_.totals());
    };
}

HttpApi::~HttpApi() = default;

int HttpApi::bind() {
    port_ = asio_ ? asio_->bind() : transport_->bind();
    return port_;
}

bool HttpApi::serve() { return asio_ ? asio_->serve() : transport_->serve(); }

void HttpApi::stop() {
    if (asio_)
        asio_->stop();
    else
        transport_->stop();
}

uint64_t HttpApi::body_cap(BodyKind kind) const {
    return kind == BodyKind::Upload ? config_.max_upload_bytes : config_.max_json_bytes;
}

bool HttpApi::host_allowed(const std::string& host_header) const {
    return pbgi::server::host_allowed(HostPolicy{config_.host, port_, config_.allow_hosts},
                                      host_header);
}

bool HttpApi::admit(const Route* route, const Request& req, Response& res) const {
    auto fail = [&](ApiError e) {
        send_error(res, e);
        // The body is never read: it must not be parsed as the next request.
        if (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0" &&
            !res.has_header("Connection"))
            res.set_header("Connection", "close");
        return true;
    };
    if (int(req.path.size()) > config_.max_path_bytes ||
        int(req.target.size()) > config_.max_target_bytes)
        return fail(ApiError(414, "uri_too_long",
                             "path over " + std::to_string(config_.max_path_bytes) + " bytes",
                             "path"));
    for (char c : req.path)
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
            return fail(ApiError(400, "invalid_path", "control character in the path", "path"));
    if (req.path.find("/..") != std::string::npos || req.path.find("\\") != std::string::npos)
        return fail(ApiError(400, "invalid_path", "path traversal in the path", "path"));
    if (int(req.headers.size()) > config_.max_headers)
        return fail(ApiError(431, "headers_too_large",
                             "more than " + std::to_string(config_.max_headers) + " headers"));
    if (!host_allowed(req.get_header_value("Host")))
        return fail(ApiError(400, "invalid_host", "Host is not this server's address", "Host"));
    // Only outputs honour Range (send_file); the library would otherwise cut any answer, JSON
    // and errors included, to the range and still call it 200.
    if (!req.ranges.empty() && !(route && route->ranges)) const_cast<Request&>(req).ranges.clear();
    if (is_token_free_dashboard_request(req)) return false;  // issue 15

    if (!config_.token.empty() && req.path != "/livez" && req.path != "/readyz") {
        if (!bearer_matches(req.get_header_value("Authorization"), config_.token))
            return fail(
                ApiError(401, "unauthorized", "missing or wrong bearer token", "Authorization"));
    }
    if (req.has_header("Transfer-Encoding"))
        return fail(ApiError(411, "length_required",
                             "chunked bodies are not accepted; send Content-Length",
                             "Transfer-Encoding"));
    if (req.has_header("Content-Encoding") &&
        lower(req.get_header_value("Content-Encoding")) != "identity")
        return fail(ApiError(415, "unsupported_media_type", "compressed bodies are not accepted",
                             "Content-Encoding"));
    const BodyKind kind = route ? route->body : BodyKind::None;
    uint64_t length = 0;
    // Two lengths are a request-smuggling attempt (RFC 9112 6.3): a proxy may frame the body by
    // one, we by the other. Refused before any body byte is read.
    if (req.get_header_value_count("Content-Length") > 1)
        return fail(ApiError(400, "invalid_request", "Content-Length given more than once",
                             "Content-Length"));
    if (req.has_header("Content-Length")) {
        const std::string v = req.get_header_value("Content-Length");
        if (v.empty() || v.size() > 19 ||
            !std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; }))
            return fail(ApiError(400, "invalid_request", "bad Content-Length", "Content-Length"));
        length = std::stoull(v);
    } else if (kind != BodyKind::None) {
        return fail(ApiError(411, "length_required", "this route needs a Content-Length",
                             "Content-Length"));
    } else {
        // No Content-Length and no chunking means no body (RFC 9112 6.3), but 0.11.4 would read
        // a POST or DELETE "until close" and stall for the read timeout: say so.
        const_cast<Request&>(req).set_header("Content-Length", "0");
    }
    const uint64_t cap = body_cap(kind);
    if (length > cap)
        return fail(ApiError(413, "payload_too_large",
                             "body of " + std::to_string(length) + " bytes is over the cap of " +
                                 std::to_string(cap),
                             "Content-Length"));
    try {
        if (kind == BodyKind::Upload) scene_format(req);
        if (kind == BodyKind::Json && media_type(req) != "application/json")
            throw ApiError(415, "unsupported_media_type", "send application/json", "Content-Type");
    } catch (const ApiError& e) {
        return fail(e);
    }
    return false;
}

void HttpApi::answer_unrouted(const Request& req, Response& res) const {
    const std::string allow = res.status == 404 ? table_.allowed(req.path) : "";
    // A 404 from a route of this very method is a real 404 (a handler's bodiless one).
    if (!allow.empty() && (", " + allow + ",").find(", " + req.method + ",") == std::string::npos) {
        res.set_header("Allow", allow);
        send_error(
            res, ApiError(405, "method_not_allowed",
                          req.path + " is served with " + allow + ", not " + req.method, "method"));
    } else if (res.status == 404)
        send_error(res, ApiError(404, "not_found", "no such route for " + req.method, "path"));
    else if (res.status == 416)
        send_error(res, ApiError(416, "range_not_satisfiable", "malformed Range", "Range"));
    else
        send_error(res,
                   ApiError(res.status, "http_error", "HTTP error " + std::to_string(res.status)));
}

void HttpApi::on_response(const Route* route, const Request& req, const Response& res,
                          double seconds) const {
    // Labelled by the route's pattern, never the raw path: as many series as routes.
    const std::string name = route ? route->name : "";
    metrics_.count_response(res.status);
    metrics_.observe_request(req.method, name, seconds);
    // A content provider's body (downloads) is not in res.body; a HEAD sends none.
    const uint64_t bytes = req.method == "HEAD" ? 0
                           : res.body.empty()   ? uint64_t(res.content_length_)
                                                : uint64_t(res.body.size());
    log_access({req.method, name, req.path, res.status, bytes, seconds, req.remote_addr});
}

}  // namespace pbgi::server
