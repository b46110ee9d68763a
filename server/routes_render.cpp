// The one-call path: scene in the body, job in the query string, image in the answer.
#include "http_request.h"
#include "http_response.h"
#include "job_request.h"
#include "routes.h"

namespace pbgi::server {
namespace {

void render_once(ApiContext& c, const Request& req, Response& res) {
    const httplib::Ranges ranges = take_ranges(req);
    const std::string key = idempotency_key(req);
    bool created = false;
    SceneRow scene = upload_scene(c, req, req.body, &created);
    std::vector<std::pair<std::string, std::string>> params(req.params.begin(), req.params.end());
    Json job_body = job_body_from_query(params, scene.id);
    RequestLimits limits{c.config.max_dimension, c.config.max_samples};
    Json request = normalize_job_request(job_body, scene.info.value("cameras", 0), limits);
    check_budget(c, request, scene.info);
    bool replayed = false;
    JobRow row = c.scheduler.submit(scene.id, request, key, &replayed);
    res.set_header("X-Pbgi-Scene", scene.id);
    res.set_header("X-Pbgi-Job", row.id);
    if (!c.scheduler.wait_terminal(row.id, c.config.sync_timeout_s * 1000)) {
        res.set_header("Location", "/v1/jobs/" + row.id);
        return send_json(res, 202, c.scheduler.view_of(row));
    }
    row = *c.scheduler.row(row.id);
    if (!row.terminal())
        throw ApiError(503, "shutting_down",
                       "the daemon is stopping; job " + row.id + " stays queued", "", 5);
    if (row.state != "completed") {
        const std::string code = row.error.value("code", "internal");
        throw ApiError(status_for_code(code), code, row.error.value("message", "render failed"),
                       row.error.value("where", ""));
    }
    const std::string format = request["outputs"][0];
    res.set_header("X-Pbgi-Cache",
                   row.result.value("cache", Json::object()).value("point_cloud", "not_needed"));
    send_job_output(c, req, res, ranges, row, format);
}

}  // namespace

void add_render_routes(RouteTable& t, ApiContext& c) {
    t.add(
         "POST", "/v1/render", "/v1/render",
         [&c](const Request& req, Response& res) { render_once(c, req, res); }, BodyKind::Upload)
        .ranges = true;
}

}  // namespace pbgi::server
