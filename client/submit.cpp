#include "submit.h"

#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "settings_json.h"
#include "sha256.h"
#include "util/error.h"

namespace pbgi {
namespace {

using Json = nlohmann::json;

struct HttpResponse {
    int status = 0;
    std::map<std::string, std::string> headers;  ///< lowercased names
    std::string body;
};

// One request per connection (Connection: close), read to the end.
class HttpClient {
  public:
    HttpClient(const std::string& url, std::string token) : token_(std::move(token)) {
        std::string rest = url;
        if (rest.rfind("http://", 0) == 0)
            rest = rest.substr(7);
        else if (rest.find("://") != std::string::npos)
            throw InvalidSettings("--server", "only http:// URLs (use a TLS proxy for https)");
        while (!rest.empty() && rest.back() == '/') rest.pop_back();
        auto colon = rest.rfind(':');
        if (colon == std::string::npos || rest.find(']') != std::string::npos) {
            host_ = rest;
            port_ = "80";
        } else {
            host_ = rest.substr(0, colon);
            port_ = rest.substr(colon + 1);
        }
        if (!host_.empty() && host_.front() == '[') host_ = host_.substr(1, host_.size() - 2);
        host_header_ = rest;
    }

    HttpResponse request(const std::string& method, const std::string& path,
                         const std::string& body = "", const std::string& content_type = "") {
        addrinfo hints{}, *res = nullptr;
        hints.ai_socktype = SOCK_STREAM;
        if (getaddrinfo(host_.c_str(), port_.c_str(), &hints, &res) != 0 || !res)
            throw InvalidSettings("--server", "cannot resolve " + host_);
        int fd = -1;
        for (addrinfo* ai = res; ai; ai = ai->ai_next) {
            fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
            if (fd < 0) continue;
            if (::connect(fd, ai->ai_addr, ai->ai_addrlen) == 0) break;
            ::close(fd);
            fd = -1;
        }
        freeaddrinfo(res);
        if (fd < 0)
            throw InvalidSettings("--server",
                                  "cannot connect to " + host_header_ + " (is pbgid running?)");
        std::ostringstream req;
        req << method << " " << path << " HTTP/1.1\r\nHost: " << host_header_
            << "\r\nConnection: close\r\nUser-Agent: pbgi\r\nContent-Length: " << body.size()
            << "\r\n";
        if (!content_type.empty()) req << "Content-Type: " << content_type << "\r\n";
        if (!token_.empty()) req << "Authorization: Bearer " << token_ << "\r\n";
        req << "\r\n";
        std::string out = req.str() + body;
        for (size_t sent = 0; sent < out.size();) {
            ssize_t n = ::send(fd, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
            if (n <= 0) {
                ::close(fd);
                throw OutputError(host_header_, "connection lost while sending");
            }
            sent += size_t(n);
        }
        std::string in;
        char buf[65536];
        for (;;) {
            ssize_t n = ::recv(fd, buf, sizeof buf, 0);
            if (n <= 0) break;
            in.append(buf, size_t(n));
        }
        ::close(fd);
        return parse(in);
    }

  private:
    static HttpResponse parse(const std::string& in) {
        HttpResponse r;
        auto end = in.find("\r\n\r\n");
        if (end == std::string::npos || in.compare(0, 5, "HTTP/") != 0)
            throw OutputError("server", "not an HTTP response");
        std::istringstream head(in.substr(0, end));
        std::string line;
        std::getline(head, line);
        r.status = std::atoi(line.substr(line.find(' ') + 1).c_str());
        while (std::getline(head, line)) {
            if (!line.empty() && line.back() == '\r') line.pop_back();
            auto c = line.find(':');
            if (c == std::string::npos) continue;
            std::string k = line.substr(0, c), v = line.substr(c + 1);
            for (char& ch : k) ch = char(std::tolower(static_cast<unsigned char>(ch)));
            while (!v.empty() && v.front() == ' ') v.erase(0, 1);
            r.headers[k] = v;
        }
        std::string body = in.substr(end + 4);
        if (r.headers["transfer-encoding"] == "chunked") {
            std::string decoded;
            size_t p = 0;
            while (p < body.size()) {
                size_t e = body.find("\r\n", p);
                if (e == std::string::npos) break;
                size_t len = std::strtoul(body.substr(p, e - p).c_str(), nullptr, 16);
                if (len == 0 || e + 2 + len > body.size()) break;
                decoded += body.substr(e + 2, len);
                p = e + 2 + len + 2;
            }
            body = decoded;
        }
        r.body = std::move(body);
        return r;
    }

    std::string host_, port_, host_header_, token_;
};

std::string env_or(const char* name, const std::string& fallback) {
    const char* v = std::getenv(name);
    return v && *v ? v : fallback;
}

HttpClient make_client(const ServerArgs& a) {
    std::string token;
    const std::string token_file =
        a.token_file.empty() ? env_or("PBGI_TOKEN_FILE", "") : a.token_file;
    if (!token_file.empty()) {
        std::ifstream f(token_file);
        if (!f) throw InvalidSettings("--token-file", "cannot read " + token_file);
        std::getline(f, token);
        while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())))
            token.pop_back();
    }
    return HttpClient(a.server.empty() ? env_or("PBGI_SERVER", "http://127.0.0.1:8642") : a.server,
                      token);
}

// The server's JSON error as an exception with its code and where.
[[noreturn]] void fail(const HttpResponse& r, const std::string& what) {
    Json j = Json::parse(r.body, nullptr, false);
    if (!j.is_discarded() && j.contains("error")) {
        const Json& e = j["error"];
        throw Error(
            e.value("code", "server_error"), e.value("where", ""),
            what + ": " + e.value("message", "") + " (HTTP " + std::to_string(r.status) + ")");
    }
    throw Error("server_error", "", what + ": HTTP " + std::to_string(r.status));
}

void progress_bar(const Json& job) {
    const double p = job.value("progress", 0.0);
    const int width = 30, fill = int(p * width + 0.5);
    std::string phase = job["phase"].is_string() ? job["phase"].get<std::string>()
                                                 : job.value("state", std::string());
    std::fprintf(stderr, "\r[%s%s] %3d%% %-10s", std::string(size_t(fill), '#').c_str(),
                 std::string(size_t(width - fill), ' ').c_str(), int(p * 100 + 0.5), phase.c_str());
}

int run_submit(const ServerArgs& a) {
    const RenderOptions& o = a.render;
    // Everything that can be refused is refused before the upload.
    const SettingList values = collect_settings(o);
    apply_settings(values);
    std::string output = o.output;
    if (output.empty()) {
        std::string stem = o.scene.substr(o.scene.find_last_of('/') + 1);
        output = stem.substr(0, stem.find_last_of('.')) + ".png";
    }
    const std::string format = check_output_path(output) == ImageFormat::Exr ? "exr" : "png";
    const bool quiet = o.progress_mode() == ProgressMode::Quiet;

    HttpClient http = make_client(a);
    std::ifstream f(o.scene, std::ios::binary);
    if (!f) throw InvalidSettings(o.scene, "cannot open scene file");
    std::string scene((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const std::string id = sha256_hex(scene);
    HttpResponse head = http.request("HEAD", "/v1/scenes/" + id);
    if (head.status == 404) {
        const bool glb = scene.size() >= 4 && scene.compare(0, 4, "glTF") == 0;
        HttpResponse up = http.request("POST", "/v1/scenes", scene,
                                       glb ? "model/gltf-binary" : "model/gltf+json");
        if (up.status != 201 && up.status != 200) fail(up, "upload");
        if (!quiet) std::fprintf(stderr, "uploaded %s (%zu bytes)\n", id.c_str(), scene.size());
    } else if (head.status != 200) {
        fail(head, "scene lookup");
    }

    Json body = {{"scene", id},         {"width", o.width},
                 {"height", o.height},  {"settings", settings_to_json(values)},
                 {"outputs", {format}}, {"priority", a.priority}};
    if (o.camera >= 0) body["camera"] = o.camera;
    HttpResponse sub = http.request("POST", "/v1/jobs", body.dump(), "application/json");
    if (sub.status != 202 && sub.status != 200) fail(sub, "submit");
    Json job = Json::parse(sub.body);
    const std::string job_id = job["id"];
    if (!quiet) std::fprintf(stderr, "job %s\n", job_id.c_str());
    for (;;) {
        HttpResponse r = http.request("GET", "/v1/jobs/" + job_id);
        if (r.status != 200) fail(r, "job status");
        job = Json::parse(r.body);
        if (!quiet) progress_bar(job);
        const std::string state = job["state"];
        if (state == "completed" || state == "failed" || state == "canceled") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    if (!quiet) std::fprintf(stderr, "\n");
    if (job["state"] != "completed") {
        std::fprintf(stderr, "pbgi: job %s %s: %s\n", job_id.c_str(),
                     job["state"].get<std::string>().c_str(),
                     job["error"].is_object() ? job["error"].value("message", "").c_str() : "");
        return 1;
    }
    HttpResponse img = http.request("GET", "/v1/jobs/" + job_id + "/output." + format);
    if (img.status != 200) fail(img, "download");
    const std::string tmp = output + ".part";
    {
        std::ofstream o(tmp, std::ios::binary);
        o.write(img.body.data(), std::streamsize(img.body.size()));
        if (!o) throw OutputError(output, "cannot write");
    }
    if (std::rename(tmp.c_str(), output.c_str()) != 0) throw OutputError(output, "cannot rename");
    if (!o.stats_file.empty()) {
        // The daemon's view of the finished job: timings_ms, counts, cache, settings.
        std::ofstream st(o.stats_file);
        st << job.dump(2) << "\n";
        if (!st) throw OutputError(o.stats_file, "cannot write stats");
    }
    const Json& t = job["timings_ms"];
    std::fprintf(stderr, "wrote %s (cache %s; bake %.0f ms, gather %.0f ms, total %.0f ms)\n",
                 output.c_str(), job["cache"].value("point_cloud", "-").c_str(),
                 t.value("bake", 0.0), t.value("gather", 0.0), t.value("total", 0.0));
    return 0;
}

int run_jobs(const ServerArgs& a) {
    HttpClient http = make_client(a);
    std::string path = "/v1/jobs?limit=" + std::to_string(a.limit);
    if (!a.state.empty()) path += "&state=" + a.state;
    HttpResponse r = http.request("GET", path);
    if (r.status != 200) fail(r, "list jobs");
    std::printf("%-32s  %-9s  %-9s  %5s  %-5s  %s\n", "JOB", "STATE", "PHASE", "DONE", "CACHE",
                "CREATED");
    const Json list = Json::parse(r.body);
    for (const Json& j : list["jobs"]) {
        std::string phase = j["phase"].is_string() ? j["phase"].get<std::string>() : "-";
        std::string cache = j["cache"]["point_cloud"].is_string()
                                ? j["cache"]["point_cloud"].get<std::string>()
                                : "-";
        std::printf("%-32s  %-9s  %-9s  %4.0f%%  %-5s  %s\n", j.value("id", "").c_str(),
                    j.value("state", "").c_str(), phase.c_str(), 100.0 * j.value("progress", 0.0),
                    cache.c_str(), j.value("created_at", "").c_str());
    }
    return 0;
}

int run_cancel(const ServerArgs& a) {
    HttpClient http = make_client(a);
    HttpResponse r = http.request("POST", "/v1/jobs/" + a.job + "/cancel");
    if (r.status != 200) fail(r, "cancel");
    std::printf("%s %s\n", a.job.c_str(), Json::parse(r.body).value("state", "").c_str());
    return 0;
}

void add_connection_options(CLI::App* c, ServerArgs& a) {
    c->add_option("--server", a.server,
                  "pbgid URL (default $PBGI_SERVER or http://127.0.0.1:8642)");
    c->add_option("--token-file", a.token_file, "bearer token file (default $PBGI_TOKEN_FILE)");
}

}  // namespace

void add_server_commands(CLI::App& app, ServerArgs& a) {
    a.submit = app.add_subcommand("submit",
                                  "render a scene on pbgid: upload (if new), submit, "
                                  "show progress, download");
    add_render_options(a.submit, a.render, false);
    a.submit->add_option("--priority", a.priority, "0-100, higher runs first")
        ->check(CLI::Range(0, 100));
    add_connection_options(a.submit, a);
    a.jobs = app.add_subcommand("jobs", "list pbgid's jobs, newest first");
    a.jobs->add_option("--state", a.state, "only jobs in this state")
        ->check(CLI::IsMember({"queued", "running", "completed", "failed", "canceled"}));
    a.jobs->add_option("--limit", a.limit, "how many")->check(CLI::Range(1, 1000));
    add_connection_options(a.jobs, a);
    a.cancel = app.add_subcommand("cancel", "cancel a pbgid job");
    a.cancel->add_option("job", a.job, "job id")->required();
    add_connection_options(a.cancel, a);
}

int run_server_command(const ServerArgs& a) {
    if (a.submit && *a.submit) return run_submit(a);
    if (a.jobs && *a.jobs) return run_jobs(a);
    if (a.cancel && *a.cancel) return run_cancel(a);
    return 0;
}

}  // namespace pbgi
