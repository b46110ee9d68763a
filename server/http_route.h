#pragma once
/// The one route table: every route of the API as {method, path pattern, name, body kind, handler}.
/// The routes_*.cpp files fill it by resource; a transport (http_transport.cpp today) serves it:
/// it matches with find(), runs admission (HttpApi::admit) before any body byte is read, reads
/// the body the route's kind asks for into req.body, calls dispatch(), and reports each answered
/// request to HttpApi::on_response. Handlers are plain functions of (request, response) with
/// cpp-httplib's Request/Response as value types; nothing here knows threads or sockets.
#include <httplib.h>

#include <functional>
#include <regex>
#include <string>
#include <vector>

namespace pbgi::server {

using httplib::Request;
using httplib::Response;

/// What a route's body is; decides its byte cap, media type check and how the transport reads it.
enum class BodyKind {
    None,    ///< no body (a sent one is still read and ignored, up to the JSON cap)
    Upload,  ///< a scene file: capped by --max-upload-bytes, read at --min-upload-rate or better
    Json,    ///< application/json, capped by --max-json-bytes
};

/// A handler answers into `res` or throws (ApiError or any exception: dispatch maps it to the
/// JSON error body). To stream, it sets a content provider on `res` (SSE: a chunked provider;
/// downloads: a sized one) that the transport calls after the handler returns.
using Handler = std::function<void(const Request& req, Response& res)>;

/// One route.
struct Route {
    std::string method;   ///< GET, POST, PATCH or DELETE; a GET route also answers HEAD
    std::string pattern;  ///< ECMAScript regex over the whole path; its groups are req.matches
    std::string name;     ///< the path as the spec writes it ("/v1/jobs/{id}"): a metrics label
    BodyKind body = BodyKind::None;
    bool ranges = false;  ///< honours Range (outputs); elsewhere Range is dropped before routing
    Handler handler;
    std::regex regex;  ///< `pattern`, compiled once by RouteTable::add
};

/// The table, in match order (the first route whose method and pattern match serves).
class RouteTable {
  public:
    /// Adds a route; returns it so a caller can set `ranges`.
    Route& add(std::string method, std::string pattern, std::string name, Handler handler,
               BodyKind body = BodyKind::None);
    const std::vector<Route>& routes() const { return routes_; }
    /// The route serving `method` (HEAD as GET) at `path`, or null; fills `*m` when given.
    const Route* find(const std::string& method, const std::string& path,
                      std::smatch* m = nullptr) const;
    /// The methods `path` is served with ("GET, HEAD, POST"), or "" when no route has it.
    std::string allowed(const std::string& path) const;

  private:
    std::vector<Route> routes_;
};

/// Runs the route's handler; any exception becomes the API's JSON error in `res`.
void dispatch(const Route& route, const Request& req, Response& res);

}  // namespace pbgi::server
