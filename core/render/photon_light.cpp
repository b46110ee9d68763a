#include "render/photon_light.h"

#include <cmath>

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
    const PhotonMap map =
        trace_photons(prepared.scene(), prepared.tracer(), options, &trace, progress);
    stats.timings_ms["photon_trace"] = t.ms();

    t = Timer();
    double area = 0.0;
    for (float a : cloud.areas) area += double(a);
    const double spacing = cloud.size() ? std::sqrt(area / double(cloud.size())) : 0.0;
    const PhotonDensity density(map);
    DensityOptions estimate;
    estimate.k = settings.photon_k;
    estimate.max_radius = float(settings.photon_radius * spacing);
    std::vector<Color> out(cloud.size(), Color(0.0f));
    parallel_for(int64_t(cloud.size()), 256, [&](int64_t b, int64_t e) {
        check_canceled(progress);
        for (int64_t i = b; i < e; ++i) {
            const size_t k = size_t(i);
            if (!(max_component(cloud.albedo[k]) > 0.0f)) continue;
            out[k] = cloud.albedo[k] * kInvPi *
                     density.irradiance(cloud.positions[k], cloud.normals[k], estimate);
        }
    });
    stats.timings_ms["photon_density"] = t.ms();
    stats.counts["photons_emitted"] = double(trace.emitted);
    stats.counts["photons_stored"] = double(map.size());
    stats.counts["photon_rays"] = double(trace.rays);
    stats.counts["photon_map_bytes"] = double(map.bytes() + density.bytes());
    return out;
}

}  // namespace pbgi
