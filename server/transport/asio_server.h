#pragma once
/// The event-driven HTTP/1.1 transport (issue 18 item 1). cpp-httplib 0.11 gives each connection
/// a thread for its whole life, with a timeout per recv() and none for the request: 260 slow
/// clients or 500 event streams took every thread and /livez with them. Here one Boost.Asio loop
/// thread holds every connection: it reads each request head within a deadline from its first
/// byte, the body within a deadline that grows with its length, caps the connections of each
/// client address, answers /livez itself, and hands only complete requests to a pool of handler
/// threads (sized by requests being handled, not by connections). Event streams hold no thread:
/// the loop calls their provider from a timer on a pool thread, at the pace it asks for
/// (event_stream_wait).
#include <cstdint>
#include <memory>

#include "http_handlers.h"

namespace pbgi::server {

class AsioServer {
  public:
    AsioServer(TransportOptions options, HttpHandlers handlers);
    ~AsioServer();

    /// Binds and listens; returns the port (the chosen one for port 0), or -1.
    int bind();
    /// Runs the loop on this thread until stop(); false when the listener failed.
    bool serve();
    /// Stops accepting, lets requests being handled answer (5 s at most), closes the rest.
    void stop();

    /// What the loop has accepted, refused and closed (/metrics: pbgid_http_connections_*).
    struct Counters {
        uint64_t accepted = 0;
        uint64_t refused_per_client = 0;  ///< 429, --max-connections-per-client
        uint64_t refused_total = 0;       ///< 503, --max-connections
        uint64_t head_timeouts = 0;       ///< 408, a head slower than --head-timeout
        uint64_t body_timeouts = 0;       ///< 408, a body slower than its deadline
        /// Closed before a byte of a request: idle past --keep-alive after one, or a new
        /// connection silent for --head-timeout.
        uint64_t idle_closed = 0;
        uint64_t requests = 0;             ///< request heads read
        uint64_t keep_alive_requests = 0;  ///< of those, on a connection after its first
        int open = 0, peak_open = 0;
        size_t handler_threads = 0, handler_threads_peak = 0, handler_queue = 0;
    };
    Counters counters() const;

    struct Impl;  ///< the loop, the acceptor and the connections (asio_server.cpp)

  private:
    std::unique_ptr<Impl> impl_;
};

/// Raises this process's soft RLIMIT_NOFILE to its hard limit (every connection is a file);
/// returns the soft limit now in force.
uint64_t raise_open_file_limit();

}  // namespace pbgi::server
