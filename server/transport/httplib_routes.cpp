#include "httplib_routes.h"

#include <algorithm>
#include <cstring>

namespace pbgi::server {
namespace {

// cpp-httplib 0.11 keeps Server::routing() and its handlers private, with no way to run a
// request it did not read from its own socket. An explicit instantiation may name private
// members (C++17 [temp.spec]/6), which lets a friend hand out their pointers; the Debian
// library exports routing(), and the header we compile against is the one it was built from.
template <typename Tag, typename Tag::type Member>
struct Expose {
    friend typename Tag::type member(Tag) { return Member; }
};

using Server = httplib::Server;
struct Routing {
    using type = bool (Server::*)(httplib::Request&, httplib::Response&, httplib::Stream&);
    friend type member(Routing);
};
struct PreRouting {
    using type = Server::HandlerWithResponse Server::*;
    friend type member(PreRouting);
};
struct ErrorHandler {
    using type = Server::HandlerWithResponse Server::*;
    friend type member(ErrorHandler);
};
struct ExceptionHandler {
    using type = Server::ExceptionHandler Server::*;
    friend type member(ExceptionHandler);
};
struct LoggerMember {
    using type = httplib::Logger Server::*;
    friend type member(LoggerMember);
};
template struct Expose<Routing, &Server::routing>;
template struct Expose<PreRouting, &Server::pre_routing_handler_>;
template struct Expose<ErrorHandler, &Server::error_handler_>;
template struct Expose<ExceptionHandler, &Server::exception_handler_>;
template struct Expose<LoggerMember, &Server::logger_>;

// The body the transport already read, replayed to routing()'s content readers.
class BodyStream : public httplib::Stream {
  public:
    BodyStream(const std::string& bytes, const httplib::Request& req) : bytes_(bytes), req_(req) {}
    bool is_readable() const override { return true; }
    bool is_writable() const override { return false; }
    ssize_t read(char* ptr, size_t size) override {
        const size_t n = std::min(size, bytes_.size() - at_);
        std::memcpy(ptr, bytes_.data() + at_, n);
        at_ += n;
        return ssize_t(n);
    }
    ssize_t write(const char*, size_t) override { return -1; }
    void get_remote_ip_and_port(std::string& ip, int& port) const override {
        ip = req_.remote_addr;
        port = req_.remote_port;
    }
    void get_local_ip_and_port(std::string& ip, int& port) const override {
        ip = req_.local_addr;
        port = req_.local_port;
    }
    socket_t socket() const override { return INVALID_SOCKET; }

  private:
    const std::string& bytes_;
    const httplib::Request& req_;
    size_t at_ = 0;
};

}  // namespace

HttpHandlers handlers_from_httplib(
    Server& svr, std::function<bool(const httplib::Request&, httplib::Response&)> on_loop,
    std::function<void(httplib::Response&, int, const std::string&, const std::string&,
                       const std::string&)>
        error) {
    HttpHandlers h;
    h.precheck = [&svr](const httplib::Request& req, httplib::Response& res) {
        const auto& pre = svr.*member(PreRouting());
        return pre && pre(req, res) == Server::HandlerResponse::Handled;
    };
    h.on_loop = std::move(on_loop);
    h.handle = [&svr](httplib::Request& req, httplib::Response& res) {
        // What Server::process_request does around routing() in 0.11.4; routing() reads the
        // body back into req.body (or hands it to a content-reader route).
        const std::string bytes = std::move(req.body);
        req.body.clear();
        BodyStream body(bytes, req);
        bool routed = false;
        try {
            routed = (svr.*member(Routing()))(req, res, body);
        } catch (...) {
            const auto& on_exception = svr.*member(ExceptionHandler());
            if (on_exception) {
                on_exception(req, res, std::current_exception());
                routed = true;
            } else {
                res.status = 500;
            }
        }
        if (res.status == -1) res.status = routed ? (req.ranges.empty() ? 200 : 206) : 404;
        const auto& on_error = svr.*member(ErrorHandler());
        if (res.status >= 400 && on_error) on_error(req, res);
    };
    h.error = std::move(error);
    h.log = [&svr](const httplib::Request& req, const httplib::Response& res) {
        const auto& logger = svr.*member(LoggerMember());
        if (logger) logger(req, res);
    };
    return h;
}

}  // namespace pbgi::server
