#pragma once
/// HttpApi's route table served by the event transport (asio_server.h), the default
/// (--http-transport=asio); http_transport.h is cpp-httplib's thread per connection.
#include <memory>

#include "asio_server.h"

namespace pbgi::server {

class HttpApi;

class AsioTransport {
  public:
    /// `api` outlives the transport.
    explicit AsioTransport(HttpApi& api);
    ~AsioTransport();

    /// Binds the configured host and port; returns the port (the chosen one when the config's
    /// is 0), or -1 on failure.
    int bind();
    /// Serves until stop(); returns false when the listener failed.
    bool serve();
    void stop();
    /// The loop's connection counters (any thread).
    AsioServer::Counters counters() const { return server_->counters(); }

  private:
    HttpApi& api_;
    std::unique_ptr<AsioServer> server_;
};

}  // namespace pbgi::server
