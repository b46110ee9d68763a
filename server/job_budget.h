#pragma once
/// What one job will cost, estimated from its settings and its scene before it is accepted, so
/// that no single request can take hours of CPU or gigabytes of memory (--max-job-work,
/// --max-job-memory). The model counts work units of about one ray or one microbuffer texel:
///   D = direct_samples x emissive triangles + punctual lights    shadow rays per shading point
///   G = 6 microbuffer_res^2 + 4 (4 pi / max_solid_angle)         texels and cut nodes per gather
///   bake   = N (8 + D + log2 N) + (bounces - 1) N / bounce_spacing^2 G      (N surfels)
///   camera = S (1 + D) + S / gather_spacing^2 G                  (S = width x height x spp)
///   path tracing: camera = S (bounces + 1)(1 + D), no bake
///   memory = 200 B per triangle + 200 B per surfel + 100 B per pixel
/// It is an order-of-magnitude guard, not a timer; the wall-clock limit (--max-job-seconds)
/// catches what it misses.
#include <cstdint>
#include <string>

#include "render/settings.h"
#include "util.h"

namespace pbgi::server {

/// The scene figures the estimate needs (from its stored description, SceneStore::describe).
struct SceneSize {
    int64_t triangles = 0;
    int64_t emitters = 0;      ///< emissive triangles
    int64_t lights = 0;        ///< punctual lights
    double bounds_area = 0.0;  ///< surface area of the bounding box (surfel_spacing's count)
};

/// SceneSize from a scene's description JSON.
SceneSize scene_size(const Json& info);

/// The estimated cost of one job.
struct JobEstimate {
    double bake_work = 0.0;    ///< Step I (0 when no point cloud is needed)
    double camera_work = 0.0;  ///< Step II: camera rays, direct light, gathers
    double memory_bytes = 0.0;
    double surfels = 0.0;  ///< the surfel count the bake aims for
    double work() const { return bake_work + camera_work; }
};

JobEstimate estimate_job(const RenderSettings& s, int width, int height, const SceneSize& scene);

/// {"work", "bake_work", "camera_work", "memory_bytes", "surfels"}, integers.
Json estimate_json(const JobEstimate& e);

/// The daemon's per-job limits; 0 = none.
struct JobBudget {
    double max_work = 0.0;
    double max_memory = 0.0;
};

/// Estimates the job and checks it against `budget`. Throws ApiError 422 `limit_exceeded` whose
/// `where` is the setting to lower (the one whose lowering to its default saves the most:
/// surfel_count, bounces, direct_samples, spp, width for the image size, microbuffer_res), or
/// `scene` when no setting would help. Returns the estimate.
JobEstimate check_job_budget(const RenderSettings& s, int width, int height, const SceneSize& scene,
                             const JobBudget& budget);

}  // namespace pbgi::server
