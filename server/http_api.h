#pragma once
/// The HTTP API (api/openapi.yaml): routes as small lambdas over the stores and the scheduler,
/// limits enforced before routing and before any body is read, one error mapping.
#include <atomic>
#include <memory>
#include <string>

#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "metrics.h"
#include "scene_store.h"
#include "scheduler.h"
#include "stream_limit.h"

namespace httplib {
class Server;
}

namespace pbgi::server {

class AsioServer;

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

  private:
    void routes();
    int bind_asio();
    bool host_allowed(const std::string& host) const;

    const Config& config_;
    Database& db_;
    SceneStore& scenes_;
    CloudCache& cache_;
    Scheduler& scheduler_;
    Metrics& metrics_;
    std::unique_ptr<httplib::Server> server_;  ///< the routes; also the listener with httplib
    std::unique_ptr<AsioServer> asio_;         ///< the listener with --http-transport=asio
    StreamLimit streams_;  ///< open /events streams (--max-event-streams)
    std::atomic<bool> ready_{false};
    int64_t started_ms_ = 0;
    int port_ = 0;
};

}  // namespace pbgi::server
