#pragma once
/// The API's routes by resource (api/openapi.yaml), each file adding its rows to the one table:
/// routes_ops.cpp (health, version, spec, metrics, cache), routes_scenes.cpp, routes_jobs.cpp,
/// routes_render.cpp (the one-call POST /v1/render) and dashboard_routes.cpp (issue 15).
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "http_route.h"
#include "metrics.h"
#include "scene_store.h"
#include "scheduler.h"
#include "stream_limit.h"

namespace pbgi::server {

/// What the handlers work on; owned by HttpApi, which outlives every handler call.
struct ApiContext {
    const Config& config;
    Database& db;
    SceneStore& scenes;
    CloudCache& cache;
    Scheduler& scheduler;
    Metrics& metrics;
    StreamLimit& streams;      ///< open /events streams (--max-event-streams)
    std::atomic<bool>& ready;  ///< /readyz
    int64_t started_ms = 0;    ///< for pbgid_uptime_seconds
    /// The transport's connection and stream figures as Prometheus text (set by HttpApi).
    std::function<std::string()> transport_metrics;
};

void add_ops_routes(RouteTable& t, ApiContext& c);        ///< /livez ... /metrics, /v1/cache
void add_scene_routes(RouteTable& t, ApiContext& c);      ///< /v1/scenes
void add_job_routes(RouteTable& t, ApiContext& c);        ///< /v1/jobs
void add_render_routes(RouteTable& t, ApiContext& c);     ///< /v1/render
void add_dashboard_routes(RouteTable& t, ApiContext& c);  ///< `/`, /dashboard/, previews

/// Stores an uploaded scene body (checked, under the free-disk rule); `*created` says whether
/// it was new. Shared by POST /v1/scenes and POST /v1/render.
SceneRow upload_scene(ApiContext& c, const Request& req, const std::string& body, bool* created);

/// A slot among the open event streams (--max-event-streams, --max-streams-per-client), held
/// until the ticket is destroyed; 429 too_many_streams at a cap (routes_jobs.cpp).
std::shared_ptr<void> stream_ticket(ApiContext& c, const Request& req);

/// The job's estimated cost against --max-job-work / --max-job-memory (422 naming the setting
/// to lower); the estimate is kept with the request and shown in the job's view.
void check_budget(ApiContext& c, Json& request, const Json& scene_info);

/// Sends a completed job's output file (`format`: exr or png), checked against its record.
void send_job_output(ApiContext& c, const Request& req, Response& res,
                     const httplib::Ranges& ranges, const JobRow& row, const std::string& format);

}  // namespace pbgi::server
