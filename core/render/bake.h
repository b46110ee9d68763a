#pragma once
/// Step I as a whole: place surfels, light them directly, cluster them, and gather the cloud onto
/// itself for the extra bounces. Depends on the scene and bake_key(settings), never the camera.
/// It runs in two stages so a relit scene reuses the first: the geometry stage (placement and the
/// octree's shape, independent of lights and emission, keyed by geometry_bake_key) and the
/// lighting stage (emission, direct light, area-light surfels, bounces, node radiance; keyed by
/// lighting_bake_key).
#include <memory>
#include <vector>

#include "octree/octree.h"
#include "pointcloud/glossy_radiance.h"
#include "pointcloud/point_cloud.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "render/stats.h"
#include "util/progress.h"

namespace pbgi {

/// A lit cloud and its octree at one bounce count.
struct CloudLevel {
    PointCloud cloud;
    Octree octree;
    /// Bytes of the cloud and the octree.
    size_t bytes() const { return cloud.bytes() + octree.stats().bytes; }
};

/// A baked, clustered, lit point cloud ready for camera gathers. Immutable once built.
struct BakedCloud {
    PointCloud cloud;
    Octree octree;
    RenderStats stats;
    /// The cloud one bounce back (B - 2 bounces of indirect light), kept where bounces >= 2 and
    /// the scene has a non-diffuse material: a traced specular ray is itself one bounce, so what
    /// its hit gathers must carry one less than `cloud` (B - 1). Null otherwise.
    std::shared_ptr<const CloudLevel> one_back;
    /// Bytes of the cloud and the octree (and the level one bounce back).
    size_t bytes() const {
        return cloud.bytes() + octree.stats().bytes + (one_back ? one_back->bytes() : 0);
    }
};

/// The lighting-independent half of Step I: surfels in Morton order (albedo set, emission and
/// reflected zero) and the octree's shape (nodes, bounds, cones; no radiance). Immutable once
/// built, shared by every lighting of the same geometry.
struct CloudGeometry {
    PointCloud cloud;
    Octree octree;
    std::vector<Vec2> uvs;  ///< per surfel: texture coordinate, where emission is evaluated
    /// Per surfel: its index before the Morton sort, which seeds its direct-light samples.
    std::vector<uint32_t> placement_index;
    RenderStats stats;   ///< placement and octree timings and counts
    GlossyStats glossy;  ///< which surfels are glossy (NDPBGI), before their lobes are fitted
    /// Bytes held.
    size_t bytes() const {
        return cloud.bytes() + octree.stats().bytes +
               cloud.size() * (sizeof(Vec2) + sizeof(uint32_t));
    }
};

/// The geometry stage for `settings` (surfel density, leaf size). Reports fractions 0..0.15 of
/// the bake to `progress`. Throws Canceled, LimitExceeded.
std::shared_ptr<const CloudGeometry> bake_geometry(const PreparedScene& scene,
                                                   const RenderSettings& settings,
                                                   Progress* progress = nullptr);

/// The lighting stage: copies `geometry` (baked from a scene with the same geometry bytes as
/// `scene`) and lights it with `scene`'s lights and emission. Reports fractions 0.15..1.
/// Throws Canceled.
std::shared_ptr<const BakedCloud> light_point_cloud(const PreparedScene& scene,
                                                    const CloudGeometry& geometry,
                                                    const RenderSettings& settings,
                                                    Progress* progress = nullptr);

/// Runs Step I (and the B-1 surfel bounces) for `settings`: bake_geometry then
/// light_point_cloud. Throws Canceled, LimitExceeded.
std::shared_ptr<const BakedCloud> bake_point_cloud(const PreparedScene& scene,
                                                   const RenderSettings& settings,
                                                   Progress* progress = nullptr);

/// GatherOptions and OctreeOptions from the settings.
struct GatherOptions;
GatherOptions gather_options(const RenderSettings& settings);

}  // namespace pbgi
