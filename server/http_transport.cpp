#include "http_transport.h"

#include <httplib.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "api_error.h"
#include "http_api.h"
#include "http_pool.h"
#include "http_response.h"
#include "util/timer.h"

namespace pbgi::server {
namespace {

using HandlerResponse = httplib::Server::HandlerResponse;

// The route of the request this thread serves, from the pre-routing check to the logger: the
// library serves a connection on one thread, so these calls for one request share it.
thread_local const Route* t_route = nullptr;
// When this thread's request had its head read (the pre-routing check), for its duration.
thread_local std::chrono::steady_clock::time_point t_start;

// Reads an upload through the content reader with a byte cap and a minimum transfer rate, so a
// slow-drip client cannot hold a thread for ever.
std::string read_upload(const Request& req, const httplib::ContentReader& reader, uint64_t cap,
                        double min_rate) {
    const uint64_t expected = std::stoull(req.get_header_value("Content-Length"));
    std::string body;
    body.reserve(size_t(std::min<uint64_t>(expected, cap)));
    bool too_big = false, too_slow = false;
    pbgi::Timer t;
    reader([&](const char* data, size_t n) {
        if (body.size() + n > cap) {
            too_big = true;
            return false;
        }
        body.append(data, n);
        const double s = t.ms() / 1000.0;
        if (s > 10.0 && double(body.size()) < min_rate * s) {
            too_slow = true;
            return false;
        }
        return true;
    });
    if (too_big)
        throw ApiError(413, "payload_too_large",
                       "body over the upload cap of " + std::to_string(cap) + " bytes",
                       "Content-Length");
    if (too_slow)
        throw ApiError(408, "request_timeout", "upload slower than the minimum transfer rate");
    if (body.size() != expected)
        throw ApiError(400, "incomplete_body",
                       "received " + std::to_string(body.size()) + " of " +
                           std::to_string(expected) + " bytes");
    return body;
}

}  // namespace

HttplibTransport::HttplibTransport(HttpApi& api)
    : api_(api), server_(std::make_unique<httplib::Server>()) {
    httplib::Server& svr = *server_;
    const Config& config = api.config();
    const int pool = std::max(4, config.http_threads);
    // Debian's compiled cpp-httplib ignores CPPHTTPLIB_THREAD_POOL_COUNT: size the pool here. A
    // connection holds its thread until it closes (slow headers included), so the pool grows
    // with the connections instead of queueing /livez behind them (http_pool.h).
    const size_t max_pool = size_t(std::max(256, 16 * pool));
    svr.new_task_queue = [pool, max_pool] { return new ElasticTaskQueue(size_t(pool), max_pool); };
    svr.set_payload_max_length(size_t(std::max(config.max_upload_bytes, config.max_json_bytes)));
    svr.set_tcp_nodelay(true);  // small JSON answers must not wait for the client's delayed ACK
    // Each recv() may wait this long (0.11.4 has no whole-request deadline); an idle keep-alive
    // connection is closed after 2 s, and a busy one after 100 requests, freeing its thread.
    svr.set_read_timeout(5);
    svr.set_write_timeout(30);
    svr.set_keep_alive_timeout(2);
    svr.set_keep_alive_max_count(100);

    // Runs before the body is read (and again before the 100 Continue).
    auto precheck = [&api](const Request& req, Response& res) -> HandlerResponse {
        t_start = std::chrono::steady_clock::now();
        t_route = api.routes().find(req.method, req.path);
        return api.admit(t_route, req, res) ? HandlerResponse::Handled : HandlerResponse::Unhandled;
    };
    svr.set_pre_routing_handler(precheck);
    svr.set_expect_100_continue_handler([precheck](const Request& req, Response& res) {
        return precheck(req, res) == HandlerResponse::Handled ? res.status : 100;
    });
    svr.set_exception_handler([](const Request&, Response& res, std::exception_ptr ep) {
        send_error(res, to_api_error(ep));
    });
    svr.set_error_handler(httplib::Server::HandlerWithResponse(
        [&api](const Request& req, Response& res) -> HandlerResponse {
            if (!res.body.empty()) return HandlerResponse::Unhandled;
            api.answer_unrouted(req, res);
            return HandlerResponse::Handled;
        }));
    svr.set_logger([&api](const Request& req, const Response& res) {
        // A request the library refused before routing (a malformed head) had no start: 0 s.
        const bool started = t_start != std::chrono::steady_clock::time_point{};
        const std::chrono::duration<double> seconds =
            started ? std::chrono::steady_clock::now() - t_start : std::chrono::duration<double>(0);
        api.on_response(t_route, req, res, seconds.count());
        t_start = {};
        t_route = nullptr;
    });

    for (const Route& route : api.routes().routes()) {
        const Route* r = &route;  // the table is built once and outlives the server
        auto handler = [r](const Request& req, Response& res) { dispatch(*r, req, res); };
        if (r->method == "GET") {
            svr.Get(r->pattern, handler);
            continue;
        }
        if (r->body == BodyKind::Upload) {
            // Read through the content reader at the upload's cap and minimum rate; a request
            // with no body bytes comes to `handler` below with an empty one.
            const uint64_t cap = api.body_cap(r->body);
            const double rate = config.min_upload_rate;
            auto reading = [r, cap, rate](const Request& req, Response& res,
                                          const httplib::ContentReader& reader) {
                guarded(res, [&] {
                    const_cast<Request&>(req).body = read_upload(req, reader, cap, rate);
                    dispatch(*r, req, res);
                });
            };
            if (r->method == "POST") svr.Post(r->pattern, reading);
            if (r->method == "PATCH") svr.Patch(r->pattern, reading);
            if (r->method == "DELETE") svr.Delete(r->pattern, reading);
        }
        if (r->method == "POST") svr.Post(r->pattern, handler);
        if (r->method == "PATCH") svr.Patch(r->pattern, handler);
        if (r->method == "DELETE") svr.Delete(r->pattern, handler);
    }
}

HttplibTransport::~HttplibTransport() = default;

int HttplibTransport::bind() {
    const Config& config = api_.config();
    // 0.11.4's default sets SO_REUSEPORT, so a second daemon could bind our port and take half of
    // the connections; SO_REUSEADDR alone still allows a restart over TIME_WAIT sockets.
    int listen_fd = -1;
    server_->set_socket_options([&listen_fd](int sock) {
        int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
        listen_fd = sock;
    });
    int port = -1;
    if (config.port == 0)
        port = server_->bind_to_any_port(config.host);
    else
        port = server_->bind_to_port(config.host, config.port) ? config.port : -1;
    // 0.11.4 listens with a backlog of 5: 16 clients connecting at once had handshakes dropped
    // and retried a second later, and some were reset. Linux lets listen() raise it in place.
    if (port > 0 && listen_fd >= 0 && ::listen(listen_fd, 1024) != 0)
        spdlog::warn("cannot raise the listen backlog: {}", std::strerror(errno));
    return port;
}

bool HttplibTransport::serve() { return server_->listen_after_bind(); }

void HttplibTransport::stop() { server_->stop(); }

}  // namespace pbgi::server
