// pbgid's own metrics and structured logs (issue 14): the histogram's buckets, the process_*
// figures against what the test itself does to the process, and JSON log lines carrying the
// scope's fields.
#include <fcntl.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <ctime>
#include <sstream>
#include <vector>

#include "access_log.h"
#include "log_context.h"
#include "metrics.h"
#include "process_metrics.h"

using namespace pbgi::server;

namespace {

// The samples of `name` (with labels) in Prometheus text, by their full label text.
std::vector<std::pair<std::string, double>> samples(const std::string& text,
                                                    const std::string& name) {
    std::vector<std::pair<std::string, double>> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind(name, 0) != 0) continue;
        const size_t rest = name.size();
        if (rest < line.size() && line[rest] != '{' && line[rest] != ' ') continue;
        const size_t space = line.rfind(' ');
        out.emplace_back(line.substr(rest, space - rest), std::stod(line.substr(space + 1)));
    }
    return out;
}

// Logs through a JSON-formatted logger into a string and returns the parsed lines.
template <class F>
std::vector<Json> json_lines(F&& log) {
    std::ostringstream text;
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(text);
    sink->set_formatter(json_log_formatter());
    auto previous = spdlog::default_logger();
    auto logger = std::make_shared<spdlog::logger>("test", sink);
    logger->set_level(spdlog::level::info);
    spdlog::set_default_logger(logger);
    log();
    spdlog::set_default_logger(previous);
    std::vector<Json> lines;
    std::istringstream in(text.str());
    std::string line;
    while (std::getline(in, line)) lines.push_back(Json::parse(line));  // throws if not JSON
    return lines;
}

}  // namespace

TEST_CASE("histogram buckets are cumulative, le inclusive", "[metrics]") {
    Histogram h({0.1, 1, 10});
    for (double v : {0.05, 0.1, 0.5, 1.0, 7.0, 1e6}) h.observe(v);
    std::ostringstream o;
    h.write(o, "x_seconds", "route=\"/a\"");
    const auto b = samples(o.str(), "x_seconds_bucket");
    REQUIRE(b.size() == 4);
    CHECK(b[0] == std::make_pair(std::string("{route=\"/a\",le=\"0.1\"}"), 2.0));
    CHECK(b[1].second == 4);
    CHECK(b[2].second == 5);
    CHECK(b[3] == std::make_pair(std::string("{route=\"/a\",le=\"+Inf\"}"), 6.0));
    CHECK(samples(o.str(), "x_seconds_count")[0].second == 6);
    CHECK(samples(o.str(), "x_seconds_sum")[0].second == Approx(1e6 + 8.65));
}

TEST_CASE("metrics: per-route request histograms, render buckets past 300 s, build info",
          "[metrics]") {
    Metrics m;
    for (int i = 0; i < 3; ++i) m.observe_request("GET", "/v1/jobs/{id}", 0.002);
    m.observe_request("POST", "/v1/jobs", 0.02);
    m.observe_render(1000);  // a 17-minute render
    const std::string text = m.render_text();
    const auto count = samples(text, "pbgid_http_request_duration_seconds_count");
    REQUIRE(count.size() == 2);
    CHECK(count[0] == std::make_pair(std::string("{route=\"/v1/jobs\",method=\"POST\"}"), 1.0));
    CHECK(count[1] == std::make_pair(std::string("{route=\"/v1/jobs/{id}\",method=\"GET\"}"), 3.0));
    bool found_1800 = false;
    for (const auto& [labels, v] : samples(text, "pbgid_render_seconds_bucket")) {
        if (labels == "{le=\"300\"}") CHECK(v == 0);
        if (labels == "{le=\"600\"}") CHECK(v == 0);
        if (labels == "{le=\"1800\"}") found_1800 = (v == 1);
    }
    CHECK(found_1800);
    const auto info = samples(text, "pbgid_build_info");
    REQUIRE(info.size() == 1);
    CHECK(info[0].second == 1);
    for (const char* label :
         {"version=\"" PBGI_VERSION "\"", "commit=\"", "compiler=\"", "build_type=\""})
        CHECK(info[0].first.find(label) != std::string::npos);
    CHECK(text.find("commit=\"\"") == std::string::npos);
    CHECK(prometheus_label("a\"b\\c\nd") == "a\\\"b\\\\c\\nd");
}

TEST_CASE("process_* figures follow what the process does", "[metrics]") {
    const ProcessStats a = read_process_stats();
    CHECK(a.resident_bytes > 1 << 20);           // this test binary is more than 1 MiB resident
    CHECK(a.resident_bytes < 16.0 * (1 << 30));  // and not more than the machine's 16 GiB
    CHECK(a.virtual_bytes >= a.resident_bytes);
    CHECK(a.max_fds >= 64);
    CHECK(a.open_fds >= 3);
    const double now = double(std::time(nullptr));
    CHECK(a.start_time_seconds <= now + 1);
    CHECK(a.start_time_seconds > now - 3600);  // the test process started within the hour
    // Three more descriptors are three more open fds; RSS grows by a touched 64 MiB block.
    int fds[3];
    for (int& fd : fds) fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    std::vector<char> block(64 << 20);
    for (size_t i = 0; i < block.size(); i += 4096) block[i] = char(i);
    volatile double x = 0;
    for (int i = 0; i < 20000000; ++i) x = x + std::sqrt(double(i));  // > one 10 ms clock tick
    const ProcessStats b = read_process_stats();
    for (int fd : fds) ::close(fd);
    CHECK(b.open_fds == a.open_fds + 3);
    CHECK(b.resident_bytes - a.resident_bytes >= 60.0 * (1 << 20));
    CHECK(b.cpu_seconds > a.cpu_seconds);
    CHECK(b.start_time_seconds == a.start_time_seconds);
    const std::string text = process_metrics_text(b);
    for (const char* name : {"process_cpu_seconds_total", "process_resident_memory_bytes",
                             "process_virtual_memory_bytes", "process_open_fds", "process_max_fds",
                             "process_start_time_seconds"}) {
        CAPTURE(name);
        const auto s = samples(text, name);
        REQUIRE(s.size() == 1);
        CHECK(s[0].first.empty());
    }
    CHECK(samples(text, "process_open_fds")[0].second == b.open_fds);
    CHECK(samples(text, "process_resident_memory_bytes")[0].second == b.resident_bytes);
    CHECK(text.find("# TYPE process_cpu_seconds_total counter") != std::string::npos);
}

TEST_CASE("JSON log lines carry the scope's fields as keys", "[metrics]") {
    const auto lines = json_lines([] {
        spdlog::info("plain");
        LogScope job({{"job", "ab12"}, {"scene", "cd34"}});
        spdlog::warn("job ab12 failed");
        {
            LogScope route({{"route", "/v1/jobs/{id}"}, {"job", "ef56"}});
            spdlog::info("inner");
        }
        log_access({"GET", "/v1/jobs/{id}", "/v1/jobs/ab12", 200, 512, 0.0013, "127.0.0.1"});
    });
    REQUIRE(lines.size() == 4);
    CHECK(lines[0]["msg"] == "plain");
    CHECK(lines[0]["level"] == "info");
    CHECK(!lines[0].contains("job"));
    CHECK(lines[1]["level"] == "warning");
    CHECK(lines[1]["job"] == "ab12");
    CHECK(lines[1]["scene"] == "cd34");
    CHECK(lines[2]["job"] == "ef56");  // the inner scope wins, and the key appears once
    CHECK(lines[2]["route"] == "/v1/jobs/{id}");
    CHECK(lines[2]["scene"] == "cd34");
    const Json& a = lines[3];
    CHECK(a["method"] == "GET");
    CHECK(a["route"] == "/v1/jobs/{id}");
    CHECK(a["path"] == "/v1/jobs/ab12");
    CHECK(a["status"] == 200);
    CHECK(a["bytes"] == 512);
    CHECK(a["duration_ms"] == Approx(1.3));
    CHECK(a["remote"] == "127.0.0.1");
    CHECK(a["job"] == "ab12");  // the enclosing scope's job stays
    CHECK(a["msg"].get<std::string>().rfind("GET /v1/jobs/ab12 -> 200", 0) == 0);
    CHECK(log_fields().empty());
}
