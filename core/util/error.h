#pragma once
/// Exceptions used across core. Each carries where the problem is (a glTF path, a setting key)
/// separately from what is wrong, so the daemon can map it to `{"error": {code, message, where}}`.
#include <stdexcept>
#include <string>

namespace pbgi {

/// Base of every error core raises on purpose; `code()` is the API's machine-readable code.
class Error : public std::runtime_error {
  public:
    Error(std::string code, std::string where, const std::string& message)
        : std::runtime_error(where.empty() ? message : where + ": " + message),
          code_(std::move(code)),
          where_(std::move(where)),
          message_(message) {}
    const std::string& code() const { return code_; }
    const std::string& where() const { return where_; }
    const std::string& message() const { return message_; }

  private:
    std::string code_, where_, message_;
};

/// The scene file is malformed or asks for something we do not support (HTTP 422/400).
class InvalidScene : public Error {
  public:
    InvalidScene(std::string where, const std::string& message)
        : Error("invalid_scene", std::move(where), message) {}
};

/// A setting key is unknown or its value is out of range (HTTP 400).
class InvalidSettings : public Error {
  public:
    InvalidSettings(std::string key, const std::string& message)
        : Error("invalid_settings", std::move(key), message) {}
};

/// A request exceeds a configured resource limit (HTTP 413/422).
class LimitExceeded : public Error {
  public:
    LimitExceeded(std::string where, const std::string& message)
        : Error("limit_exceeded", std::move(where), message) {}
};

/// Writing an output failed (disk full, unwritable path).
class OutputError : public Error {
  public:
    OutputError(std::string where, const std::string& message)
        : Error("output_failed", std::move(where), message) {}
};

/// A render was canceled through its Progress token.
class Canceled : public Error {
  public:
    Canceled() : Error("canceled", "", "render canceled") {}
};

}  // namespace pbgi
