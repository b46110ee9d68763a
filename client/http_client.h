#pragma once
/// The client's HTTP to pbgid, through cpp-httplib (http:// or https://, a bearer token, the
/// daemon's JSON errors as pbgi::Error) and its server-sent events.
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace httplib {
class Client;
class Result;
}  // namespace httplib

namespace pbgi {

/// Where pbgid is and how to authenticate: --server or $PBGI_SERVER (default
/// http://127.0.0.1:8642), --token-file or $PBGI_TOKEN_FILE.
struct Connection {
    std::string server, token_file;
};

/// A status and a body.
struct HttpReply {
    int status = 0;
    std::string body;
    /// The body as JSON; throws Error when it is not.
    nlohmann::json json() const;
};

/// One client per command; connections are kept alive between requests.
class PbgidClient {
  public:
    /// Throws InvalidSettings for an unusable URL or an unreadable token file.
    explicit PbgidClient(const Connection& connection);
    ~PbgidClient();
    HttpReply get(const std::string& path);
    HttpReply head(const std::string& path);
    HttpReply post(const std::string& path, const std::string& body,
                   const std::string& content_type);
    /// GETs `path` into the file `output` through a temporary file and rename; returns the status
    /// and, unless it is 200, the body (the error) instead of writing.
    HttpReply download(const std::string& path, const std::string& output);
    /// Follows a text/event-stream, calling on_event(event, data) per event until it returns
    /// false or the stream ends. Returns false when the connection failed or broke.
    bool events(const std::string& path,
                const std::function<bool(const std::string&, const std::string&)>& on_event);
    /// The server's URL, for messages.
    const std::string& url() const { return url_; }

  private:
    HttpReply reply(const httplib::Result& res) const;  // throws when nothing came back
    std::string url_;
    std::unique_ptr<httplib::Client> http_;
};

/// The daemon's JSON error (`{"error": {"code", "message", "where"}}`) as an exception naming
/// `what` failed.
[[noreturn]] void throw_reply(const HttpReply& reply, const std::string& what);

}  // namespace pbgi
