#include "job_view.h"

#include <algorithm>
#include <cmath>

namespace pbgi::server {
namespace {

// Overall progress from the phase and its fraction. A job that bakes spends about as long baking
// as gathering (the README's Cornell figures), so the bake gets the first half.
double overall_progress(const std::string& phase, double f, bool baked) {
    f = std::clamp(f, 0.0, 1.0);
    if (phase == "loading") return 0.02;
    if (phase == "baking") return 0.03 + 0.47 * f;
    if (phase == "gathering") return baked ? 0.5 + 0.45 * f : 0.05 + 0.9 * f;
    if (phase == "encoding") return 0.96;
    return 0.0;
}

}  // namespace

Json counts_json(const Json& counts) {
    Json j = Json::object();
    for (const auto& [k, v] : counts.items()) {
        const double x = v.is_number() ? v.get<double>() : 0.0;
        j[k] =
            v.is_number_float() && std::abs(x) < 9e15 && x == std::floor(x) ? Json(int64_t(x)) : v;
    }
    return j;
}

Json job_view(const JobRow& row, const JobProgress* running, const Json& live) {
    Json j;
    j["id"] = row.id;
    j["scene"] = row.scene;
    j["state"] = state_name(row.state);
    j["priority"] = row.priority;
    j["attempt"] = row.attempt;
    for (const char* k : {"width", "height", "camera", "settings", "outputs", "estimate"})
        j[k] = row.request.contains(k) ? row.request[k] : Json(nullptr);
    Json result = row.result;
    std::string phase;
    double progress = row.state == JobState::Completed ? 1.0 : 0.0;
    if (running && !is_finished(row.state)) {
        phase = running->current_phase();
        const std::vector<std::string> phases = running->phases();
        const bool baked = std::find(phases.begin(), phases.end(), "baking") != phases.end();
        progress = overall_progress(phase, running->current_fraction(), baked);
        for (const auto& [k, v] : live.items()) result[k] = v;
        result["phases"] = phases;
    } else if (!is_finished(row.state) && result.contains("live")) {
        // Running on another node of a cluster: what its last lease renewal stored.
        phase = result["live"].value("phase", "");
        progress = result["live"].value("progress", 0.0);
    }
    j["phase"] = phase.empty() ? Json(nullptr) : Json(phase);
    j["progress"] = progress;
    j["cache"] = result.value("cache", Json{{"point_cloud", nullptr}});
    Json timings = result.value("timings_ms", Json::object());
    if (!timings.contains("queued")) {
        int64_t until = row.started_ms > 0 ? row.started_ms : now_ms();
        timings["queued"] = double(until - row.created_ms);
    }
    j["timings_ms"] = timings;
    j["phases"] = result.value("phases", Json::array());
    if (result.contains("stats")) {
        j["stats"] = result["stats"];
        if (j["stats"].is_object() && j["stats"].contains("counts"))
            j["stats"]["counts"] = counts_json(j["stats"]["counts"]);
    }
    j["error"] = row.error;
    j["created_at"] = iso_time(row.created_ms);
    j["started_at"] = row.started_ms ? Json(iso_time(row.started_ms)) : Json(nullptr);
    j["finished_at"] = row.finished_ms ? Json(iso_time(row.finished_ms)) : Json(nullptr);
    j["created_ms"] = row.created_ms;
    j["started_ms"] = row.started_ms;
    j["finished_ms"] = row.finished_ms;
    Json links = {{"self", "/v1/jobs/" + row.id}, {"events", "/v1/jobs/" + row.id + "/events"}};
    for (const Json& o : row.request.value("outputs", Json::array()))
        links["output." + o.get<std::string>()] =
            "/v1/jobs/" + row.id + "/output." + o.get<std::string>();
    j["links"] = links;
    return j;
}

}  // namespace pbgi::server
