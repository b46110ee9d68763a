#include "asio_server.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <unordered_map>

#include "http_pool.h"

namespace httplib::detail {
// Exported by Debian's libcpp-httplib (0.11.4) though not declared in its header.
const char* status_message(int status);
}  // namespace httplib::detail

namespace pbgi::server {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using std::chrono::milliseconds;

bool iequals(const std::string& a, const char* b) {
    size_t n = std::strlen(b);
    if (a.size() != n) return false;
    for (size_t i = 0; i < n; ++i)
        if (std::tolower(static_cast<unsigned char>(a[i])) !=
            std::tolower(static_cast<unsigned char>(b[i])))
            return false;
    return true;
}

std::string hex(size_t n) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%zx", n);
    return buf;
}

class Conn;

}  // namespace

struct AsioServer::Impl {
    Impl(TransportOptions o, HttpHandlers h) : opt(std::move(o)), handlers(std::move(h)) {}

    TransportOptions opt;
    HttpHandlers handlers;
    asio::io_context ioc{1};
    tcp::acceptor acceptor{ioc};
    asio::steady_timer accept_pause{ioc}, stop_grace{ioc}, grow{ioc};
    std::unique_ptr<ElasticTaskQueue> pool;     ///< handlers: grows while requests wait
    std::unique_ptr<ElasticTaskQueue> streams;  ///< content providers: a fixed few threads
    // The loop thread's alone: connections open, in all and per client address.
    std::unordered_map<std::string, int> per_client;
    std::map<Conn*, std::weak_ptr<Conn>> conns;
    bool stopping = false;
    mutable std::mutex counters_mutex;
    Counters counters;

    void accept();
    void grow_tick();
    void on_accept(tcp::socket sock);
    void refuse(tcp::socket& sock, int status, const char* code, const std::string& message);
    void release(Conn* c, const std::string& ip);
    void close_all();
    void count(uint64_t Counters::*field) {
        std::lock_guard<std::mutex> lock(counters_mutex);
        ++(counters.*field);
    }
    /// A request head read; `reused`: not the connection's first.
    void count_request(bool reused) {
        std::lock_guard<std::mutex> lock(counters_mutex);
        ++counters.requests;
        if (reused) ++counters.keep_alive_requests;
    }
};

namespace {

// One connection, driven by the loop thread; only handler and provider calls run on the pool,
// and their results come back through asio::post.
class Conn : public std::enable_shared_from_this<Conn> {
  public:
    Conn(AsioServer::Impl& s, tcp::socket sock, std::string ip, int port)
        : s_(s),
          sock_(std::move(sock)),
          deadline_(s.ioc),
          tick_(s.ioc),
          ip_(std::move(ip)),
          port_(port),
          alive_(std::make_shared<std::atomic<bool>>(true)) {}

    void start() { read_head(true); }

    /// Closes at once (loop thread); idempotent.
    void close() {
        if (closed_) return;
        log_once();  // an answer cut short is logged too
        closed_ = true;
        alive_->store(false);
        ++gen_;
        deadline_.cancel();
        tick_.cancel();
        beast::error_code ec;
        sock_.close(ec);
        s_.release(this, ip_);
    }

    /// Stop: a connection between requests or streaming closes now; one being handled answers
    /// first (with Connection: close).
    void on_stop() {
        if (phase_ == Phase::Idle || phase_ == Phase::Head || phase_ == Phase::Stream) close();
    }

  private:
    enum class Phase { Head, Idle, Body, Handler, Write, Stream, Closing };

    // The deadline of the phase now running; a newer arm() or close() voids an older one.
    void arm(milliseconds d) {
        const unsigned g = ++gen_;
        deadline_.expires_after(d);
        deadline_.async_wait([self = shared_from_this(), g](beast::error_code ec) {
            if (ec || g != self->gen_ || self->closed_) return;
            self->on_deadline();
        });
    }
    void disarm() {
        ++gen_;
        deadline_.cancel();
    }

    void on_deadline() {
        switch (phase_) {
            case Phase::Head:
                // Not a byte of a request yet: an idle connection, closed quietly.
                if (buf_.size() == 0 && !parser_->got_some()) {
                    s_.count(&AsioServer::Counters::idle_closed);
                    return close();
                }
                s_.count(&AsioServer::Counters::head_timeouts);
                return abort_read(408, "the request head took longer than " +
                                           std::to_string(s_.opt.head_timeout.count()) + " ms");
            case Phase::Body:
                s_.count(&AsioServer::Counters::body_timeouts);
                return abort_read(408, "the body arrived slower than " +
                                           std::to_string(int64_t(s_.opt.min_body_rate)) +
                                           " bytes/s");
            case Phase::Idle:  // kept alive, no next request within --keep-alive
                s_.count(&AsioServer::Counters::idle_closed);
                return close();
            default:
                return close();  // a stalled write, a lingering close
        }
    }

    // A read in progress ran out of time: cancel it and answer 408 (then close).
    void abort_read(int status, const std::string& message) {
        read_aborted_ = true;
        beast::error_code ec;
        sock_.cancel(ec);
        answer_now(status, "request_timeout", message, "request");
    }

    void read_head(bool fresh) {
        if (closed_) return;
        parser_.emplace();
        parser_->header_limit(uint32_t(s_.opt.max_head_bytes));
        parser_->body_limit(std::numeric_limits<uint64_t>::max());  // the precheck caps bodies
        read_aborted_ = false;
        req_.reset();
        res_.reset();
        if (!fresh && buf_.size() == 0) {
            // Between requests: wait for the next one's first byte, then time its head.
            phase_ = Phase::Idle;
            arm(s_.opt.keep_alive);
            sock_.async_wait(tcp::socket::wait_read,
                             [self = shared_from_this()](beast::error_code ec) {
                                 if (self->closed_ || ec) return self->close();
                                 self->read_head(true);
                             });
            return;
        }
        phase_ = Phase::Head;
        arm(s_.opt.head_timeout);
        http::async_read_header(
            sock_, buf_, *parser_,
            [self = shared_from_this()](beast::error_code ec, size_t) { self->on_head(ec); });
    }

    void on_head(beast::error_code ec) {
        if (closed_ || read_aborted_) return;
        disarm();
        if (ec) {
            if (ec == http::error::header_limit)
                return answer_now(
                    431, "headers_too_large",
                    "request head over " + std::to_string(s_.opt.max_head_bytes) + " bytes",
                    "request");
            if (ec == http::error::bad_content_length)
                return answer_now(400, "invalid_request", "bad or repeated Content-Length",
                                  "Content-Length");
            if (ec == http::error::bad_transfer_encoding)
                return answer_now(411, "length_required",
                                  "chunked bodies are not accepted; send Content-Length",
                                  "Transfer-Encoding");
            if (ec.category() == http::make_error_code(http::error::end_of_stream).category() &&
                ec != http::error::end_of_stream && ec != http::error::partial_message)
                return answer_now(400, "invalid_request", "malformed request: " + ec.message(),
                                  "request");
            return close();  // the client went away
        }
        ++requests_;
        s_.count_request(requests_ > 1);
        started_ = std::chrono::steady_clock::now();
        const auto& m = parser_->get();
        req_ = std::make_shared<httplib::Request>();
        httplib::Request& req = *req_;
        req.method = std::string(m.method_string());
        req.version = m.version() == 10 ? "HTTP/1.0" : "HTTP/1.1";
        req.target = std::string(m.target());
        const size_t q = req.target.find('?');
        req.path = httplib::detail::decode_url(req.target.substr(0, q), false);
        if (q != std::string::npos)
            httplib::detail::parse_query_text(req.target.substr(q + 1), req.params);
        for (const auto& f : m)
            req.headers.emplace(std::string(f.name_string()), std::string(f.value()));
        req.remote_addr = ip_;
        req.remote_port = port_;
        beast::error_code lec;
        const tcp::endpoint local = sock_.local_endpoint(lec);
        if (!lec) {
            req.local_addr = local.address().to_string();
            req.local_port = local.port();
        }
        keep_alive_ = m.keep_alive() && requests_ < s_.opt.max_requests_per_connection;
        head_only_ = req.method == "HEAD";
        res_ = std::make_shared<httplib::Response>();
        if (req.has_header("Range") &&
            !httplib::detail::parse_range_header(req.get_header_value("Range"), req.ranges))
            return answer_now(416, "range_not_satisfiable", "malformed Range", "Range");

        const uint64_t length = parser_->content_length().value_or(0);
        if (s_.handlers.precheck(req, *res_) || s_.handlers.on_loop(req, *res_)) {
            if (length > 0 && !parser_->is_done()) keep_alive_ = false;  // the body stays unread
            return write_response();
        }
        if (length == 0 || parser_->is_done()) return dispatch();
        read_body(length);
    }

    void read_body(uint64_t length) {
        parser_->body_limit(length);
        phase_ = Phase::Body;
        arm(s_.opt.body_timeout +
            milliseconds(int64_t(1000.0 * double(length) / std::max(1.0, s_.opt.min_body_rate))));
        auto read = [self = shared_from_this()] {
            http::async_read(self->sock_, self->buf_, *self->parser_,
                             [self](beast::error_code ec, size_t) {
                                 if (self->closed_ || self->read_aborted_) return;
                                 if (ec) return self->close();
                                 self->disarm();
                                 self->req_->body = std::move(self->parser_->get().body());
                                 self->dispatch();
                             });
        };
        if (iequals(req_->get_header_value("Expect"), "100-continue"))
            return write(std::string("HTTP/1.1 100 Continue\r\n\r\n"), read, false);
        read();
    }

    // The complete request goes to a handler thread; its answer comes back to the loop.
    void dispatch() {
        phase_ = Phase::Handler;
        s_.pool->enqueue([self = shared_from_this()] {
            try {
                self->s_.handlers.handle(*self->req_, *self->res_);
            } catch (const std::exception& e) {
                spdlog::error("HTTP handler threw: {}", e.what());
                self->s_.handlers.error(*self->res_, 500, "internal", "internal error", "server");
            }
            asio::post(self->s_.ioc, [self] { self->write_response(); });
        });
    }

    // An error the transport decided; the connection closes after it.
    void answer_now(int status, const std::string& code, const std::string& message,
                    const std::string& where) {
        if (!req_) {
            started_ = std::chrono::steady_clock::now();
            req_ = std::make_shared<httplib::Request>();
            req_->remote_addr = ip_;
            req_->remote_port = port_;
        }
        res_ = std::make_shared<httplib::Response>();
        s_.handlers.error(*res_, status, code, message, where);
        keep_alive_ = false;
        write_response();
    }

    void write_response() {
        if (closed_) return;
        httplib::Response& res = *res_;
        if (res.status == -1) res.status = 200;
        responding_ = true;
        if (iequals(res.get_header_value("Connection"), "close") || s_.stopping)
            keep_alive_ = false;
        const char* reason = httplib::detail::status_message(res.status);
        std::string head = "HTTP/1.1 " + std::to_string(res.status) + " " + reason + "\r\n";
        for (const auto& [k, v] : res.headers)
            if (!iequals(k, "Content-Length") && !iequals(k, "Connection") &&
                !iequals(k, "Transfer-Encoding"))
                head += k + ": " + v + "\r\n";
        const bool bodiless = res.status == 204 || res.status == 304 || res.status < 200;
        body_ = Body::Whole;
        if (res.content_provider_ && !bodiless) {
            if (res.is_chunked_content_provider_) {
                // Event streams end with the connection (one client, one stream).
                body_ = Body::Chunked;
                keep_alive_ = false;
                head += "Transfer-Encoding: chunked\r\n";
            } else if (res.content_length_ > 0) {
                body_ = Body::Sized;
                offset_ = 0;
                end_ = res.content_length_;
                if (res.status == 206 && req_->ranges.size() == 1) {
                    offset_ = uint64_t(req_->ranges[0].first);
                    end_ = uint64_t(req_->ranges[0].second) + 1;
                    head += "Content-Range: bytes " + std::to_string(offset_) + "-" +
                            std::to_string(end_ - 1) + "/" + std::to_string(res.content_length_) +
                            "\r\n";
                }
                head += "Content-Length: " + std::to_string(end_ - offset_) + "\r\n";
            } else {
                body_ = Body::UntilClose;
                keep_alive_ = false;
            }
        } else if (!bodiless) {
            head += "Content-Length: " + std::to_string(res.body.size()) + "\r\n";
        }
        if (!keep_alive_) head += "Connection: close\r\n";
        head += "\r\n";
        if (head_only_ || bodiless) body_ = Body::Whole;
        if (body_ == Body::Whole) {
            if (!head_only_ && !bodiless) head += res.body;
            return write(std::move(head), [this] { finish(); });
        }
        phase_ = body_ == Body::Chunked ? Phase::Stream : Phase::Write;
        write(std::move(head), [this] {
            if (body_ == Body::Chunked) watch_close();
            pull();
        });
    }

    // One async write at a time; `next` runs on the loop once it is out.
    void write(std::string data, std::function<void()> next, bool timed = true) {
        auto buf = std::make_shared<std::string>(std::move(data));
        if (timed) arm(s_.opt.write_timeout);
        asio::async_write(sock_, asio::buffer(*buf),
                          [self = shared_from_this(), buf, next = std::move(next), timed](
                              beast::error_code ec, size_t) {
                              if (self->closed_) return;
                              if (timed) self->disarm();
                              if (ec) return self->close();
                              next();
                          });
    }

    // The next piece of a provided body, produced on a handler thread.
    void pull() {
        if (closed_) return;
        s_.streams->enqueue([self = shared_from_this()] {
            std::string out;
            bool done = false, ok = false;
            auto alive = self->alive_;
            httplib::DataSink sink;
            sink.write = [&out, alive](const char* d, size_t n) {
                if (!alive->load()) return false;
                out.append(d, n);
                return true;
            };
            sink.is_writable = [alive] { return alive->load(); };
            sink.done = [&done] { done = true; };
            EventPull pace;
            current_event_pull() = &pace;
            try {
                if (alive->load())
                    ok = self->res_->content_provider_(size_t(self->offset_),
                                                       size_t(self->end_ - self->offset_), sink);
            } catch (const std::exception& e) {
                spdlog::error("content provider threw: {}", e.what());
            }
            current_event_pull() = nullptr;
            asio::post(self->s_.ioc, [self, ok, done, out = std::move(out), wait = pace.wait] {
                self->on_piece(ok, done, out, wait);
            });
        });
    }

    void on_piece(bool ok, bool done, const std::string& data, milliseconds wait) {
        if (closed_) return;
        if (!ok) return close();  // the provider gave up: the client is gone, or we stop
        if (body_ == Body::Sized) {
            const size_t n = size_t(std::min<uint64_t>(data.size(), end_ - offset_));
            offset_ += n;
            if (n == 0) return schedule_pull(milliseconds(10));
            return write(data.substr(0, n), [this] { offset_ >= end_ ? finish() : pull(); });
        }
        if (body_ == Body::UntilClose) {
            return write(data, [this, done] { done ? graceful_close() : pull(); });
        }
        std::string framed;
        if (!data.empty()) framed = hex(data.size()) + "\r\n" + data + "\r\n";
        if (done) framed += "0\r\n\r\n";
        if (framed.empty()) return schedule_pull(wait);
        write(std::move(framed), [this, done, wait] { done ? finish() : schedule_pull(wait); });
    }

    void schedule_pull(milliseconds wait) {
        if (wait.count() <= 0) return pull();
        tick_.expires_after(wait);
        tick_.async_wait([self = shared_from_this()](beast::error_code ec) {
            if (!ec && !self->closed_) self->pull();
        });
    }

    // While a stream is sent the client sends nothing: a read that ends is the client gone.
    void watch_close() {
        watching_ = true;
        sock_.async_read_some(asio::buffer(scratch_),
                              [self = shared_from_this()](beast::error_code ec, size_t) {
                                  if (self->closed_) return;
                                  if (ec) return self->close();
                                  self->watch_close();
                              });
    }

    void log_once() {
        if (!responding_ || !req_ || !res_) return;
        responding_ = false;
        const std::chrono::duration<double> took = std::chrono::steady_clock::now() - started_;
        s_.handlers.log(*req_, *res_, took.count());
    }

    // The answer is out: the next request, or a close.
    void finish() {
        log_once();
        res_.reset();
        if (!keep_alive_) return graceful_close();
        read_head(false);
    }

    // Sends FIN and reads what the client still sends for a moment, so that an answer sent
    // before its unread body (413, 408) reaches it instead of being lost to a reset.
    void graceful_close() {
        phase_ = Phase::Closing;
        beast::error_code ec;
        sock_.shutdown(tcp::socket::shutdown_send, ec);
        arm(milliseconds(2000));
        if (!watching_) drain();  // a stream's watch_close() reads already
    }
    void drain() {
        sock_.async_read_some(asio::buffer(scratch_),
                              [self = shared_from_this()](beast::error_code ec, size_t) {
                                  if (self->closed_) return;
                                  if (ec) return self->close();
                                  self->drain();
                              });
    }

    enum class Body { Whole, Sized, Chunked, UntilClose };

    AsioServer::Impl& s_;
    tcp::socket sock_;
    asio::steady_timer deadline_, tick_;
    beast::flat_buffer buf_;
    std::optional<http::request_parser<http::string_body>> parser_;
    const std::string ip_;
    const int port_;
    Phase phase_ = Phase::Head;
    Body body_ = Body::Whole;
    unsigned gen_ = 0;
    bool closed_ = false, keep_alive_ = true, head_only_ = false, read_aborted_ = false,
         watching_ = false, responding_ = false;
    std::chrono::steady_clock::time_point started_;  ///< the request's head read
    int requests_ = 0;
    std::shared_ptr<httplib::Request> req_;
    std::shared_ptr<httplib::Response> res_;
    std::shared_ptr<std::atomic<bool>> alive_;  ///< false once closed (read by providers)
    uint64_t offset_ = 0, end_ = 0;             ///< a sized body: next byte, one past the last
    std::array<char, 1024> scratch_{};
};

}  // namespace

void AsioServer::Impl::accept() {
    acceptor.async_accept([this](beast::error_code ec, tcp::socket sock) {
        if (stopping) return;
        if (ec == asio::error::no_descriptors || ec.value() == ENFILE || ec.value() == ENOBUFS ||
            ec.value() == ENOMEM) {
            // Out of files: wait for some to close rather than spin on the listen queue.
            spdlog::warn("accept: {}; pausing 100 ms", ec.message());
            accept_pause.expires_after(milliseconds(100));
            accept_pause.async_wait([this](beast::error_code) { accept(); });
            return;
        }
        if (!ec) on_accept(std::move(sock));
        accept();
    });
}

// Every 25 ms: the handler pool adds a thread if its queue has stalled (all threads blocked).
void AsioServer::Impl::grow_tick() {
    grow.expires_after(milliseconds(25));
    grow.async_wait([this](beast::error_code ec) {
        if (ec || stopping) return;
        pool->grow_if_stalled();
        grow_tick();
    });
}

void AsioServer::Impl::on_accept(tcp::socket sock) {
    beast::error_code ec;
    const tcp::endpoint peer = sock.remote_endpoint(ec);
    if (ec) return;
    std::string ip = peer.address().to_string();
    {
        std::unique_lock<std::mutex> lock(counters_mutex);
        if (counters.open >= opt.max_connections) {
            ++counters.refused_total;
            lock.unlock();
            return refuse(
                sock, 503, "too_many_connections",
                std::to_string(opt.max_connections) + " connections are open (--max-connections)");
        }
        auto it = per_client.find(ip);
        if (it != per_client.end() && it->second >= opt.max_connections_per_client) {
            ++counters.refused_per_client;
            lock.unlock();
            return refuse(sock, 429, "too_many_connections",
                          "this client has " + std::to_string(opt.max_connections_per_client) +
                              " connections open (--max-connections-per-client)");
        }
        ++per_client[ip];
        ++counters.accepted;
        counters.peak_open = std::max(counters.peak_open, ++counters.open);
    }
    sock.set_option(tcp::no_delay(true), ec);
    auto c = std::make_shared<Conn>(*this, std::move(sock), ip, int(peer.port()));
    conns.emplace(c.get(), c);
    c->start();
}

// Over a cap: a canned answer written without waiting (the socket buffer takes it), then FIN.
void AsioServer::Impl::refuse(tcp::socket& sock, int status, const char* code,
                              const std::string& message) {
    httplib::Response res;
    handlers.error(res, status, code, message, "connection");
    std::string out = "HTTP/1.1 " + std::to_string(status) + " " +
                      httplib::detail::status_message(status) + "\r\n";
    for (const auto& [k, v] : res.headers)
        if (!iequals(k, "Content-Length") && !iequals(k, "Connection"))
            out += k + ": " + v + "\r\n";
    out += "Content-Length: " + std::to_string(res.body.size()) + "\r\nConnection: close\r\n\r\n" +
           res.body;
    (void)::send(sock.native_handle(), out.data(), out.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    beast::error_code ec;
    sock.shutdown(tcp::socket::shutdown_both, ec);
    sock.close(ec);
}

void AsioServer::Impl::release(Conn* c, const std::string& ip) {
    conns.erase(c);
    {
        std::lock_guard<std::mutex> lock(counters_mutex);
        --counters.open;
        auto it = per_client.find(ip);
        if (it != per_client.end() && --it->second <= 0) per_client.erase(it);
    }
    if (stopping && conns.empty()) ioc.stop();
}

void AsioServer::Impl::close_all() {
    std::vector<std::shared_ptr<Conn>> all;
    for (auto& [p, w] : conns)
        if (auto c = w.lock()) all.push_back(std::move(c));
    for (auto& c : all) c->close();
}

AsioServer::AsioServer(TransportOptions options, HttpHandlers handlers)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(handlers))) {}

AsioServer::~AsioServer() = default;

int AsioServer::bind() {
    Impl& s = *impl_;
    try {
        tcp::resolver resolver(s.ioc);
        const auto results =
            resolver.resolve(s.opt.host, std::to_string(s.opt.port), tcp::resolver::passive);
        if (results.empty()) return -1;
        const tcp::endpoint ep = *results.begin();
        s.acceptor.open(ep.protocol());
        // SO_REUSEADDR lets a restart bind over TIME_WAIT sockets; no SO_REUSEPORT, so a second
        // daemon cannot share the port.
        s.acceptor.set_option(tcp::acceptor::reuse_address(true));
        s.acceptor.bind(ep);
        s.acceptor.listen(1024);
        return int(s.acceptor.local_endpoint().port());
    } catch (const std::exception& e) {
        spdlog::error("cannot listen on {}:{}: {}", s.opt.host, s.opt.port, e.what());
        return -1;
    }
}

bool AsioServer::serve() {
    Impl& s = *impl_;
    if (!s.acceptor.is_open()) return false;
    // Handlers that block (POST /v1/render waits for its job) get more threads, but only once
    // a task has waited 50 ms: a burst of quick requests is served by the threads there are.
    s.pool = std::make_unique<ElasticTaskQueue>(s.opt.min_threads, s.opt.max_threads,
                                                std::chrono::seconds(30), milliseconds(50));
    s.streams = std::make_unique<ElasticTaskQueue>(s.opt.stream_threads, s.opt.stream_threads);
    auto work = asio::make_work_guard(s.ioc);
    s.accept();
    s.grow_tick();
    s.ioc.run();
    // Handlers still running answer into closed connections; then what they posted runs out.
    s.pool->shutdown();
    s.streams->shutdown();
    s.close_all();
    s.ioc.restart();
    s.ioc.poll();
    return true;
}

void AsioServer::stop() {
    Impl& s = *impl_;
    asio::post(s.ioc, [&s] {
        if (s.stopping) return;
        s.stopping = true;
        beast::error_code ec;
        s.acceptor.close(ec);
        s.accept_pause.cancel();
        s.grow.cancel();
        std::vector<std::shared_ptr<Conn>> all;
        for (auto& [p, w] : s.conns)
            if (auto c = w.lock()) all.push_back(std::move(c));
        for (auto& c : all) c->on_stop();
        if (s.conns.empty()) return s.ioc.stop();
        s.stop_grace.expires_after(milliseconds(5000));
        s.stop_grace.async_wait([&s](beast::error_code) { s.ioc.stop(); });
    });
}

AsioServer::Counters AsioServer::counters() const {
    Counters c;
    {
        std::lock_guard<std::mutex> lock(impl_->counters_mutex);
        c = impl_->counters;
    }
    if (impl_->pool) {  // set in serve() before the loop runs, so before any handler asks
        c.handler_threads = impl_->pool->threads();
        c.handler_threads_peak = impl_->pool->peak();
        c.handler_queue = impl_->pool->queued();
    }
    return c;
}

uint64_t raise_open_file_limit() {
    struct rlimit rl {};
    if (::getrlimit(RLIMIT_NOFILE, &rl) != 0) return 0;
    if (rl.rlim_cur < rl.rlim_max) {
        rl.rlim_cur = rl.rlim_max;
        ::setrlimit(RLIMIT_NOFILE, &rl);
        ::getrlimit(RLIMIT_NOFILE, &rl);
    }
    return uint64_t(rl.rlim_cur);
}

}  // namespace pbgi::server
