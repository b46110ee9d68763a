#include "render/photon_light.h"

#include <cmath>

#include "pointcloud/glossy_radiance.h"
#include "render/bounce_receivers.h"
#include "render/photon_density.h"
#include "render/photon_trace.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi {

std::vector<Color> photon_indirect(const PreparedScene& prepared, const PointCloud& cloud,
                                   const RenderSettings& settings, RenderStats& stats,
                                   Progress* progress) {
    Timer t;
    PhotonOptions options;
    options.photons = settings.photon_count;
    options.max_hits = settings.bounces;
    options.seed = settings.seed;
    PhotonTraceStats trace;
    const PhotonMap map = trace_photons(prepared.light_set(), options, &trace, progress);
    stats.timings_ms["photon_trace"] = t.ms();

    t = Timer();
    double area = 0.0;
    for (float a : cloud.areas) area += double(a);
    const double spacing = cloud.size() ? std::sqrt(area / double(cloud.size())) : 0.0;
    const PhotonDensity density(map, cloud.positions, cloud.normals, cloud.areas);
    DensityOptions estimate;
    estimate.k = settings.photon_k;
    estimate.max_radius = float(settings.photon_radius * spacing);
    estimate.min_radius = std::min(estimate.max_radius, float(3.0 * spacing));
    // Estimates at receivers photon_spacing apart, interpolated on the same surface as the
    // gather route's bounces are: indirect light is smooth, and at one per surfel the estimates
    // are most of the route's cost. An estimate costs far less than a gather, so the receivers
    // are denser than bounce_spacing's (cornell, final: relMSE 1.72e-4 at 6, 1.59e-4 at 3,
    // 1.58e-4 at 1).
    const BounceReceivers receivers = BounceReceivers::plan(cloud, settings.photon_spacing);
    const std::vector<uint32_t>& at = receivers.receivers();
    std::vector<Color> at_receivers(at.size(), Color(0.0f)), at_receivers5(at.size(), Color(0.0f));
    parallel_for(int64_t(at.size()), 64, [&](int64_t b, int64_t e) {
        check_canceled(progress);
        for (int64_t r = b; r < e; ++r) {
            const size_t k = at[size_t(r)];
            at_receivers[size_t(r)] = density.irradiance(cloud.positions[k], cloud.normals[k],
                                                         estimate, &at_receivers5[size_t(r)]);
        }
    });
    std::vector<Color> e, out;
    receivers.interpolate(at_receivers, e);
    out.resize(e.size());
    for (size_t i = 0; i < cloud.size(); ++i) out[i] = cloud.albedo[i] * kInvPi * e[i];
    if (cloud.has_glossy()) {
        std::vector<Color> e5;
        receivers.interpolate(at_receivers5, e5);
        glossy_diffuse_indirect(prepared.scene(), cloud, e, e5, out);
    }
    stats.timings_ms["photon_density"] = t.ms();
    stats.counts["photon_estimates"] = double(at.size());
    stats.counts["photons_emitted"] = double(trace.emitted);
    stats.counts["photons_stored"] = double(map.size());
    stats.counts["photon_rays"] = double(trace.rays);
    stats.counts["photon_map_bytes"] = double(map.bytes() + density.bytes());
    return out;
}

}  // namespace pbgi
