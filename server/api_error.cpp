#include "api_error.h"

#include <spdlog/spdlog.h>

#include <new>

#include "util/error.h"

namespace pbgi::server {

Json error_json(const std::string& code, const std::string& message, const std::string& where) {
    Json e = {{"code", code}, {"message", message}};
    if (!where.empty()) e["where"] = where;
    return Json{{"error", e}};
}

int status_for_code(const std::string& code) {
    if (code == "invalid_scene" || code == "limit_exceeded" || code == "job_timeout") return 422;
    if (code == "invalid_settings" || code == "invalid_request" || code == "invalid_json")
        return 400;
    if (code == "canceled") return 409;
    if (code == "not_found") return 404;
    if (code == "insufficient_storage") return 503;  // the data folder is full: retry later
    if (code == "database_unavailable") return 503;  // a cluster node lost its PostgreSQL
    return 500;
}

ApiError to_api_error(std::exception_ptr ep) {
    try {
        std::rethrow_exception(ep);
    } catch (const ApiError& e) {
        return e;
    } catch (const pbgi::Error& e) {
        return ApiError(status_for_code(e.code()), e.code(), e.message(), e.where());
    } catch (const nlohmann::json::exception& e) {
        return ApiError(400, "invalid_json", e.what(), "body");
    } catch (const std::bad_alloc&) {
        spdlog::error("out of memory while handling a request");
        return ApiError(503, "out_of_memory", "the server is out of memory; retry later", "", 30);
    } catch (const std::exception& e) {
        spdlog::error("internal error: {}", e.what());
        return ApiError(500, "internal", "internal error");
    } catch (...) {
        spdlog::error("internal error: unknown exception");
        return ApiError(500, "internal", "internal error");
    }
}

}  // namespace pbgi::server
