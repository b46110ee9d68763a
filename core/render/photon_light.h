#pragma once
/// Step I's photon route (cloud_light=photons): the surfels' indirect radiance from a global
/// photon map instead of B - 1 surfel-onto-surfel gathers (Christensen 2008, sec. 7: PBGI as the
/// final gather of photon mapping). Photons follow paths of up to `bounces` hits
/// (render/photon_trace.h); each surfel's indirect irradiance is the density of the photons in its
/// plane and normal cone (render/photon_density.h), estimated at the bounce receivers
/// (render/bounce_receivers.h, photon_spacing apart) and interpolated, reflected by the diffuse
/// albedo. Direct light
/// stays the exact one light_point_cloud computes; the camera gather (Step II) is the final gather.
#include <vector>

#include "pointcloud/point_cloud.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "render/stats.h"
#include "util/progress.h"

namespace pbgi {

/// Per surfel of `cloud`: albedo / pi x the photon map's indirect irradiance (light that has
/// reflected 1 .. bounces - 1 times before reaching it); glossy surfels' diffuse part weighted by
/// the Fresnel terms (glossy_diffuse_indirect). photon_radius scales with the mean
/// surfel spacing, sqrt(mean surfel area). Adds photon counts and timings to `stats`. Bit-identical
/// for any thread count. Throws Canceled.
std::vector<Color> photon_indirect(const PreparedScene& scene, const PointCloud& cloud,
                                   const RenderSettings& settings, RenderStats& stats,
                                   Progress* progress = nullptr);

}  // namespace pbgi
