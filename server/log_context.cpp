#include "log_context.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace pbgi::server {

namespace {

thread_local std::vector<LogField> tls_fields;

// %* in the JSON pattern: "msg": the message, then each field in scope once (the innermost of a
// key wins, so no line has a key twice).
class JsonMessageAndFields : public spdlog::custom_flag_formatter {
  public:
    void format(const spdlog::details::log_msg& msg, const std::tm&,
                spdlog::memory_buf_t& dest) override {
        std::string s =
            "\"msg\":" + dump_json(Json(std::string(msg.payload.data(), msg.payload.size())));
        const auto& fields = tls_fields;
        for (size_t i = 0; i < fields.size(); ++i) {
            bool shadowed = false;
            for (size_t j = i + 1; j < fields.size() && !shadowed; ++j)
                shadowed = fields[j].first == fields[i].first;
            if (shadowed || fields[i].first == "msg" || fields[i].first == "time" ||
                fields[i].first == "level")
                continue;
            s += "," + dump_json(Json(fields[i].first)) + ":" + dump_json(fields[i].second);
        }
        dest.append(s.data(), s.data() + s.size());
    }
    std::unique_ptr<custom_flag_formatter> clone() const override {
        return std::make_unique<JsonMessageAndFields>();
    }
};

}  // namespace

LogScope::LogScope(std::initializer_list<LogField> fields) : previous_size_(tls_fields.size()) {
    tls_fields.insert(tls_fields.end(), fields.begin(), fields.end());
}

LogScope::LogScope(std::vector<LogField> fields) : previous_size_(tls_fields.size()) {
    for (auto& f : fields) tls_fields.push_back(std::move(f));
}

LogScope::~LogScope() {
    tls_fields.erase(tls_fields.begin() + ptrdiff_t(previous_size_), tls_fields.end());
}

const std::vector<LogField>& log_fields() { return tls_fields; }

std::unique_ptr<spdlog::formatter> json_log_formatter() {
    auto f = std::make_unique<spdlog::pattern_formatter>();
    f->add_flag<JsonMessageAndFields>('*').set_pattern(
        R"({"time":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l",%*})");
    return f;
}

void setup_logging(const std::string& format, const std::string& level) {
    auto logger = spdlog::stderr_logger_mt("pbgid");
    if (format == "json") {
        // The logger is synchronous, so the formatter runs on the logging thread and sees its
        // scope.
        logger->set_formatter(json_log_formatter());
    } else {
        logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %l %v");
    }
    logger->set_level(spdlog::level::from_str(level));
    logger->flush_on(spdlog::level::info);
    spdlog::set_default_logger(logger);
}

}  // namespace pbgi::server
