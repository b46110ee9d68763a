// Jobs: submit, list (keyset pages), read, reprioritise, cancel, follow (SSE), download.
#include <algorithm>
#include <chrono>
#include <memory>
#include <thread>

#include "dashboard_routes.h"
#include "http_request.h"
#include "http_response.h"
#include "job_budget.h"
#include "job_request.h"
#include "output_files.h"
#include "routes.h"
#include "settings_json.h"
#include "strict_json.h"
#include "transport/http_handlers.h"

namespace pbgi::server {
namespace {

const char* content_type_for(const std::string& format) {
    return format == "png" ? "image/png" : "image/x-exr";
}

// What a job recorded about one of its outputs (bytes, sha256), or null.
Json recorded_output(const JobRow& row, const std::string& format) {
    const Json outputs = row.result.value("outputs", Json::object());
    return outputs.is_object() && outputs.contains(format) ? outputs[format] : Json();
}

Json scene_info(ApiContext& c, const std::string& id) {
    auto row = c.db.get_scene(id);
    if (!row) throw ApiError(404, "not_found", "scene " + id + " not found", "scene");
    return row->info;
}

void post_job(ApiContext& c, const Request& req, Response& res) {
    const std::string key = idempotency_key(req);
    Json body = parse_json_body(req.body, c.config.max_json_depth);
    if (!body.is_object() || !body.contains("scene") || !body["scene"].is_string())
        throw ApiError(400, "invalid_request", "needs \"scene\": a scene id", "scene");
    const std::string scene = body["scene"].get<std::string>();
    if (!is_hex_id(scene, kSceneIdLength))
        throw ApiError(400, "invalid_id", "scene ids are 64 lowercase hex digits", "scene");
    RequestLimits limits{c.config.max_dimension, c.config.max_samples};
    const Json info = scene_info(c, scene);
    Json request = normalize_job_request(body, info.value("cameras", 0), limits);
    check_budget(c, request, info);
    check_free_disk(c.config, 0);
    bool replayed = false;
    JobRow row = c.scheduler.submit(scene, request, key, &replayed);
    res.set_header("Location", "/v1/jobs/" + row.id);
    if (replayed) res.set_header("Idempotent-Replayed", "true");
    send_json(res, replayed ? 200 : 202, c.scheduler.view_of(row));
}

void list_jobs(ApiContext& c, const Request& req, Response& res) {
    const std::string state = req.get_param_value("state");
    const std::optional<JobState> filter = state.empty() ? std::nullopt : parse_job_state(state);
    if (!state.empty() && !filter)
        throw ApiError(400, "invalid_request", std::string("state is ") + job_state_names(),
                       "state");
    int limit = 100;
    if (req.has_param("limit")) {
        const std::string v = req.get_param_value("limit");
        if (v.empty() || v.size() > 5 || !std::all_of(v.begin(), v.end(), ::isdigit))
            throw ApiError(400, "invalid_request", "limit is 1-1000", "limit");
        limit = std::clamp(std::stoi(v), 1, 1000);
    }
    // `cursor` is the seq below which the page starts (the `next` link's, opaque to clients);
    // one row more than the page says whether a next page exists.
    int64_t cursor = 0;
    if (req.has_param("cursor")) {
        const std::string v = req.get_param_value("cursor");
        if (v.empty() || v.size() > 18 || !std::all_of(v.begin(), v.end(), ::isdigit) ||
            std::stoll(v) <= 0)
            throw ApiError(400, "invalid_request",
                           "cursor is the value from a previous page's next link", "cursor");
        cursor = std::stoll(v);
    }
    std::vector<JobRow> rows = c.db.list_jobs(filter, limit + 1, cursor);
    const bool more = int(rows.size()) > limit;
    if (more) rows.resize(size_t(limit));
    Json list = Json::array();
    for (const JobRow& r : rows) list.push_back(c.scheduler.view_of(r));
    Json body = {{"jobs", list}, {"next", nullptr}};
    if (more)
        body["next"] = "/v1/jobs?limit=" + std::to_string(limit) +
                       (state.empty() ? "" : "&state=" + state) +
                       "&cursor=" + std::to_string(rows.back().seq);
    send_json(res, 200, body);
}

void patch_job(ApiContext& c, const Request& req, Response& res) {
    const std::string id = path_id(req, kJobIdLength, "job");
    Json body = parse_json_body(req.body, c.config.max_json_depth);
    if (!body.is_object() || body.size() != 1 || !body.contains("priority") ||
        !body["priority"].is_number_integer())
        throw ApiError(400, "invalid_request", "the only field is \"priority\": 0-100", "priority");
    const int64_t p = body["priority"].get<int64_t>();
    if (p < 0 || p > 100)
        throw ApiError(400, "invalid_request", "priority must be in [0, 100]", "priority");
    send_json(res, 200, c.scheduler.set_priority(id, int(p)));
}

// One job's changes as server-sent events: `progress` while it runs, then its terminal state
// with the whole view, and a comment every ~15 s of quiet so proxies keep the stream open.
void job_events(ApiContext& c, const Request& req, Response& res) {
    const std::string id = path_id(req, kJobIdLength, "job");
    if (!c.scheduler.view(id)) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    std::shared_ptr<void> ticket = stream_ticket(c, req);
    res.set_header("Cache-Control", "no-cache");
    auto last = std::make_shared<std::string>();
    auto idle = std::make_shared<int>(0);
    Scheduler& scheduler = c.scheduler;
    res.set_chunked_content_provider(
        "text/event-stream", [&scheduler, id, last, idle, ticket](size_t, httplib::DataSink& sink) {
            // Called in a loop (a thread of its own, or the event transport's timer): wait a
            // little, send what changed.
            event_stream_wait(std::chrono::milliseconds(last->empty() ? 0 : 200));
            if (!sink.is_writable() || scheduler.stopping()) return false;
            auto v = scheduler.view(id);
            if (!v) return false;
            Json e = {{"id", id},
                      {"state", (*v)["state"]},
                      {"phase", (*v)["phase"]},
                      {"progress", (*v)["progress"]},
                      {"attempt", (*v)["attempt"]},
                      {"cache", (*v)["cache"]}};
            const std::string data = dump_json(e);
            const std::string state = (*v)["state"];
            const bool terminal = is_finished(parse_job_state(state).value_or(JobState::Queued));
            if (data != *last) {
                *last = data;
                *idle = 0;
                std::string msg = "event: " + std::string(terminal ? state : "progress") +
                                  "\ndata: " + (terminal ? dump_json(*v) : data) + "\n\n";
                if (!sink.write(msg.data(), msg.size())) return false;
            } else if (++*idle % 75 == 0) {
                const std::string ping = ": keep-alive\n\n";
                if (!sink.write(ping.data(), ping.size())) return false;
            }
            if (terminal) sink.done();
            return true;
        });
}

void job_output(ApiContext& c, const Request& req, Response& res) {
    const httplib::Ranges ranges = take_ranges(req);  // a preview is sent whole
    const std::string id = path_id(req, kJobIdLength, "job");
    const std::string format = req.matches[2];
    if (format == "png" && serve_output_preview(req, res, c.config, c.scheduler)) return;
    if (format != "exr" && format != "png")
        throw ApiError(404, "not_found", "outputs are output.exr and output.png", "format");
    auto row = c.scheduler.row(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    bool requested = false;
    for (const Json& o : row->request.value("outputs", Json::array())) requested |= o == format;
    if (!requested)
        throw ApiError(404, "not_found", "this job did not ask for " + format, "outputs");
    if (row->state != JobState::Completed)
        throw ApiError(409, "not_completed",
                       std::string("job is ") + state_name(row->state) + "; no output yet",
                       "state");
    send_job_output(c, req, res, ranges, *row, format);
}

}  // namespace

std::shared_ptr<void> stream_ticket(ApiContext& c, const Request& req) {
    bool per_client = false;
    std::shared_ptr<void> ticket = c.streams.acquire(req.remote_addr, &per_client);
    if (!ticket)
        throw ApiError(429, "too_many_streams",
                       per_client
                           ? "this client has " + std::to_string(c.config.max_streams_per_client) +
                                 " event streams open (--max-streams-per-client)"
                           : std::to_string(c.config.max_event_streams) +
                                 " event streams are open (--max-event-streams)",
                       "events", 5);
    return ticket;
}

void check_budget(ApiContext& c, Json& request, const Json& scene_info) {
    const RenderSettings s = apply_settings(settings_from_json(request.at("settings")));
    const JobEstimate e = check_job_budget(
        s, request.at("width").get<int>(), request.at("height").get<int>(), scene_size(scene_info),
        JobBudget{c.config.max_job_work, double(c.config.max_job_memory)});
    request["estimate"] = estimate_json(e);
}

void send_job_output(ApiContext& c, const Request& req, Response& res,
                     const httplib::Ranges& ranges, const JobRow& row, const std::string& format) {
    send_file(req, res, ranges, output_path(c.config, row, format), content_type_for(format),
              row.id + "." + format, recorded_output(row, format));
}

void add_job_routes(RouteTable& t, ApiContext& c) {
    auto with = [&c](void (*f)(ApiContext&, const Request&, Response&)) {
        return [&c, f](const Request& req, Response& res) { f(c, req, res); };
    };
    t.add("POST", "/v1/jobs", "/v1/jobs", with(post_job), BodyKind::Json);
    t.add("GET", "/v1/jobs", "/v1/jobs", with(list_jobs));
    t.add("GET", R"(/v1/jobs/([^/]+))", "/v1/jobs/{id}", [&c](const Request& req, Response& res) {
        const std::string id = path_id(req, kJobIdLength, "job");
        auto v = c.scheduler.view(id);
        if (!v) throw ApiError(404, "not_found", "job " + id + " not found", "id");
        send_json(res, 200, *v);
    });
    t.add("PATCH", R"(/v1/jobs/([^/]+))", "/v1/jobs/{id}", with(patch_job), BodyKind::Json);
    t.add("POST", R"(/v1/jobs/([^/]+)/cancel)", "/v1/jobs/{id}/cancel",
          [&c](const Request& req, Response& res) {
              send_json(res, 200, c.scheduler.cancel(path_id(req, kJobIdLength, "job")));
          });
    t.add("GET", R"(/v1/jobs/([^/]+)/events)", "/v1/jobs/{id}/events", with(job_events));
    t.add("GET", R"(/v1/jobs/([^/]+)/output\.([a-z]+))", "/v1/jobs/{id}/output.{format}",
          with(job_output))
        .ranges = true;
}

}  // namespace pbgi::server
