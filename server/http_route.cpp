#include "http_route.h"

#include "http_response.h"
#include "log_context.h"

namespace pbgi::server {

Route& RouteTable::add(std::string method, std::string pattern, std::string name, Handler handler,
                       BodyKind body) {
    Route r;
    r.regex = std::regex(pattern);
    r.method = std::move(method);
    r.pattern = std::move(pattern);
    r.name = std::move(name);
    r.body = body;
    r.handler = std::move(handler);
    routes_.push_back(std::move(r));
    return routes_.back();
}

const Route* RouteTable::find(const std::string& method, const std::string& path,
                              std::smatch* m) const {
    const std::string& want = method == "HEAD" ? std::string("GET") : method;
    std::smatch local;
    for (const Route& r : routes_)
        if (r.method == want && std::regex_match(path, m ? *m : local, r.regex)) return &r;
    return nullptr;
}

std::string RouteTable::allowed(const std::string& path) const {
    // One fixed order, so Allow reads the same whatever order the routes were added in.
    static const char* const kOrder[] = {"GET", "POST", "PATCH", "DELETE"};
    std::string allow;
    for (const char* method : kOrder) {
        bool served = false;
        for (const Route& r : routes_)
            served |= r.method == method && std::regex_match(path, r.regex);
        if (!served) continue;
        if (!allow.empty()) allow += ", ";
        allow += method;
        if (std::string(method) == "GET") allow += ", HEAD";
    }
    return allow;
}

void dispatch(const Route& route, const Request& req, Response& res) {
    LogScope scope({{"route", route.name}});  // on every line the handler logs
    guarded(res, [&] { route.handler(req, res); });
}

}  // namespace pbgi::server
