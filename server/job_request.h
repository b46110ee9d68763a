#pragma once
/// POST /v1/jobs and /v1/render requests: parsed, validated and normalized into one stored form,
/// so a job rerun after a restart is exactly the job that was accepted.
#include <string>
#include <utility>
#include <vector>

#include "render/renderer.h"
#include "util.h"

namespace pbgi::server {

/// Request limits (from the daemon's flags).
struct RequestLimits {
    int max_dimension = 8192;
    int64_t max_samples = 16ll << 20;  ///< width x height x spp
};

/// Parses a job body ({"scene", "camera", "width", "height", "settings", "outputs", "priority"})
/// into its normalized stored form. `scene_cameras` is the scene's camera count. Throws ApiError
/// 400 and InvalidSettings naming the field.
Json normalize_job_request(const Json& body, int scene_cameras, const RequestLimits& limits);

/// The query string of POST /v1/render as a job body; every key other than width, height,
/// camera, format and priority is a setting, parsed here to its typed value.
Json job_body_from_query(const std::vector<std::pair<std::string, std::string>>& params,
                         const std::string& scene_id);

/// The RenderJob for a stored request and its loaded scene.
RenderJob make_render_job(const Json& request, const Scene& scene, const RequestLimits& limits);

}  // namespace pbgi::server
