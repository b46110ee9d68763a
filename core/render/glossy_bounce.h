#pragma once
/// NDPBGI after each surfel bounce (bounces >= 2): a glossy surfel reflects the indirect light its
/// own gather sees too, so its lobes are refitted to its direct light plus the microbuffer's
/// pixels as incident directions (Daemen 2014: the HRA of the light a surfel reflects).
#include <vector>

#include "gather/gather.h"
#include "math/vmf.h"
#include "pointcloud/point_cloud.h"
#include "scene/scene.h"
#include "util/progress.h"

namespace pbgi {

/// The glossy surfels' lobes from direct light, kept while bounces replace cloud.lobes.
struct DirectLobes {
    std::vector<uint32_t> offset;
    std::vector<VmfLobe> lobes;
};

/// Sets cloud.lobes = direct lobes + lobes fitted to what each glossy surfel gathers from
/// `octree` (its current radiance), merged to `max_lobes`. Call before the bounce changes
/// cloud.reflected, so leaves and clusters agree. Returns the gathers made (0 without glossy).
int64_t refit_glossy_lobes(const Scene& scene, const Octree& octree, const GatherOptions& options,
                           const DirectLobes& direct, int max_lobes, PointCloud& cloud,
                           Progress* progress);

}  // namespace pbgi
