#pragma once
/// The one place errors become HTTP: every error body is
/// `{"error": {"code", "message", "where"}}`, bad input is a 4xx, anything else a 500 that names
/// no internals.
#include <exception>
#include <stdexcept>
#include <string>

#include "util.h"

namespace pbgi::server {

/// An error with its HTTP status, thrown by handlers and the request parsers.
class ApiError : public std::runtime_error {
  public:
    ApiError(int status, std::string code, std::string message, std::string where = "",
             int retry_after_s = 0)
        : std::runtime_error(message),
          status(status),
          code(std::move(code)),
          message(std::move(message)),
          where(std::move(where)),
          retry_after_s(retry_after_s) {}
    int status;
    std::string code, message, where;
    int retry_after_s;  ///< > 0: send Retry-After
};

/// `{"error": {...}}` for an error.
Json error_json(const std::string& code, const std::string& message, const std::string& where);

/// Maps any exception (core's pbgi::Error family, JSON errors, ApiError, the rest) to an ApiError.
/// Unknown exceptions become a 500 `internal` whose text is logged, never sent.
ApiError to_api_error(std::exception_ptr ep);

/// The HTTP status for an error code stored with a failed job (`invalid_scene` -> 422 ...).
int status_for_code(const std::string& code);

}  // namespace pbgi::server
