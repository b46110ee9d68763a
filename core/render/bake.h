#pragma once
/// Step I as a whole: place surfels, light them directly, cluster them, and gather the cloud onto
/// itself for the extra bounces. Depends on the scene and bake_key(settings), never the camera.
#include <memory>

#include "octree/octree.h"
#include "pointcloud/point_cloud.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "render/stats.h"
#include "util/progress.h"

namespace pbgi {

/// A baked, clustered, lit point cloud ready for camera gathers. Immutable once built.
struct BakedCloud {
    PointCloud cloud;
    Octree octree;
    RenderStats stats;
    /// Bytes of the cloud and the octree.
    size_t bytes() const { return cloud.bytes() + octree.stats().bytes; }
};

/// Runs Step I (and the B-1 surfel bounces) for `settings`. Throws Canceled, LimitExceeded.
std::shared_ptr<const BakedCloud> bake_point_cloud(const PreparedScene& scene,
                                                   const RenderSettings& settings,
                                                   Progress* progress = nullptr);

/// GatherOptions and OctreeOptions from the settings.
struct GatherOptions;
GatherOptions gather_options(const RenderSettings& settings);

}  // namespace pbgi
