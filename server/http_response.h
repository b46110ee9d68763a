#pragma once
/// Response helpers every route shares: JSON bodies, the one error mapping, ETag/304, and
/// streamed file downloads with Range.
#include <httplib.h>

#include <string>

#include "api_error.h"
#include "util.h"

namespace pbgi::server {

/// `body` as JSON with `status`.
void send_json(httplib::Response& res, int status, const Json& body);

/// The API's error body for `e` (with Retry-After, WWW-Authenticate or Connection: close where
/// the status calls for them).
void send_error(httplib::Response& res, const ApiError& e);

/// Runs `f`; every exception becomes the API's JSON error.
template <typename F>
void guarded(httplib::Response& res, F&& f) {
    try {
        f();
    } catch (...) {
        send_error(res, to_api_error(std::current_exception()));
    }
}

/// Sets the ETag; true (and a bodiless 304) when the client's If-None-Match already names it.
bool not_modified(const httplib::Request& req, httplib::Response& res, const std::string& etag);

/// Takes the parsed Range out of the request, so that the library cuts no error body to it;
/// send_file puts a checked one back.
httplib::Ranges take_ranges(const httplib::Request& req);

/// Streams a file without loading it into memory, after checking it against the size and
/// SHA-256 in `recorded` (`{bytes, sha256}`; null: served unchecked). `ranges` are the
/// request's, taken out of it by take_ranges: one range answers 206, one past the end 416.
void send_file(const httplib::Request& req, httplib::Response& res, const httplib::Ranges& ranges,
               const std::string& path, const std::string& content_type,
               const std::string& filename, const Json& recorded);

}  // namespace pbgi::server
