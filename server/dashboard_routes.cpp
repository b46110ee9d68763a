#include "dashboard_routes.h"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <thread>

#include "api_error.h"
#include "auth.h"
#include "dashboard_assets.h"
#include "dashboard_preview.h"
#include "http_request.h"
#include "http_response.h"
#include "output_files.h"
#include "routes.h"
#include "settings_docs.h"
#include "transport/http_handlers.h"

namespace pbgi::server {
namespace {

using httplib::Request;
using httplib::Response;

constexpr int kEventTickMs = 300;  // how often /v1/events looks for changes
constexpr int kEventWindow = 50;   // newest jobs watched
constexpr int kEventActive = 200;  // and up to this many queued and running ones

std::string content_type(const std::string& path) {
    auto ends = [&](const std::string& e) {
        return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
    };
    if (ends(".html")) return "text/html; charset=utf-8";
    if (ends(".css")) return "text/css; charset=utf-8";
    if (ends(".js")) return "text/javascript; charset=utf-8";
    if (ends(".svg")) return "image/svg+xml";
    return "application/octet-stream";
}

// Nothing but this origin: no inline script, no outside fonts or CDNs; images from the API come
// in as blob: URLs (fetched with the token).
const char* kSecurityPolicy =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
    "connect-src 'self'; form-action 'none'; frame-ancestors 'none'; base-uri 'none'";

void serve_asset(const std::string& name, Response& res) {
    for (const DashboardAsset& a : dashboard_assets()) {
        if (name != a.path) continue;
        res.status = 200;
        res.set_header("Content-Security-Policy", kSecurityPolicy);
        res.set_header("X-Content-Type-Options", "nosniff");
        res.set_header("Referrer-Policy", "no-referrer");
        res.set_header("Cache-Control", "no-cache");
        res.set_content(reinterpret_cast<const char*>(a.data), a.size, content_type(name));
        return;
    }
    throw ApiError(404, "not_found", "no dashboard file " + name, "path");
}

std::string job_id(const Request& req) {
    const std::string id = req.matches[1];
    if (!is_hex_id(id, kJobIdLength))
        throw ApiError(400, "invalid_id", "job ids are 32 lowercase hex digits", "id");
    return id;
}

// A completed job's row; throws 404 / 409 like the output route.
JobRow completed_job(Scheduler& scheduler, const std::string& id, const char* where) {
    auto row = scheduler.row(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", where);
    if (row->state != JobState::Completed)
        throw ApiError(409, "not_completed",
                       std::string("job is ") + state_name(row->state) + "; no output yet", where);
    return *row;
}

bool asked_for(const JobRow& row, const std::string& format) {
    for (const Json& o : row.request.value("outputs", Json::array()))
        if (o == format) return true;
    return false;
}

// The file compare reads for a job: the linear EXR when there is one, else the PNG.
std::string compare_path(const Config& config, Scheduler& scheduler, const Request& req,
                         const char* key) {
    const std::string id = req.get_param_value(key);
    if (!is_hex_id(id, kJobIdLength))
        throw ApiError(400, "invalid_id", std::string(key) + " is a job id (32 hex digits)", key);
    const JobRow row = completed_job(scheduler, id, key);
    return output_path(config, row, asked_for(row, "exr") ? "exr" : "png");
}

void send_png(Response& res, std::vector<unsigned char> png) {
    res.status = 200;
    // A completed job's outputs never change.
    res.set_header("Cache-Control", "private, max-age=3600");
    res.set_content(reinterpret_cast<const char*>(png.data()), png.size(), "image/png");
}

// What /v1/events compares to decide that a job changed.
std::string event_digest(const Json& v) {
    return dump_json({v.value("state", Json()), v.value("phase", Json()),
                      v.value("progress", Json()), v.value("attempt", Json()),
                      v.value("priority", Json()), v.value("cache", Json())});
}

}  // namespace

bool is_dashboard_asset_path(const std::string& path) {
    return path == "/" || path.rfind("/dashboard/", 0) == 0;
}

bool is_token_free_dashboard_request(const Request& req) {
    if (req.method != "GET" || !is_dashboard_asset_path(req.path)) return false;
    if (req.has_header("Transfer-Encoding")) return false;
    return !req.has_header("Content-Length") || req.get_header_value("Content-Length") == "0";
}

bool serve_output_preview(const Request& req, Response& res, const Config& config,
                          Scheduler& scheduler) {
    if (!req.has_param("aov") && !req.has_param("exposure")) return false;
    const JobRow row = completed_job(scheduler, job_id(req), "state");
    PreviewOptions o;
    if (req.has_param("aov")) o.aov = req.get_param_value("aov");
    const auto& layers = preview_layers();
    if (std::find(layers.begin(), layers.end(), o.aov) == layers.end())
        throw ApiError(400, "invalid_request",
                       "aov is beauty, direct, indirect, emission, albedo, normal or depth", "aov");
    if (req.has_param("exposure")) {
        const std::string v = req.get_param_value("exposure");
        char* end = nullptr;
        o.exposure = std::strtod(v.c_str(), &end);
        if (v.empty() || v.size() > 16 || *end != '\0' || !std::isfinite(o.exposure) ||
            std::abs(o.exposure) > 20.0)
            throw ApiError(400, "invalid_request", "exposure is a number of stops in [-20, 20]",
                           "exposure");
    }
    if (!asked_for(row, "exr")) {
        // Without an EXR only the PNG itself can be shown.
        if (o.aov == "beauty" && o.exposure == 0.0 && asked_for(row, "png")) {
            send_png(res, read_file(output_path(config, row, "png")));
            return true;
        }
        throw ApiError(404, "not_found", "previews need the job's EXR output", "outputs");
    }
    send_png(res, preview_png(output_path(config, row, "exr"), o));
    return true;
}

void add_dashboard_routes(RouteTable& t, ApiContext& c) {
    const Config& config = c.config;
    Database& db = c.db;
    Scheduler& scheduler = c.scheduler;
    t.add("GET", "/", "/", [](const Request&, Response& res) { serve_asset("index.html", res); });
    t.add("GET", R"(/dashboard/([a-z0-9_]+\.(html|css|js|svg)))", "/dashboard/{file}",
          [](const Request& req, Response& res) { serve_asset(req.matches[1], res); });

    // Whether this daemon wants a token and whether the one sent is right, answered 200 either
    // way: the login page asks here, so a wrong token is no 401 in the browser's console.
    t.add("GET", "/dashboard/session", "/dashboard/session",
          [&config](const Request& req, Response& res) {
              const bool ok = config.token.empty() ||
                              bearer_matches(req.get_header_value("Authorization"), config.token);
              res.set_header("Cache-Control", "no-store");
              send_json(res, 200, {{"token_required", !config.token.empty()}, {"authorized", ok}});
          });

    t.add("GET", "/v1/settings", "/v1/settings", [](const Request&, Response& res) {
        send_json(res, 200, {{"settings", settings_rows_json()}});
    });

    t.add("GET", R"(/v1/jobs/([^/]+)/aovs)", "/v1/jobs/{id}/aovs",
          [&config, &scheduler](const Request& req, Response& res) {
              const JobRow row = completed_job(scheduler, job_id(req), "state");
              Json layers = Json::array();
              if (asked_for(row, "exr"))
                  for (const std::string& l : exr_layers(output_path(config, row, "exr")))
                      layers.push_back(l);
              else if (asked_for(row, "png"))
                  layers.push_back("beauty");
              send_json(res, 200, {{"id", row.id}, {"aovs", layers}});
          });

    t.add("GET", "/v1/compare", "/v1/compare",
          [&config, &scheduler](const Request& req, Response& res) {
              Json out = compare_json(compare_path(config, scheduler, req, "a"),
                                      compare_path(config, scheduler, req, "b"));
              out["a"] = req.get_param_value("a");
              out["b"] = req.get_param_value("b");
              send_json(res, 200, out);
          });
    t.add("GET", R"(/v1/compare/difference\.png)", "/v1/compare/difference.png",
          [&config, &scheduler](const Request& req, Response& res) {
              send_png(res, difference_png(compare_path(config, scheduler, req, "a"),
                                           compare_path(config, scheduler, req, "b")));
          });

    // One stream for the whole job list, so a browser holds one connection, not one per job.
    // It counts against the stream caps like a job's stream: each one reads the job list.
    t.add("GET", "/v1/events", "/v1/events",
          [&c, &db, &scheduler](const Request& req, Response& res) {
              std::shared_ptr<void> ticket = stream_ticket(c, req);
              res.set_header("Cache-Control", "no-cache");
              auto seen = std::make_shared<std::map<std::string, std::string>>();
              auto ticks = std::make_shared<int64_t>(0);
              res.set_chunked_content_provider(
                  "text/event-stream",
                  [&db, &scheduler, seen, ticks, ticket](size_t, httplib::DataSink& sink) {
                      if (*ticks > 0) event_stream_wait(std::chrono::milliseconds(kEventTickMs));
                      if (!sink.is_writable() || scheduler.stopping()) return false;
                      std::map<std::string, JobRow> rows;
                      // The newest jobs, and every running and queued one.
                      for (const std::optional<JobState> state :
                           {std::optional<JobState>(), std::optional(JobState::Running),
                            std::optional(JobState::Queued)})
                          for (JobRow& r : db.list_jobs(state, state ? kEventActive : kEventWindow))
                              rows.emplace(r.id, std::move(r));
                      std::string msg;
                      for (const auto& [id, r] : rows) {
                          const Json v = scheduler.view_of(r);
                          std::string digest = event_digest(v);
                          auto it = seen->find(id);
                          if (it != seen->end() && it->second == digest) continue;
                          // The first pass only records: the page lists the jobs after `ready`.
                          if (*ticks > 0) msg += "event: job\ndata: " + dump_json(v) + "\n\n";
                          (*seen)[id] = std::move(digest);
                      }
                      if (*ticks == 0)
                          msg = "event: ready\ndata: {}\n\n";
                      else if (msg.empty() && *ticks % 50 == 0)
                          msg = ": keep-alive\n\n";
                      ++*ticks;
                      return msg.empty() || sink.write(msg.data(), msg.size());
                  });
          });
}

}  // namespace pbgi::server
