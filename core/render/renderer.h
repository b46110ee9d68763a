#pragma once
/// Renders an image of a prepared scene: camera rays, then at each primary hit
/// pixel = emitted + direct + indirect (PBGI gather, or the path tracer with method=pathtrace).
#include <memory>

#include "image/image.h"
#include "render/bake.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "render/stats.h"
#include "scene/scene.h"
#include "util/progress.h"

namespace pbgi {

/// One render request.
struct RenderJob {
    int width = 256, height = 256;
    Camera camera;
    RenderSettings settings;
    int64_t max_pixels = 64ll << 20;  ///< width x height x spp above this is refused
};

/// The image and what it cost.
struct RenderResult {
    Image image;
    RenderStats stats;
};

/// Renders `job`. For PBGI with bounces >= 1 it uses `baked` when given (it must come from
/// bake_point_cloud with the same bake_key), else bakes first. Throws Canceled, LimitExceeded,
/// InvalidSettings.
RenderResult render(const PreparedScene& scene, const RenderJob& job,
                    std::shared_ptr<const BakedCloud> baked = nullptr,
                    Progress* progress = nullptr);

/// Checks the job's size against its limits before any work; throws LimitExceeded.
void check_job_limits(const RenderJob& job);

}  // namespace pbgi
