#include "job_follow.h"

#include <chrono>
#include <cstdio>
#include <thread>

#include "progress_reporter.h"
#include "util/error.h"

namespace pbgi {

using Json = nlohmann::json;

bool job_finished(const Json& job) {
    const std::string state = job.value("state", "");
    return state == "completed" || state == "failed" || state == "canceled";
}

Json follow_job(PbgidClient& http, const std::string& id, ProgressMode mode) {
    ProgressReporter progress(mode);
    const std::string path = "/v1/jobs/" + id;
    Json final_view;
    for (int broken = 0;;) {
        const bool ok =
            http.events(path + "/events", [&](const std::string& event, const std::string& data) {
                Json e = Json::parse(data, nullptr, false);
                if (e.is_discarded() || !e.is_object()) return true;
                if (job_finished(e)) {  // the final event carries the whole job view
                    final_view = e;
                    return false;
                }
                (void)event;
                const std::string phase =
                    e["phase"].is_string() ? e["phase"].get<std::string>() : e.value("state", "");
                progress.job(phase, e.value("progress", 0.0));
                return true;
            });
        if (!final_view.is_null()) break;
        // The stream ended without a final event: the daemon restarted or the network broke.
        HttpReply r = http.get(path);
        if (r.status != 200) throw_reply(r, "job status");
        Json view = r.json();
        if (job_finished(view)) {
            final_view = view;
            break;
        }
        (void)ok;
        if (++broken >= 5) {
            progress.finish();
            throw Error("server_error", "",
                        "lost the event stream of job " + id + " five times; `pbgi wait " + id +
                            "` resumes");
        }
        std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    progress.finish();
    return final_view;
}

int report_unfinished(const Json& job) {
    std::fprintf(stderr, "pbgi: job %s %s: %s\n", job.value("id", "").c_str(),
                 job.value("state", "").c_str(),
                 job.contains("error") && job["error"].is_object()
                     ? job["error"].value("message", "").c_str()
                     : "");
    return 1;
}

void download_output(PbgidClient& http, const std::string& id, const std::string& output) {
    const std::string format = check_output_path(output) == ImageFormat::Exr ? "exr" : "png";
    HttpReply r = http.download("/v1/jobs/" + id + "/output." + format, output);
    if (r.status != 200) throw_reply(r, "download");
}

}  // namespace pbgi
