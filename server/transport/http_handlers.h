#pragma once
/// What the event-driven transport (asio_server.h) calls, in cpp-httplib's request and response
/// types so the route handlers serve either transport unchanged.
#include <httplib.h>

#include <chrono>
#include <functional>
#include <string>

namespace pbgi::server {

struct HttpHandlers {
    /// Checks run on the event loop once the head is in, before any body byte is read (and
    /// before a 100 Continue): true when they answered (`res` filled). They must not block.
    std::function<bool(const httplib::Request&, httplib::Response&)> precheck;
    /// Routes answered on the event loop itself (`/livez`), so they answer however busy the
    /// workers are: true when answered. They must not block.
    std::function<bool(const httplib::Request&, httplib::Response&)> on_loop;
    /// Routes the complete request and runs its handler, on a worker thread. Sets `res.status`
    /// (404 or 405 when no route matches) and the body or a content provider.
    std::function<void(httplib::Request&, httplib::Response&)> handle;
    /// Fills an error the transport itself decided (400 malformed, 408 too slow, 416 bad Range,
    /// 431 head too large, 429/503 too many connections) in the API's error format.
    std::function<void(httplib::Response&, int status, const std::string& code,
                       const std::string& message, const std::string& where)>
        error;
    /// Called once per answer once it is sent (or the connection lost), on the loop thread:
    /// the access log and metrics, with the seconds from the head read to the last byte sent.
    std::function<void(const httplib::Request&, const httplib::Response&, double seconds)> log;
};

/// The transport's limits (config.h has the flags).
struct TransportOptions {
    std::string host = "127.0.0.1";
    int port = 0;
    size_t min_threads = 4;    ///< handler threads kept
    size_t max_threads = 256;  ///< handler threads at most (requests, not connections)
    /// Threads that call content providers (event streams, downloads): each call is short,
    /// and a thousand streams polled five times a second need no more.
    size_t stream_threads = 2;
    std::chrono::milliseconds head_timeout{10000};   ///< the whole request head, from its start
    std::chrono::milliseconds keep_alive{5000};      ///< idle between two requests
    std::chrono::milliseconds body_timeout{10000};   ///< the body: this plus size / min_body_rate
    double min_body_rate = 16384;                    ///< bytes per second
    std::chrono::milliseconds write_timeout{30000};  ///< one write of the answer
    size_t max_head_bytes = 64 << 10;
    int max_connections = 10000;           ///< open at once, all clients
    int max_connections_per_client = 256;  ///< open at once from one address
    int max_requests_per_connection = 1000;
};

/// Waits between two polls of an event stream's provider. Under cpp-httplib the provider runs
/// in a loop on its connection's thread, so this sleeps; under the event transport it returns
/// at once and the transport calls the provider again after `ms`, from a timer.
void event_stream_wait(std::chrono::milliseconds ms);

/// Set by the event transport around a provider call: the wait the provider asked for.
struct EventPull {
    std::chrono::milliseconds wait{0};
};
/// The pull in progress on this thread, or null (cpp-httplib's thread).
EventPull*& current_event_pull();

}  // namespace pbgi::server
