#pragma once
/// Following a pbgid job to its end over `/v1/jobs/{id}/events` (server-sent events), with
/// progress on stderr, and downloading its output: what `submit`, `wait` and `get` share.
#include <nlohmann/json.hpp>
#include <string>

#include "http_client.h"
#include "render_options.h"

namespace pbgi {

/// Follows job `id` until it completes, fails or is canceled; returns its final view. The
/// stream is reopened if it breaks (a few times, a second apart) before giving up.
nlohmann::json follow_job(PbgidClient& http, const std::string& id, ProgressMode mode);

/// Whether a job view's state is final.
bool job_finished(const nlohmann::json& job);

/// Prints `pbgi: job ID STATE: MESSAGE` for a job that did not complete; returns 1.
int report_unfinished(const nlohmann::json& job);

/// Downloads the finished job's output in `output`'s format (.exr or .png) to `output`.
void download_output(PbgidClient& http, const std::string& id, const std::string& output);

}  // namespace pbgi
