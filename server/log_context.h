#pragma once
/// Structured fields for the daemon's log lines: a scope on a thread (a worker running a job, a
/// handler serving a route) adds `job`, `scene`, `route`... to every line that thread logs while
/// it lives. The JSON format writes them as top-level keys; the text format leaves them out (its
/// messages already name the job).
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "util.h"

namespace spdlog {
class formatter;
}

namespace pbgi::server {

/// One structured field: a key and its JSON value.
using LogField = std::pair<std::string, Json>;

/// Adds fields to this thread's log lines until it is destroyed; scopes nest (an inner field of
/// the same key wins).
class LogScope {
  public:
    explicit LogScope(std::initializer_list<LogField> fields);
    explicit LogScope(std::vector<LogField> fields);
    ~LogScope();
    LogScope(const LogScope&) = delete;
    LogScope& operator=(const LogScope&) = delete;

  private:
    size_t previous_size_;
};

/// The fields in scope on this thread, outermost first.
const std::vector<LogField>& log_fields();

/// The JSON line formatter setup_logging installs: `{"time", "level", "msg", fields...}`.
std::unique_ptr<spdlog::formatter> json_log_formatter();

/// Installs the default logger on stderr: `format` "json" (one object per line: time, level,
/// msg, then the scope's fields) or "text"; `level` as spdlog names it.
void setup_logging(const std::string& format, const std::string& level);

}  // namespace pbgi::server
