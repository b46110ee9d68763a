// PbgidClient: cpp-httplib with the daemon's conventions (JSON errors, bearer tokens, SSE).
#include "http_client.h"

#include <httplib.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "util/error.h"

namespace pbgi {
namespace {

std::string env_or(const char* name, const std::string& fallback) {
    const char* v = std::getenv(name);
    return v && *v ? v : fallback;
}

std::string read_token(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw InvalidSettings("--token-file", "cannot read " + path);
    std::string token;
    std::getline(f, token);
    while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())))
        token.pop_back();
    return token;
}

}  // namespace

nlohmann::json HttpReply::json() const {
    nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
    if (j.is_discarded())
        throw Error("server_error", "",
                    "the server's answer is not JSON (HTTP " + std::to_string(status) + ")");
    return j;
}

void throw_reply(const HttpReply& r, const std::string& what) {
    nlohmann::json j = nlohmann::json::parse(r.body, nullptr, false);
    if (!j.is_discarded() && j.is_object() && j.contains("error") && j["error"].is_object()) {
        const nlohmann::json& e = j["error"];
        throw Error(
            e.value("code", "server_error"), e.value("where", ""),
            what + ": " + e.value("message", "") + " (HTTP " + std::to_string(r.status) + ")");
    }
    throw Error("server_error", "", what + ": HTTP " + std::to_string(r.status));
}

PbgidClient::PbgidClient(const Connection& c) {
    url_ = c.server.empty() ? env_or("PBGI_SERVER", "http://127.0.0.1:8642") : c.server;
    while (!url_.empty() && url_.back() == '/') url_.pop_back();
    if (url_.find("://") == std::string::npos) url_ = "http://" + url_;
    if (url_.rfind("http://", 0) != 0 && url_.rfind("https://", 0) != 0)
        throw InvalidSettings("--server", "only http:// and https:// URLs: " + url_);
    http_ = std::make_unique<httplib::Client>(url_);
    if (!http_->is_valid()) throw InvalidSettings("--server", "not a usable URL: " + url_);
    const std::string token_file =
        c.token_file.empty() ? env_or("PBGI_TOKEN_FILE", "") : c.token_file;
    if (!token_file.empty()) http_->set_bearer_token_auth(read_token(token_file).c_str());
    http_->set_connection_timeout(10);
    // Uploads of large scenes and renders' event streams (a keep-alive every 15 s) take a while.
    http_->set_read_timeout(120);
    http_->set_write_timeout(120);
    http_->set_default_headers({{"User-Agent", std::string("pbgi/") + PBGI_VERSION}});
}

PbgidClient::~PbgidClient() = default;

HttpReply PbgidClient::reply(const httplib::Result& res) const {
    if (!res)
        throw InvalidSettings("--server", "cannot reach " + url_ + " (is pbgid running?): " +
                                              httplib::to_string(res.error()));
    return {res->status, res->body};
}

HttpReply PbgidClient::get(const std::string& path) { return reply(http_->Get(path.c_str())); }

HttpReply PbgidClient::head(const std::string& path) { return reply(http_->Head(path.c_str())); }

HttpReply PbgidClient::post(const std::string& path, const std::string& body,
                            const std::string& content_type) {
    return reply(http_->Post(path.c_str(), body, content_type.c_str()));
}

HttpReply PbgidClient::download(const std::string& path, const std::string& output) {
    const std::string tmp = output + ".part";
    std::ofstream out;
    std::string error_body;
    int status = 0;
    auto res = http_->Get(
        path.c_str(),
        [&](const httplib::Response& r) {
            status = r.status;
            if (status == 200) out.open(tmp, std::ios::binary | std::ios::trunc);
            return status != 200 || bool(out);
        },
        [&](const char* data, size_t n) {
            if (status != 200) {
                error_body.append(data, n);
                return true;
            }
            out.write(data, std::streamsize(n));
            return bool(out);
        });
    const bool wrote = out.is_open();
    if (wrote) out.close();
    if (!res || status != 200) {
        if (wrote) std::remove(tmp.c_str());
        if (!res && status == 200) throw OutputError(output, "download broke off");
        if (!res) return reply(res);
        return {status, error_body};
    }
    if (!out) {
        std::remove(tmp.c_str());
        throw OutputError(output, "cannot write (disk full?)");
    }
    if (std::rename(tmp.c_str(), output.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw OutputError(output, "cannot rename the temporary file into place");
    }
    return {status, ""};
}

bool PbgidClient::events(
    const std::string& path,
    const std::function<bool(const std::string&, const std::string&)>& on_event) {
    std::string buffer, error_body;
    int status = 0;
    bool stopped = false;
    auto res = http_->Get(
        path.c_str(), {{"Accept", "text/event-stream"}},
        [&](const httplib::Response& r) {
            status = r.status;
            return true;
        },
        [&](const char* data, size_t n) {
            if (status != 200) {
                error_body.append(data, n);
                return true;
            }
            buffer.append(data, n);
            // One event per blank-line-terminated block: `event:` and `data:` lines, comments
            // (`: keep-alive`) ignored.
            for (size_t end; (end = buffer.find("\n\n")) != std::string::npos;) {
                const std::string block = buffer.substr(0, end);
                buffer.erase(0, end + 2);
                std::string event = "message", payload;
                size_t at = 0;
                while (at <= block.size()) {
                    size_t nl = block.find('\n', at);
                    if (nl == std::string::npos) nl = block.size();
                    const std::string line = block.substr(at, nl - at);
                    // `field: value`, the one space after the colon optional.
                    auto value = [&](size_t n) {
                        std::string v = line.substr(n);
                        return !v.empty() && v[0] == ' ' ? v.substr(1) : v;
                    };
                    if (line.rfind("event:", 0) == 0)
                        event = value(6);
                    else if (line.rfind("data:", 0) == 0)
                        payload += value(5);
                    at = nl + 1;
                }
                if (payload.empty()) continue;
                if (!on_event(event, payload)) {
                    stopped = true;
                    return false;
                }
            }
            return true;
        });
    if (stopped) return true;
    if (res && status != 200 && status != 0) throw_reply({status, error_body}, "events");
    return bool(res);
}

}  // namespace pbgi
