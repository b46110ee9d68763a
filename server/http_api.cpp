#include "http_api.h"

#include <fcntl.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "api_error.h"
#include "auth.h"
#include "cloud_file.h"
#include "dashboard_routes.h"
#include "host_check.h"
#include "http_pool.h"
#include "job_budget.h"
#include "job_request.h"
#include "openapi_asset.h"
#include "transport/asio_server.h"
#include "transport/httplib_routes.h"
#include "settings_json.h"
#include "strict_json.h"
#include "util/timer.h"

#ifndef PBGI_VERSION
#define PBGI_VERSION "0.0.0"
#endif

namespace pbgi::server {
namespace {

using httplib::Request;
using httplib::Response;
using HandlerResponse = httplib::Server::HandlerResponse;

const char* kJson = "application/json";
constexpr size_t kScene = 64;  // scene id: SHA-256 hex
constexpr size_t kJob = 32;    // job id: 128 random bits as hex

void send_json(Response& res, int status, const Json& body) {
    res.status = status;
    res.set_content(dump_json(body) + "\n", kJson);
}

void send_error(Response& res, const ApiError& e) {
    res.status = e.status;
    res.headers.erase("Content-Type");
    // Every body names a `where`: the field at fault, else the request or the server as a whole.
    const std::string where = !e.where.empty() ? e.where : e.status >= 500 ? "server" : "request";
    res.set_content(dump_json(error_json(e.code, e.message, where)) + "\n", kJson);
    if (e.retry_after_s > 0) res.set_header("Retry-After", std::to_string(e.retry_after_s));
    if (e.status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"pbgid\"");
    // The unread body must not be parsed as the next request.
    if (e.status == 411 || e.status == 413 || e.status == 408 || e.status == 431)
        res.set_header("Connection", "close");
}

// Runs a handler; every exception becomes the API's JSON error.
template <typename F>
void guarded(Response& res, F&& f) {
    try {
        f();
    } catch (...) {
        send_error(res, to_api_error(std::current_exception()));
    }
}

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// The media type without parameters, lowercased.
std::string media_type(const Request& req) {
    std::string t = req.get_header_value("Content-Type");
    t = t.substr(0, t.find(';'));
    while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.pop_back();
    size_t b = 0;
    while (b < t.size() && std::isspace(static_cast<unsigned char>(t[b]))) ++b;
    return lower(t.substr(b));
}

std::string scene_format(const Request& req) {
    const std::string t = media_type(req);
    if (t == "model/gltf-binary") return "glb";
    if (t == "model/gltf+json") return "gltf";
    throw ApiError(415, "unsupported_media_type", "scenes are model/gltf-binary or model/gltf+json",
                   "Content-Type");
}

std::string path_id(const Request& req, size_t len, const char* what) {
    const std::string id = req.matches[1];
    if (!is_hex_id(id, len))
        throw ApiError(
            400, "invalid_id",
            std::string(what) + " ids are " + std::to_string(len) + " lowercase hex digits", "id");
    return id;
}

// Every route and its methods, for 405 with Allow (the library answers 404 for a path it serves
// with another method). HEAD is served wherever GET is.
struct RouteMethods {
    std::regex path;
    const char* allow;
};
const std::vector<RouteMethods>& route_table() {
    static const std::vector<RouteMethods> table = [] {
        const std::pair<const char*, const char*> rows[] = {
            {"/livez", "GET, HEAD"},
            {"/readyz", "GET, HEAD"},
            {"/metrics", "GET, HEAD"},
            {"/v1/version", "GET, HEAD"},
            {"/v1/openapi\\.yaml", "GET, HEAD"},
            {"/v1/scenes", "GET, HEAD, POST"},
            {"/v1/scenes/[^/]+", "GET, HEAD, DELETE"},
            {"/v1/jobs", "GET, HEAD, POST"},
            {"/v1/jobs/[^/]+", "GET, HEAD, PATCH"},
            {"/v1/jobs/[^/]+/cancel", "POST"},
            {"/v1/jobs/[^/]+/events", "GET, HEAD"},
            {"/v1/jobs/[^/]+/aovs", "GET, HEAD"},
            {"/v1/jobs/[^/]+/output\\.[a-z]+", "GET, HEAD"},
            {"/v1/render", "POST"},
            {"/v1/cache", "GET, HEAD, DELETE"},
            {"/v1/events", "GET, HEAD"},
            {"/v1/settings", "GET, HEAD"},
            {"/v1/compare", "GET, HEAD"},
            {"/v1/compare/difference\\.png", "GET, HEAD"},
            {"/", "GET, HEAD"},
            {"/dashboard/[a-z0-9_]+\\.(html|css|js|svg)", "GET, HEAD"},
            {"/dashboard/session", "GET, HEAD"},
        };
        std::vector<RouteMethods> t;
        for (const auto& [path, allow] : rows) t.push_back({std::regex(path), allow});
        return t;
    }();
    return table;
}

// The methods a path is served with, or "" when no route has it.
std::string allowed_methods(const std::string& path) {
    for (const RouteMethods& r : route_table())
        if (std::regex_match(path, r.path)) return r.allow;
    return "";
}

// True when an If-None-Match list names `etag` (weak or strong) or is `*`.
bool etag_matches(const std::string& if_none_match, const std::string& etag) {
    std::stringstream list(if_none_match);
    std::string tag;
    while (std::getline(list, tag, ',')) {
        const size_t b = tag.find_first_not_of(" \t");
        if (b == std::string::npos) continue;
        tag = tag.substr(b, tag.find_last_not_of(" \t") - b + 1);
        if (tag.rfind("W/", 0) == 0) tag = tag.substr(2);
        if (tag == "*" || tag == etag) return true;
    }
    return false;
}

// Sets the ETag; true (and a bodiless 304) when the client's If-None-Match already names it.
bool not_modified(const Request& req, Response& res, const std::string& etag) {
    res.set_header("ETag", etag);
    if (!req.has_header("If-None-Match") ||
        !etag_matches(req.get_header_value("If-None-Match"), etag))
        return false;
    const_cast<Request&>(req).ranges.clear();
    res.status = 304;
    return true;
}

enum class BodyKind { None, Upload, Json };

// Which body a route takes, decided from the method and path alone (before routing).
BodyKind body_kind(const Request& req) {
    const std::string& p = req.path;
    if (req.method == "POST" && (p == "/v1/scenes" || p == "/v1/render")) return BodyKind::Upload;
    if (req.method == "POST" && p == "/v1/jobs") return BodyKind::Json;
    if (req.method == "PATCH" && p.rfind("/v1/jobs/", 0) == 0) return BodyKind::Json;
    return BodyKind::None;
}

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

// Takes the parsed Range out of the request, so that the library cuts no error body to it;
// send_file puts a checked one back.
httplib::Ranges take_ranges(const Request& req) {
    httplib::Ranges ranges;
    std::swap(ranges, const_cast<Request&>(req).ranges);
    return ranges;
}

// Streams a finished output file without loading it into memory, after checking it against the
// size and SHA-256 its job recorded (`result.outputs.<format>`; rows from before the digest are
// served unchecked).
// `ranges` are the request's, taken out of it by take_ranges.
void send_file(const Request& req, Response& res, const httplib::Ranges& ranges,
               const std::string& path, const std::string& content_type,
               const std::string& filename, const Json& recorded) {
    // The recorded SHA-256 is the ETag: a client holding that copy needs no bytes (nor the hash
    // check below, its copy matching the record).
    if (recorded.is_object() && recorded.contains("sha256") &&
        not_modified(req, res, "\"" + recorded.value("sha256", "") + "\""))
        return;
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    struct stat st {};
    if (fd < 0 || ::fstat(fd, &st) != 0) {
        if (fd >= 0) ::close(fd);
        throw ApiError(404, "not_found", "output file is missing", "output");
    }
    auto holder = std::shared_ptr<int>(new int(fd), [](int* p) {
        ::close(*p);
        delete p;
    });
    if (recorded.is_object() && recorded.contains("sha256")) {
        // Hashing reads the file once more (about 1 GB/s); the page cache then serves the send.
        bool same = recorded.value("bytes", int64_t(-1)) == int64_t(st.st_size);
        if (same) {
            Sha256 sha;
            std::vector<char> buf(1 << 20);
            off_t at = 0;
            for (;;) {
                const ssize_t r = ::pread(fd, buf.data(), buf.size(), at);
                if (r < 0 && errno == EINTR) continue;
                if (r <= 0) break;
                sha.update(buf.data(), size_t(r));
                at += r;
            }
            same = at == st.st_size && sha.hex() == recorded.value("sha256", "");
        }
        if (!same) {
            spdlog::error("output {} does not match the size and SHA-256 its job recorded", path);
            throw ApiError(500, "output_corrupt",
                           "the stored " + filename +
                               " no longer matches the checksum recorded when it was rendered; "
                               "submit the job again",
                           "output");
        }
    }
    // One byte range (RFC 9110 14): 206 with Content-Range (the library writes it from
    // req.ranges, normalised here), 416 when it starts past the end. Several ranges get the
    // whole file (allowed by the RFC), as does a range that ends before it starts.
    const int64_t size = int64_t(st.st_size);
    res.status = 200;
    if (ranges.size() == 1) {
        int64_t first = ranges[0].first, last = ranges[0].second;
        if (first < 0) {  // suffix: the last `last` bytes
            first = last > 0 ? std::max<int64_t>(0, size - last) : size;
            last = size - 1;
        } else if (last < 0 || last >= size) {
            last = size - 1;
        }
        if (first >= size) {
            res.set_header("Content-Range", "bytes */" + std::to_string(size));
            throw ApiError(416, "range_not_satisfiable",
                           "the range starts past the output's " + std::to_string(size) + " bytes",
                           "Range");
        }
        if (first <= last) {
            const_cast<Request&>(req).ranges = {{ssize_t(first), ssize_t(last)}};
            res.status = 206;
        }
    }
    res.set_header("Accept-Ranges", "bytes");
    res.set_header("Content-Disposition", "attachment; filename=\"" + filename + "\"");
    res.set_content_provider(size_t(st.st_size), content_type,
                             [holder](size_t offset, size_t length, httplib::DataSink& sink) {
                                 char buf[65536];
                                 size_t n = std::min(length, sizeof buf);
                                 ssize_t r = ::pread(*holder, buf, n, off_t(offset));
                                 if (r <= 0) return false;
                                 return sink.write(buf, size_t(r));
                             });
}

// What a job recorded about one of its outputs (bytes, sha256), or null.
Json recorded_output(const JobRow& row, const std::string& format) {
    const Json outputs = row.result.value("outputs", Json::object());
    return outputs.is_object() && outputs.contains(format) ? outputs[format] : Json();
}

// New work is refused while the data folder is nearly full, rather than failing half-written.
void check_free_disk(const Config& config, uint64_t incoming) {
    struct statvfs st {};
    if (::statvfs(config.data_dir.c_str(), &st) != 0) return;
    const uint64_t free_bytes = uint64_t(st.f_bavail) * uint64_t(st.f_frsize);
    if (free_bytes < config.min_free_disk + incoming)
        throw ApiError(503, "insufficient_storage",
                       "the data folder has " + std::to_string(free_bytes >> 20) +
                           " MiB free, below --min-free-disk",
                       "", 60);
}

const char* content_type_for(const std::string& format) {
    return format == "png" ? "image/png" : "image/x-exr";
}

}  // namespace

HttpApi::HttpApi(const Config& config, Database& db, SceneStore& scenes, CloudCache& cache,
                 Scheduler& scheduler, Metrics& metrics)
    : config_(config),
      db_(db),
      scenes_(scenes),
      cache_(cache),
      scheduler_(scheduler),
      metrics_(metrics),
      server_(std::make_unique<httplib::Server>()),
      streams_(config.max_event_streams, config.max_streams_per_client),
      started_ms_(now_ms()) {
    routes();
}

HttpApi::~HttpApi() = default;

bool HttpApi::host_allowed(const std::string& host_header) const {
    return pbgi::server::host_allowed(HostPolicy{config_.host, port_, config_.allow_hosts},
                                      host_header);
}

void HttpApi::routes() {
    httplib::Server& svr = *server_;
    const int pool = std::max(4, config_.http_threads);
    // Debian's compiled cpp-httplib ignores CPPHTTPLIB_THREAD_POOL_COUNT: size the pool here. A
    // connection holds its thread until it closes (slow headers included), so the pool grows
    // with the connections instead of queueing /livez behind them (http_pool.h).
    const size_t max_pool = size_t(std::max(256, 16 * pool));
    svr.new_task_queue = [pool, max_pool] { return new ElasticTaskQueue(size_t(pool), max_pool); };
    svr.set_payload_max_length(size_t(std::max(config_.max_upload_bytes, config_.max_json_bytes)));
    svr.set_tcp_nodelay(true);  // small JSON answers must not wait for the client's delayed ACK
    // Each recv() may wait this long (0.11.4 has no whole-request deadline); an idle keep-alive
    // connection is closed after 2 s, and a busy one after 100 requests, freeing its thread.
    svr.set_read_timeout(5);
    svr.set_write_timeout(30);
    svr.set_keep_alive_timeout(2);
    svr.set_keep_alive_max_count(100);

    // Everything here runs before the body is read (and again before the 100 Continue).
    auto precheck = [this](const Request& req, Response& res) -> HandlerResponse {
        auto fail = [&](ApiError e) {
            send_error(res, e);
            // The body is never read: it must not be parsed as the next request.
            if (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0" &&
                !res.has_header("Connection"))
                res.set_header("Connection", "close");
            return HandlerResponse::Handled;
        };
        if (int(req.path.size()) > config_.max_path_bytes ||
            int(req.target.size()) > config_.max_target_bytes)
            return fail(ApiError(414, "uri_too_long",
                                 "path over " + std::to_string(config_.max_path_bytes) + " bytes",
                                 "path"));
        for (char c : req.path)
            if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
                return fail(ApiError(400, "invalid_path", "control character in the path", "path"));
        if (req.path.find("/..") != std::string::npos || req.path.find("\\") != std::string::npos)
            return fail(ApiError(400, "invalid_path", "path traversal in the path", "path"));
        if (int(req.headers.size()) > config_.max_headers)
            return fail(ApiError(431, "headers_too_large",
                                 "more than " + std::to_string(config_.max_headers) + " headers"));
        if (!host_allowed(req.get_header_value("Host")))
            return fail(ApiError(400, "invalid_host", "Host is not this server's address", "Host"));
        // Only outputs honour Range (send_file); the library would otherwise cut any answer,
        // JSON and errors included, to the range and still call it 200.
        static const std::regex ranged(R"(/v1/jobs/[^/]+/output\.(exr|png)|/v1/render)");
        if (!req.ranges.empty() && !std::regex_match(req.path, ranged))
            const_cast<Request&>(req).ranges.clear();
        if (is_token_free_dashboard_request(req)) return HandlerResponse::Unhandled;  // issue 15

        if (!config_.token.empty() && req.path != "/livez" && req.path != "/readyz") {
            if (!bearer_matches(req.get_header_value("Authorization"), config_.token))
                return fail(ApiError(401, "unauthorized", "missing or wrong bearer token",
                                     "Authorization"));
        }
        if (req.has_header("Transfer-Encoding"))
            return fail(ApiError(411, "length_required",
                                 "chunked bodies are not accepted; send Content-Length",
                                 "Transfer-Encoding"));
        if (req.has_header("Content-Encoding") &&
            lower(req.get_header_value("Content-Encoding")) != "identity")
            return fail(ApiError(415, "unsupported_media_type",
                                 "compressed bodies are not accepted", "Content-Encoding"));
        const BodyKind kind = body_kind(req);
        uint64_t length = 0;
        // Two lengths are a request-smuggling attempt (RFC 9112 6.3): a proxy may frame the
        // body by one, we by the other. Refused before any body byte is read.
        if (req.get_header_value_count("Content-Length") > 1)
            return fail(ApiError(400, "invalid_request", "Content-Length given more than once",
                                 "Content-Length"));
        if (req.has_header("Content-Length")) {
            const std::string v = req.get_header_value("Content-Length");
            if (v.empty() || v.size() > 19 ||
                !std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; }))
                return fail(
                    ApiError(400, "invalid_request", "bad Content-Length", "Content-Length"));
            length = std::stoull(v);
        } else if (kind != BodyKind::None) {
            return fail(ApiError(411, "length_required", "this route needs a Content-Length",
                                 "Content-Length"));
        } else {
            // No Content-Length and no chunking means no body (RFC 9112 6.3), but 0.11.4 would
            // read a POST or DELETE "until close" and stall for the read timeout: say so.
            const_cast<Request&>(req).set_header("Content-Length", "0");
        }
        const uint64_t cap =
            kind == BodyKind::Upload ? config_.max_upload_bytes : config_.max_json_bytes;
        if (length > cap)
            return fail(ApiError(413, "payload_too_large",
                                 "body of " + std::to_string(length) +
                                     " bytes is over the cap of " + std::to_string(cap),
                                 "Content-Length"));
        try {
            if (kind == BodyKind::Upload) scene_format(req);
            if (kind == BodyKind::Json && media_type(req) != kJson)
                throw ApiError(415, "unsupported_media_type", "send application/json",
                               "Content-Type");
        } catch (const ApiError& e) {
            return fail(e);
        }
        return HandlerResponse::Unhandled;
    };
    svr.set_pre_routing_handler(precheck);
    svr.set_expect_100_continue_handler([precheck](const Request& req, Response& res) {
        return precheck(req, res) == HandlerResponse::Handled ? res.status : 100;
    });
    svr.set_exception_handler([](const Request&, Response& res, std::exception_ptr ep) {
        send_error(res, to_api_error(ep));
    });
    svr.set_error_handler(httplib::Server::HandlerWithResponse([](const Request& req, Response& res)
                                                                   -> HandlerResponse {
        if (!res.body.empty()) return HandlerResponse::Unhandled;
        const std::string allow = res.status == 404 ? allowed_methods(req.path) : "";
        // A 404 from a route of this very method is a real 404 (a handler's bodiless one).
        if (!allow.empty() &&
            (", " + allow + ",").find(", " + req.method + ",") == std::string::npos) {
            res.set_header("Allow", allow);
            send_error(res, ApiError(405, "method_not_allowed",
                                     req.path + " is served with " + allow + ", not " + req.method,
                                     "method"));
        } else if (res.status == 404)
            send_error(res, ApiError(404, "not_found", "no such route for " + req.method, "path"));
        else if (res.status == 416)
            send_error(res, ApiError(416, "range_not_satisfiable", "malformed Range", "Range"));
        else
            send_error(res, ApiError(res.status, "http_error",
                                     "HTTP error " + std::to_string(res.status)));
        return HandlerResponse::Handled;
    }));
    svr.set_logger([this](const Request& req, const Response& res) {
        metrics_.count_response(res.status);
        spdlog::debug("{} {} -> {}", req.method, req.path, res.status);
    });

    // Health and introspection.
    svr.Get("/livez", [](const Request&, Response& res) {
        send_json(res, 200, {{"status", "alive"}});
    });
    svr.Get("/readyz", [this](const Request&, Response& res) {
        if (ready_.load()) return send_json(res, 200, {{"status", "ready"}});
        send_error(res, ApiError(503, "not_ready", "starting or stopping", "", 2));
    });
    svr.Get("/v1/version", [](const Request&, Response& res) {
        send_json(res, 200,
                  {{"name", "pbgid"},
                   {"version", PBGI_VERSION},
                   {"api", "v1"},
                   {"cache_format", kCloudFormatVersion},
                   {"httplib", CPPHTTPLIB_VERSION}});
    });
    // The spec compiled in; its SHA-256 is its ETag.
    svr.Get("/v1/openapi.yaml", [](const Request& req, Response& res) {
        guarded(res, [&] {
            static const std::string spec(
                reinterpret_cast<const char*>(openapi_assets().at(0).data),
                openapi_assets().at(0).size);
            static const std::string etag = "\"" + sha256_hex(spec.data(), spec.size()) + "\"";
            res.set_header("Cache-Control", "no-cache");
            if (not_modified(req, res, etag)) return;
            res.status = 200;
            res.set_content(spec, "application/yaml");
        });
    });
    svr.Get("/metrics", [this](const Request&, Response& res) {
        guarded(res, [&] {
            std::ostringstream o;
            o << "# HELP pbgid_jobs Jobs by state.\n# TYPE pbgid_jobs gauge\n";
            for (const auto& [state, n] : db_.count_jobs_by_state())
                o << "pbgid_jobs{state=\"" << state << "\"} " << n << "\n";
            o << "# HELP pbgid_queue_length Jobs waiting for a worker.\n"
                 "# TYPE pbgid_queue_length gauge\npbgid_queue_length "
              << scheduler_.queue_length() << "\n";
            o << "# HELP pbgid_running_jobs Jobs rendering now.\n"
                 "# TYPE pbgid_running_jobs gauge\npbgid_running_jobs "
              << scheduler_.running() << "\n";
            const CacheStats c = cache_.stats();
            auto counter = [&](const char* name, const char* help, int64_t v) {
                o << "# HELP " << name << " " << help << "\n# TYPE " << name << " counter\n"
                  << name << " " << v << "\n";
            };
            auto gauge = [&](const char* name, const char* help, int64_t v) {
                o << "# HELP " << name << " " << help << "\n# TYPE " << name << " gauge\n"
                  << name << " " << v << "\n";
            };
            counter("pbgid_cache_hits_total", "Point-cloud cache hits (memory, disk, shared).",
                    c.hits);
            counter("pbgid_cache_misses_total", "Point-cloud cache misses.", c.misses);
            counter("pbgid_cache_bakes_total", "Point clouds baked.", c.bakes);
            counter("pbgid_cache_disk_hits_total", "Point clouds read back from disk.",
                    c.disk_hits);
            counter("pbgid_cache_corrupt_files_total", "Cache files set aside as corrupt.",
                    c.corrupt_files);
            counter("pbgid_cache_geometry_hits_total",
                    "Lit-cloud misses that reused a cached surfel geometry.", c.geometry_hits);
            counter("pbgid_cache_geometry_misses_total", "Surfel geometries baked.",
                    c.geometry_misses);
            gauge("pbgid_cache_geometry_bytes", "Bytes of surfel geometries held in memory.",
                  c.geometry_bytes);
            gauge("pbgid_cache_bytes", "Bytes of point clouds held in memory.", c.bytes);
            gauge("pbgid_cache_entries", "Point clouds held in memory.", c.entries);
            gauge("pbgid_cache_disk_bytes", "Bytes of point-cloud files on disk.", c.disk_bytes);
            gauge("pbgid_prepared_scenes", "Loaded scenes with their BVH kept in memory.",
                  int64_t(scenes_.prepared_count()));
            gauge("pbgid_prepared_bytes", "Estimated bytes of the prepared scenes kept.",
                  int64_t(scenes_.prepared_bytes()));
            gauge("pbgid_scene_store_bytes", "Bytes of stored scene files.",
                  int64_t(scenes_.stored_bytes()));
            counter("pbgid_scene_evictions_total",
                    "Scenes evicted to fit uploads under --scene-store-bytes.",
                    scenes_.evictions());
            gauge("pbgid_uptime_seconds", "Seconds since the daemon started.",
                  (now_ms() - started_ms_) / 1000);
            o << metrics_.render_text();
            res.status = 200;
            res.set_content(o.str(), "text/plain; version=0.0.4; charset=utf-8");
        });
    });

    // Scenes.
    auto upload_scene = [this](const Request& req, const std::string& body, bool* created) {
        const std::string format = scene_format(req);
        if (body.empty()) throw ApiError(400, "invalid_scene", "empty body", "body");
        precheck_scene_body(body, format, config_.max_gltf_json_depth);
        check_free_disk(config_, body.size());
        return scenes_.store(body, format, created);
    };
    auto post_scene = [this, upload_scene](const Request& req, Response& res,
                                           const std::string& body) {
        bool created = false;
        SceneRow row = upload_scene(req, body, &created);
        res.set_header("Location", "/v1/scenes/" + row.id);
        send_json(res, created ? 201 : 200, row.info);
        if (created) spdlog::info("scene {} stored ({} bytes)", row.id, row.bytes);
    };
    svr.Post("/v1/scenes", [this, post_scene](const Request& req, Response& res,
                                              const httplib::ContentReader& reader) {
        guarded(res, [&] {
            post_scene(req, res,
                       read_upload(req, reader, config_.max_upload_bytes, config_.min_upload_rate));
        });
    });
    svr.Post("/v1/scenes", [post_scene](const Request& req, Response& res) {
        guarded(res, [&] { post_scene(req, res, req.body); });
    });
    svr.Get("/v1/scenes", [this](const Request&, Response& res) {
        guarded(res, [&] {
            Json list = Json::array();
            for (const SceneRow& r : db_.list_scenes()) list.push_back(r.info);
            send_json(res, 200, {{"scenes", list}});
        });
    });
    svr.Get(R"(/v1/scenes/([^/]+))", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            const std::string id = path_id(req, kScene, "scene");
            auto row = db_.get_scene(id);
            if (!row) throw ApiError(404, "not_found", "scene " + id + " not found", "id");
            // Content-addressed: the id is the SHA-256 of the scene's bytes, so its tag.
            if (not_modified(req, res, "\"" + id + "\"")) return;
            send_json(res, 200, row->info);
        });
    });
    svr.Delete(R"(/v1/scenes/([^/]+))", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            const std::string id = path_id(req, kScene, "scene");
            // One transaction checks for jobs and deletes (a submit racing us either lands
            // first and gets its job run, or after and gets 404).
            const int64_t n = scenes_.remove_if_unused(id);
            if (n < 0) throw ApiError(404, "not_found", "scene " + id + " not found", "id");
            if (n > 0)
                throw ApiError(409, "conflict",
                               std::to_string(n) + " queued or running jobs use this scene", "id");
            cache_.erase_scene(id);
            res.status = 204;
        });
    });

    // Jobs.
    auto scene_info = [this](const std::string& id) {
        auto row = db_.get_scene(id);
        if (!row) throw ApiError(404, "not_found", "scene " + id + " not found", "scene");
        return row->info;
    };
    // The job's estimated cost against --max-job-work / --max-job-memory (422 naming the
    // setting to lower); the estimate is kept with the request and shown in the job's view.
    auto check_budget = [this](Json& request, const Json& info) {
        const RenderSettings s = apply_settings(settings_from_json(request.at("settings")));
        const JobEstimate e = check_job_budget(
            s, request.at("width").get<int>(), request.at("height").get<int>(), scene_size(info),
            JobBudget{config_.max_job_work, double(config_.max_job_memory)});
        request["estimate"] = estimate_json(e);
    };
    auto idempotency_key = [](const Request& req) {
        std::string key = req.get_header_value("Idempotency-Key");
        if (key.size() > 128 ||
            !std::all_of(key.begin(), key.end(), [](char c) { return c > 0x20 && c < 0x7f; }))
            throw ApiError(400, "invalid_request", "Idempotency-Key is 1-128 printable characters",
                           "Idempotency-Key");
        return key;
    };
    svr.Post("/v1/jobs", [this, scene_info, check_budget, idempotency_key](const Request& req,
                                                                           Response& res) {
        guarded(res, [&] {
            const std::string key = idempotency_key(req);
            Json body = parse_json_body(req.body, config_.max_json_depth);
            if (!body.is_object() || !body.contains("scene") || !body["scene"].is_string())
                throw ApiError(400, "invalid_request", "needs \"scene\": a scene id", "scene");
            const std::string scene = body["scene"].get<std::string>();
            if (!is_hex_id(scene, kScene))
                throw ApiError(400, "invalid_id", "scene ids are 64 lowercase hex digits", "scene");
            RequestLimits limits{config_.max_dimension, config_.max_samples};
            const Json info = scene_info(scene);
            Json request = normalize_job_request(body, info.value("cameras", 0), limits);
            check_budget(request, info);
            check_free_disk(config_, 0);
            bool replayed = false;
            JobRow row = scheduler_.submit(scene, request, key, &replayed);
            res.set_header("Location", "/v1/jobs/" + row.id);
            if (replayed) res.set_header("Idempotent-Replayed", "true");
            send_json(res, replayed ? 200 : 202, scheduler_.view_of(row));
        });
    });
    svr.Get("/v1/jobs", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            static const std::set<std::string> states = {"queued", "running", "completed", "failed",
                                                         "canceled"};
            const std::string state = req.get_param_value("state");
            if (!state.empty() && !states.count(state))
                throw ApiError(400, "invalid_request",
                               "state is queued, running, completed, failed or canceled", "state");
            int limit = 100;
            if (req.has_param("limit")) {
                const std::string v = req.get_param_value("limit");
                if (v.empty() || v.size() > 5 || !std::all_of(v.begin(), v.end(), ::isdigit))
                    throw ApiError(400, "invalid_request", "limit is 1-1000", "limit");
                limit = std::clamp(std::stoi(v), 1, 1000);
            }
            // `cursor` is the seq below which the page starts (the `next` link's, opaque to
            // clients); one row more than the page says whether a next page exists.
            int64_t cursor = 0;
            if (req.has_param("cursor")) {
                const std::string v = req.get_param_value("cursor");
                if (v.empty() || v.size() > 18 || !std::all_of(v.begin(), v.end(), ::isdigit) ||
                    std::stoll(v) <= 0)
                    throw ApiError(400, "invalid_request",
                                   "cursor is the value from a previous page's next link",
                                   "cursor");
                cursor = std::stoll(v);
            }
            std::vector<JobRow> rows = db_.list_jobs(state, limit + 1, cursor);
            const bool more = int(rows.size()) > limit;
            if (more) rows.resize(size_t(limit));
            Json list = Json::array();
            for (const JobRow& r : rows) list.push_back(scheduler_.view_of(r));
            Json body = {{"jobs", list}, {"next", nullptr}};
            if (more)
                body["next"] = "/v1/jobs?limit=" + std::to_string(limit) +
                               (state.empty() ? "" : "&state=" + state) +
                               "&cursor=" + std::to_string(rows.back().seq);
            send_json(res, 200, body);
        });
    });
    svr.Get(R"(/v1/jobs/([^/]+))", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            const std::string id = path_id(req, kJob, "job");
            auto v = scheduler_.view(id);
            if (!v) throw ApiError(404, "not_found", "job " + id + " not found", "id");
            send_json(res, 200, *v);
        });
    });
    svr.Patch(R"(/v1/jobs/([^/]+))", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            const std::string id = path_id(req, kJob, "job");
            Json body = parse_json_body(req.body, config_.max_json_depth);
            if (!body.is_object() || body.size() != 1 || !body.contains("priority") ||
                !body["priority"].is_number_integer())
                throw ApiError(400, "invalid_request", "the only field is \"priority\": 0-100",
                               "priority");
            const int64_t p = body["priority"].get<int64_t>();
            if (p < 0 || p > 100)
                throw ApiError(400, "invalid_request", "priority must be in [0, 100]", "priority");
            send_json(res, 200, scheduler_.set_priority(id, int(p)));
        });
    });
    svr.Post(R"(/v1/jobs/([^/]+)/cancel)", [this](const Request& req, Response& res) {
        guarded(res, [&] { send_json(res, 200, scheduler_.cancel(path_id(req, kJob, "job"))); });
    });
    svr.Get(R"(/v1/jobs/([^/]+)/events)", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            const std::string id = path_id(req, kJob, "job");
            if (!scheduler_.view(id))
                throw ApiError(404, "not_found", "job " + id + " not found", "id");
            bool per_client = false;
            std::shared_ptr<void> ticket = streams_.acquire(req.remote_addr, &per_client);
            if (!ticket)
                throw ApiError(429, "too_many_streams",
                               per_client ? "this client has " +
                                                std::to_string(config_.max_streams_per_client) +
                                                " event streams open (--max-streams-per-client)"
                                          : std::to_string(config_.max_event_streams) +
                                                " event streams are open (--max-event-streams)",
                               "events", 5);
            res.set_header("Cache-Control", "no-cache");
            auto last = std::make_shared<std::string>();
            auto idle = std::make_shared<int>(0);
            res.set_chunked_content_provider(
                "text/event-stream",
                [this, id, last, idle, ticket](size_t, httplib::DataSink& sink) {
                    // Called in a loop: wait a little, send what changed.
                    event_stream_wait(std::chrono::milliseconds(last->empty() ? 0 : 200));
                    if (!sink.is_writable() || scheduler_.stopping()) return false;
                    auto v = scheduler_.view(id);
                    if (!v) return false;
                    Json e = {{"id", id},
                              {"state", (*v)["state"]},
                              {"phase", (*v)["phase"]},
                              {"progress", (*v)["progress"]},
                              {"attempt", (*v)["attempt"]},
                              {"cache", (*v)["cache"]}};
                    const std::string data = dump_json(e);
                    const std::string state = (*v)["state"];
                    const bool terminal =
                        state == "completed" || state == "failed" || state == "canceled";
                    if (data != *last) {
                        *last = data;
                        *idle = 0;
                        std::string msg = "event: " + std::string(terminal ? state : "progress") +
                                          "\ndata: " + (terminal ? dump_json(*v) : data) + "\n\n";
                        if (!sink.write(msg.data(), msg.size())) return false;
                    } else if (++*idle % 75 == 0) {
                        const std::string ping = ": keep-alive\n\n";
                        if (!sink.write(ping.data(), ping.size())) return false;
                    }
                    if (terminal) sink.done();
                    return true;
                });
        });
    });
    svr.Get(R"(/v1/jobs/([^/]+)/output\.([a-z]+))", [this](const Request& req, Response& res) {
        guarded(res, [&] {
            const httplib::Ranges ranges = take_ranges(req);  // a preview is sent whole
            const std::string id = path_id(req, kJob, "job");
            const std::string format = req.matches[2];
            if (format == "png" && serve_output_preview(req, res, config_, scheduler_)) return;
            if (format != "exr" && format != "png")
                throw ApiError(404, "not_found", "outputs are output.exr and output.png", "format");
            auto row = scheduler_.row(id);
            if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
            bool requested = false;
            for (const Json& o : row->request.value("outputs", Json::array()))
                requested |= o == format;
            if (!requested)
                throw ApiError(404, "not_found", "this job did not ask for " + format, "outputs");
            if (row->state != "completed")
                throw ApiError(409, "not_completed", "job is " + row->state + "; no output yet",
                               "state");
            send_file(req, res, ranges, config_.data_dir + "/outputs/" + id + "." + format,
                      content_type_for(format), id + "." + format, recorded_output(*row, format));
        });
    });

    // The one-call path: scene in the body, job in the query string, image in the answer.
    auto render_once = [this, upload_scene, check_budget, idempotency_key](
                           const Request& req, Response& res, const std::string& body) {
        const httplib::Ranges ranges = take_ranges(req);
        const std::string key = idempotency_key(req);
        bool created = false;
        SceneRow scene = upload_scene(req, body, &created);
        std::vector<std::pair<std::string, std::string>> params(req.params.begin(),
                                                                req.params.end());
        Json job_body = job_body_from_query(params, scene.id);
        RequestLimits limits{config_.max_dimension, config_.max_samples};
        Json request = normalize_job_request(job_body, scene.info.value("cameras", 0), limits);
        check_budget(request, scene.info);
        bool replayed = false;
        JobRow row = scheduler_.submit(scene.id, request, key, &replayed);
        res.set_header("X-Pbgi-Scene", scene.id);
        res.set_header("X-Pbgi-Job", row.id);
        if (!scheduler_.wait_terminal(row.id, config_.sync_timeout_s * 1000)) {
            res.set_header("Location", "/v1/jobs/" + row.id);
            return send_json(res, 202, scheduler_.view_of(row));
        }
        row = *scheduler_.row(row.id);
        if (!row.terminal())
            throw ApiError(503, "shutting_down",
                           "the daemon is stopping; job " + row.id + " stays queued", "", 5);
        if (row.state != "completed") {
            const std::string code = row.error.value("code", "internal");
            throw ApiError(status_for_code(code), code, row.error.value("message", "render failed"),
                           row.error.value("where", ""));
        }
        const std::string format = request["outputs"][0];
        res.set_header(
            "X-Pbgi-Cache",
            row.result.value("cache", Json::object()).value("point_cloud", "not_needed"));
        send_file(req, res, ranges, config_.data_dir + "/outputs/" + row.id + "." + format,
                  content_type_for(format), row.id + "." + format, recorded_output(row, format));
    };
    svr.Post("/v1/render", [this, render_once](const Request& req, Response& res,
                                               const httplib::ContentReader& reader) {
        guarded(res, [&] {
            render_once(
                req, res,
                read_upload(req, reader, config_.max_upload_bytes, config_.min_upload_rate));
        });
    });
    svr.Post("/v1/render", [render_once](const Request& req, Response& res) {
        guarded(res, [&] { render_once(req, res, req.body); });
    });

    // Cache.
    auto cache_json = [this] {
        const CacheStats c = cache_.stats();
        return Json{{"entries", c.entries},
                    {"bytes", c.bytes},
                    {"hits", c.hits},
                    {"misses", c.misses},
                    {"memory_hits", c.memory_hits},
                    {"disk_hits", c.disk_hits},
                    {"shared_hits", c.shared_hits},
                    {"bakes", c.bakes},
                    {"evictions", c.evictions},
                    {"corrupt_files", c.corrupt_files},
                    {"disk_write_failures", c.disk_write_failures},
                    {"disk_entries", c.disk_entries},
                    {"disk_bytes", c.disk_bytes},
                    {"max_bytes", config_.cache_bytes},
                    {"max_disk_bytes", config_.cache_disk_bytes},
                    {"geometry",
                     {{"entries", c.geometry_entries},
                      {"bytes", c.geometry_bytes},
                      {"hits", c.geometry_hits},
                      {"misses", c.geometry_misses},
                      {"evictions", c.geometry_evictions},
                      {"saved_ms", c.geometry_saved_ms},
                      {"persisted", false}}},
                    {"total_bytes", c.bytes + c.geometry_bytes}};
    };
    svr.Get("/v1/cache", [cache_json](const Request&, Response& res) {
        guarded(res, [&] { send_json(res, 200, cache_json()); });
    });
    svr.Delete("/v1/cache", [this, cache_json](const Request&, Response& res) {
        guarded(res, [&] {
            cache_.clear();
            send_json(res, 200, cache_json());
        });
    });

    register_dashboard_routes(svr, config_, db_, scheduler_);  // `/`, previews (issue 15)
}

int HttpApi::bind() {
    if (config_.http_transport == "asio") return bind_asio();
    // 0.11.4's default sets SO_REUSEPORT, so a second daemon could bind our port and take half of
    // the connections; SO_REUSEADDR alone still allows a restart over TIME_WAIT sockets.
    int listen_fd = -1;
    server_->set_socket_options([&listen_fd](int sock) {
        int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
        listen_fd = sock;
    });
    if (config_.port == 0)
        port_ = server_->bind_to_any_port(config_.host);
    else
        port_ = server_->bind_to_port(config_.host, config_.port) ? config_.port : -1;
    // 0.11.4 listens with a backlog of 5: 16 clients connecting at once had handshakes dropped
    // and retried a second later, and some were reset. Linux lets listen() raise it in place.
    if (port_ > 0 && listen_fd >= 0 && ::listen(listen_fd, 1024) != 0)
        spdlog::warn("cannot raise the listen backlog: {}", std::strerror(errno));
    return port_;
}

// The event transport serves server_'s routes (httplib_routes.h); /livez and /readyz are
// answered on its loop, ahead of any queue of handler work.
int HttpApi::bind_asio() {
    TransportOptions o;
    o.host = config_.host;
    o.port = config_.port;
    o.min_threads = size_t(std::max(4, config_.http_threads));
    o.max_threads = std::max<size_t>(256, 16 * o.min_threads);
    o.head_timeout = std::chrono::seconds(config_.head_timeout_s);
    o.body_timeout = o.head_timeout;  // plus the body's size at the minimum upload rate
    o.keep_alive = std::chrono::seconds(config_.keep_alive_s);
    o.min_body_rate = config_.min_upload_rate;
    o.max_head_bytes = size_t(std::max(64 << 10, config_.max_target_bytes * 4));
    const uint64_t files = raise_open_file_limit();
    // Keep files for the database, scenes, outputs and cache beside the connections.
    o.max_connections = int(std::min<uint64_t>(uint64_t(config_.max_connections),
                                               files > 256 ? files - 128 : files / 2));
    o.max_connections_per_client = config_.max_connections_per_client;
    auto on_loop = [this](const Request& req, Response& res) {
        if (req.method != "GET" && req.method != "HEAD") return false;
        if (req.path == "/livez") {
            send_json(res, 200, {{"status", "alive"}});
            return true;
        }
        if (req.path == "/readyz") {
            if (ready_.load())
                send_json(res, 200, {{"status", "ready"}});
            else
                send_error(res, ApiError(503, "not_ready", "starting or stopping", "", 2));
            return true;
        }
        return false;
    };
    auto error = [](Response& res, int status, const std::string& code,
                    const std::string& message, const std::string& where) {
        send_error(res, ApiError(status, code, message, where,
                                 status == 429 || status == 503 ? 5 : 0));
    };
    asio_ = std::make_unique<AsioServer>(o, handlers_from_httplib(*server_, on_loop, error));
    port_ = asio_->bind();
    if (port_ > 0)
        spdlog::info("HTTP: event loop, {} connections at most ({} per client; open files {})",
                     o.max_connections, o.max_connections_per_client, files);
    return port_;
}

bool HttpApi::serve() { return asio_ ? asio_->serve() : server_->listen_after_bind(); }

void HttpApi::stop() {
    if (asio_)
        asio_->stop();
    else
        server_->stop();
}

}  // namespace pbgi::server
