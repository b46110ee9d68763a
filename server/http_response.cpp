#include "http_response.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <memory>
#include <sstream>
#include <vector>

namespace pbgi::server {
namespace {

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

}  // namespace

void send_json(httplib::Response& res, int status, const Json& body) {
    res.status = status;
    res.set_content(dump_json(body) + "\n", "application/json");
}

void send_error(httplib::Response& res, const ApiError& e) {
    res.status = e.status;
    res.headers.erase("Content-Type");
    res.headers.erase("Cache-Control");  // an error is never the cacheable answer
    // Every body names a `where`: the field at fault, else the request or the server as a whole.
    const std::string where = !e.where.empty() ? e.where : e.status >= 500 ? "server" : "request";
    res.set_content(dump_json(error_json(e.code, e.message, where)) + "\n", "application/json");
    if (e.retry_after_s > 0) res.set_header("Retry-After", std::to_string(e.retry_after_s));
    if (e.status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"pbgid\"");
    // The unread body must not be parsed as the next request.
    if (e.status == 411 || e.status == 413 || e.status == 408 || e.status == 431)
        res.set_header("Connection", "close");
}

bool not_modified(const httplib::Request& req, httplib::Response& res, const std::string& etag) {
    res.set_header("ETag", etag);
    if (!req.has_header("If-None-Match") ||
        !etag_matches(req.get_header_value("If-None-Match"), etag))
        return false;
    const_cast<httplib::Request&>(req).ranges.clear();
    res.status = 304;
    return true;
}

httplib::Ranges take_ranges(const httplib::Request& req) {
    httplib::Ranges ranges;
    std::swap(ranges, const_cast<httplib::Request&>(req).ranges);
    return ranges;
}

void send_file(const httplib::Request& req, httplib::Response& res, const httplib::Ranges& ranges,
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
            const_cast<httplib::Request&>(req).ranges = {{ssize_t(first), ssize_t(last)}};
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

}  // namespace pbgi::server
