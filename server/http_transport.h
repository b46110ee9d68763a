#pragma once
/// The transport: cpp-httplib 0.11.4 serving HttpApi's route table. Everything about sockets
/// and threads lives here (the elastic pool, timeouts, keep-alive, the listen backlog, reading
/// upload bodies at a minimum rate); the API only sees (request, response) pairs.
#include <memory>

namespace httplib {
class Server;
}

namespace pbgi::server {

class HttpApi;

class HttplibTransport {
  public:
    /// Registers every route of `api.routes()`; `api` outlives the transport.
    explicit HttplibTransport(HttpApi& api);
    ~HttplibTransport();

    /// Binds the configured host and port; returns the port (the chosen one when the config's
    /// is 0), or -1 on failure.
    int bind();
    /// Serves until stop(); returns false when the listener failed.
    bool serve();
    void stop();

  private:
    HttpApi& api_;
    std::unique_ptr<httplib::Server> server_;
};

}  // namespace pbgi::server
