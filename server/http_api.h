#pragma once
/// The HTTP API (api/openapi.yaml): the one route table (routes_*.cpp by resource), the checks
/// every request passes before routing and before any body byte is read (admit), the answer
/// for a request no route takes, and the one per-request hook (on_response) for metrics and
/// logs. The transport that serves it (sockets, threads, timeouts) is transport/asio_transport.*
/// (an event loop, the default) or http_transport.* (cpp-httplib, a thread per connection).
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "http_route.h"
#include "metrics.h"
#include "routes.h"
#include "scene_store.h"
#include "scheduler.h"
#include "stream_limit.h"

namespace pbgi::server {

class AsioTransport;
class HttplibTransport;

class HttpApi {
  public:
    HttpApi(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
            Scheduler& scheduler, Metrics& metrics);
    ~HttpApi();

    /// Binds the listening socket; returns the port (the chosen one when config port is 0), or
    /// -1 on failure.
    int bind();
    /// Serves until stop(); returns false when the listener failed.
    bool serve();
    void stop();
    void set_ready(bool ready) { ready_.store(ready); }

    // What a transport serves.
    const RouteTable& routes() const { return table_; }
    const Config& config() const { return config_; }
    /// The byte cap for a body of `kind` (--max-upload-bytes or --max-json-bytes).
    uint64_t body_cap(BodyKind kind) const;
    /// Checks run before routing and before any body byte is read (path, header count, Host,
    /// token, framing, Content-Length against the route's cap, media type; Range dropped where
    /// the route takes none). `route` is routes().find(method, path), null when none. Returns
    /// true when it refused the request (the error is in `res`; send it, read no body).
    bool admit(const Route* route, const Request& req, Response& res) const;
    /// The error for a request that no handler answered with a body: 405 with Allow for a known
    /// path's wrong method, 404, 416 for a malformed Range, else the status as an error body.
    void answer_unrouted(const Request& req, Response& res) const;
    /// The one per-request hook (response counts, the per-route duration histogram, the access
    /// log): the transport calls it once per answered request, after sending. `route` is the
    /// route that served it, null when none did; `seconds` runs from the request's head being
    /// read (before routing) to the response sent.
    void on_response(const Route* route, const Request& req, const Response& res,
                     double seconds) const;

  private:
    bool host_allowed(const std::string& host) const;

    const Config& config_;
    Metrics& metrics_;
    StreamLimit streams_;  ///< open /events streams (--max-event-streams)
    std::atomic<bool> ready_{false};
    ApiContext context_;  ///< what the handlers work on
    RouteTable table_;
    std::unique_ptr<HttplibTransport> transport_;  ///< --http-transport=httplib
    std::unique_ptr<AsioTransport> asio_;          ///< --http-transport=asio (the default)
    int port_ = 0;  ///< the bound port, for the Host check (set before serving)
};

}  // namespace pbgi::server
