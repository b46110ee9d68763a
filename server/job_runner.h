#pragma once
/// Running one job: load its prepared scene, get or bake its point cloud, render, encode and
/// write the outputs with their digests. Knows nothing of the queue; the scheduler calls it on a
/// worker thread and records the row it returns.
#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "job_progress.h"
#include "job_request.h"
#include "metrics.h"
#include "scene_store.h"

namespace pbgi::server {

/// Why a canceled run stopped.
enum class StopReason {
    Request,   ///< a client canceled the job
    Shutdown,  ///< the daemon is stopping: not the job's fault, it stays queued
    Timeout,   ///< the watchdog (--max-job-seconds)
};

/// What a run tells the scheduler while it runs, and asks of it when canceled.
class RunObserver {
  public:
    virtual ~RunObserver() = default;
    /// The point cloud's cache status is known (shown in the job's view from now on).
    virtual void cache_known(const Json& cache) = 0;
    /// Why the job's progress was canceled.
    virtual StopReason stop_reason() = 0;
};

/// What runs need from the daemon.
struct JobRunner {
    const Config& config;
    SceneStore& scenes;
    CloudCache& clouds;
    Metrics& metrics;
    Database& db;  ///< the holds of content-addressed outputs (output_files.h)
    RequestLimits limits;

    /// Runs `row` (as recorded at its start: running, attempt counted) and returns it ended:
    /// completed with its outputs, failed or canceled with the error, or queued again with the
    /// attempt given back after a shutdown. Never throws.
    JobRow run(JobRow row, JobProgress& progress, RunObserver& observer) const;
};

}  // namespace pbgi::server
