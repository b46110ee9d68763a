#pragma once
/// The API's JSON view of a job (GET /v1/jobs/{id}, lists, events): the stored row, plus the
/// live phase, progress and cache status while it runs.
#include "database.h"
#include "job_progress.h"
#include "util.h"

namespace pbgi::server {

/// The view of `row`. `running` is the job's progress while a worker runs it (null otherwise);
/// `live` holds what the run knows so far (its `cache`), folded into the result then.
Json job_view(const JobRow& row, const JobProgress* running, const Json& live);

/// Counts are whole numbers kept as doubles (RenderStats): as JSON integers (`59943`, not
/// `59943.0`). Applied when a job is recorded and to rows recorded before, in job_view.
Json counts_json(const Json& counts);

}  // namespace pbgi::server
