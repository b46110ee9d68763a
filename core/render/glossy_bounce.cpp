#include "render/glossy_bounce.h"

#include <algorithm>

#include "pointcloud/glossy_radiance.h"
#include "util/parallel.h"

namespace pbgi {

int64_t refit_glossy_lobes(const Scene& scene, const Octree& octree, const GatherOptions& options,
                           const DirectLobes& direct, int max_lobes, PointCloud& cloud,
                           Progress* progress) {
    const size_t ng = cloud.glossy.size();
    if (ng == 0) return 0;
    const size_t k = size_t(std::max(1, max_lobes));
    // Brightest pixels kept as lobes of their own; the rest fold into one.
    constexpr int kKeepPixels = 8;
    std::vector<VmfLobe> slots(ng * k);
    std::vector<uint8_t> counts(ng, 0);
    parallel_for(int64_t(ng), 32, [&](int64_t b, int64_t e) {
        Gatherer gatherer(octree, cloud, options);
        std::vector<IncidentLight> pixels;
        std::vector<VmfLobe> lobes;
        for (int64_t gi = b; gi < e; ++gi) {
            check_canceled(progress);
            const size_t g = size_t(gi);
            const uint32_t i = cloud.glossy[g];
            gatherer.irradiance(cloud.positions[i], cloud.normals[i]);
            const Microbuffer& mb = gatherer.microbuffer();
            const MicrobufferLayout& layout = mb.layout();
            pixels.clear();
            for (int px = 0; px < layout.pixel_count; ++px) {
                const Vec3& d = layout.direction[size_t(px)];
                const Color l = mb.radiance(px);
                if (d.z > 0.0f && max_component(l) > 0.0f)
                    pixels.push_back({d, l * layout.solid_angle[size_t(px)]});
            }
            // The lobes are fitted in the gather's local frame; stored in world space.
            const Frame frame = Frame::from_normal(cloud.normals[i]);
            lobes.clear();
            fit_incident_lobes(glossy_specular(scene, cloud, i), pixels, kKeepPixels, lobes);
            for (VmfLobe& l : lobes) l.mean = glm::normalize(frame.to_world(l.mean));
            lobes.insert(lobes.end(), direct.lobes.begin() + direct.offset[g],
                         direct.lobes.begin() + direct.offset[g + 1]);
            vmf_reduce(lobes, int(k));
            std::copy(lobes.begin(), lobes.end(), slots.begin() + std::ptrdiff_t(g * k));
            counts[g] = uint8_t(lobes.size());
        }
    });
    cloud.lobes.clear();
    for (size_t g = 0; g < ng; ++g) {
        cloud.lobes.insert(cloud.lobes.end(), slots.begin() + std::ptrdiff_t(g * k),
                           slots.begin() + std::ptrdiff_t(g * k + counts[g]));
        cloud.lobe_offset[g + 1] = uint32_t(cloud.lobes.size());
    }
    return int64_t(ng);
}

}  // namespace pbgi
