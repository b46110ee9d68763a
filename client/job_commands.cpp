// `pbgi wait`, `pbgi get`, `pbgi jobs` and `pbgi cancel`: a job already on pbgid.
#include <algorithm>
#include <cstdio>
#include <set>

#include "job_follow.h"
#include "submit.h"

namespace pbgi {

using Json = nlohmann::json;

namespace {

ProgressMode mode_of(const ServerArgs& a) {
    if (a.quiet || a.progress == "none") return ProgressMode::Quiet;
    return a.progress == "json" ? ProgressMode::Json : ProgressMode::Auto;
}

}  // namespace

int run_wait(const ServerArgs& a) {
    PbgidClient http(a.connection);
    const Json job = follow_job(http, a.job, mode_of(a));
    std::printf("%s %s\n", a.job.c_str(), job.value("state", "").c_str());
    return job.value("state", "") == "completed" ? 0 : report_unfinished(job);
}

int run_get(const ServerArgs& a) {
    check_output_path(a.output);  // before waiting for a render to end
    PbgidClient http(a.connection);
    const Json job = follow_job(http, a.job, mode_of(a));
    if (job.value("state", "") != "completed") return report_unfinished(job);
    download_output(http, a.job, a.output);
    if (mode_of(a) == ProgressMode::Auto) std::fprintf(stderr, "wrote %s\n", a.output.c_str());
    return 0;
}

int run_jobs(const ServerArgs& a) {
    PbgidClient http(a.connection);
    // Pages of --page-size, following each page's `next` link to the last page or --limit rows
    // (0 = every kept job).
    const int page = a.limit > 0 ? std::min(a.limit, a.page_size) : a.page_size;
    std::string path = "/v1/jobs?limit=" + std::to_string(page);
    if (!a.state.empty()) path += "&state=" + a.state;
    std::printf("%-32s  %-9s  %-9s  %5s  %-5s  %s\n", "JOB", "STATE", "PHASE", "DONE", "CACHE",
                "CREATED");
    std::set<std::string> seen;  // a server that hands out the same link twice cannot loop us
    int printed = 0;
    while (!path.empty() && seen.insert(path).second) {
        HttpReply r = http.get(path);
        if (r.status != 200) throw_reply(r, "list jobs");
        const Json body = r.json();
        for (const Json& j : body.value("jobs", Json::array())) {
            if (a.limit > 0 && printed == a.limit) break;
            const Json cache = j.value("cache", Json::object());
            std::string phase =
                j.contains("phase") && j["phase"].is_string() ? j["phase"].get<std::string>() : "-";
            std::string hit = cache.contains("point_cloud") && cache["point_cloud"].is_string()
                                  ? cache["point_cloud"].get<std::string>()
                                  : "-";
            std::printf("%-32s  %-9s  %-9s  %4.0f%%  %-5s  %s\n", j.value("id", "").c_str(),
                        j.value("state", "").c_str(), phase.c_str(),
                        100.0 * j.value("progress", 0.0), hit.c_str(),
                        j.value("created_at", "").c_str());
            ++printed;
        }
        if (a.limit > 0 && printed == a.limit) break;
        path = body.contains("next") && body["next"].is_string() ? body["next"].get<std::string>()
                                                                 : "";
    }
    return 0;
}

int run_cancel(const ServerArgs& a) {
    PbgidClient http(a.connection);
    HttpReply r = http.post("/v1/jobs/" + a.job + "/cancel", "", "application/json");
    if (r.status != 200) throw_reply(r, "cancel");
    std::printf("%s %s\n", a.job.c_str(), r.json().value("state", "").c_str());
    return 0;
}

}  // namespace pbgi
