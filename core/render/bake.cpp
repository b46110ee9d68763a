#include "render/bake.h"

#include <atomic>

#include "gather/gather.h"
#include "pointcloud/glossy_radiance.h"
#include "render/glossy_bounce.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi {

GatherOptions gather_options(const RenderSettings& s) {
    GatherOptions g;
    g.max_solid_angle = float(s.max_solid_angle);
    g.microbuffer_res = s.microbuffer_res;
    return g;
}

namespace {

// Gathers onto every surfel: out[i] = albedo/pi x irradiance from the octree's current radiance.
void gather_onto_surfels(const BakedCloud& baked, const GatherOptions& options,
                         std::vector<Color>& out, GatherStats& stats, Progress* progress) {
    const PointCloud& cloud = baked.cloud;
    const int64_t n = int64_t(cloud.size());
    const int64_t chunk = 512;
    const int64_t chunks = (n + chunk - 1) / chunk;
    std::vector<GatherStats> per_chunk(static_cast<size_t>(chunks));
    out.resize(size_t(n));
    parallel_for(chunks, 1, [&](int64_t cb, int64_t ce) {
        Gatherer gatherer(baked.octree, cloud, options);
        for (int64_t c = cb; c < ce; ++c) {
            check_canceled(progress);
            for (int64_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i) {
                Color e = gatherer.irradiance(cloud.positions[size_t(i)], cloud.normals[size_t(i)],
                                              &per_chunk[size_t(c)]);
                out[size_t(i)] = cloud.albedo[size_t(i)] * kInvPi * e;
            }
        }
    });
    for (const GatherStats& s : per_chunk) stats.add(s);
}

}  // namespace

std::shared_ptr<const BakedCloud> bake_point_cloud(const PreparedScene& prepared,
                                                   const RenderSettings& settings,
                                                   Progress* progress) {
    const Scene& scene = prepared.scene();
    auto baked = std::make_shared<BakedCloud>();
    RenderStats& stats = baked->stats;
    const bool area_as_surfels = settings.area_lights == AreaLightMode::Surfels;

    Timer t;
    PlacementOptions placement;
    placement.spacing = settings.surfel_spacing;
    placement.target_count =
        settings.surfel_count > 0 ? settings.surfel_count : RenderSettings::kDefaultSurfels;
    baked->cloud = place_surfels(scene, placement);
    PointCloud& cloud = baked->cloud;
    stats.timings_ms["surfel_placement"] = t.ms();
    stats.counts["surfels"] = double(cloud.size());
    stats.counts["surfel_spacing"] = resolve_spacing(scene, placement);
    stats.counts["bytes_per_surfel"] = double(PointCloud::kBytesPerSurfel);
    check_canceled(progress);
    const GlossyOptions glossy_options{settings.nondiffuse == NonDiffuseMode::Black,
                                       settings.vmf_lobes, 4, settings.seed};
    GlossyStats glossy = mark_glossy_surfels(scene, glossy_options, cloud);

    // Direct light at every surfel, with the same code camera points use.
    t = Timer();
    DirectOptions direct;
    direct.samples = settings.direct_samples;
    direct.area_lights = !area_as_surfels;
    std::vector<Color> direct_reflected(cloud.size());
    parallel_for(int64_t(cloud.size()), 256, [&](int64_t b, int64_t e) {
        check_canceled(progress);
        for (int64_t i = b; i < e; ++i) {
            size_t k = size_t(i);
            Color irr = prepared.lights().irradiance(cloud.positions[k], cloud.normals[k], direct,
                                                     uint32_t(k) ^ settings.seed * 0x9E3779B9u);
            direct_reflected[k] = cloud.albedo[k] * kInvPi * irr;
        }
    });
    stats.timings_ms["surfel_direct"] = t.ms();
    t = Timer();
    fit_glossy_lobes(scene, prepared.tracer(), glossy_options, !area_as_surfels, cloud, glossy);
    if (glossy.surfels > 0) stats.timings_ms["glossy_fit"] = t.ms();

    t = Timer();
    OctreeOptions tree_options;
    tree_options.leaf_size = settings.leaf_size;
    tree_options.cluster_sh = settings.cluster_sh;
    tree_options.sh_tolerance = float(settings.sh_tolerance);
    tree_options.max_lobes = settings.vmf_lobes;
    // The octree reorders the cloud: carry the direct term along through the triangle-free
    // reflected array, then read it back.
    cloud.reflected = direct_reflected;
    baked->octree = Octree::build(cloud, tree_options, false);
    direct_reflected = cloud.reflected;
    stats.timings_ms["octree_build"] = t.ms();

    const GatherOptions gopt = gather_options(settings);
    GatherStats gstats;
    std::vector<Color> gathered;
    if (area_as_surfels && settings.bounces >= 1 && prepared.lights().has_area_lights()) {
        // Area lights as surfels: their direct light on the cloud is itself a gather of emission.
        t = Timer();
        std::fill(cloud.reflected.begin(), cloud.reflected.end(), Color(0.0f));
        baked->octree.update_radiance(cloud, true);
        gather_onto_surfels(*baked, gopt, gathered, gstats, progress);
        for (size_t i = 0; i < cloud.size(); ++i) direct_reflected[i] += gathered[i];
        cloud.reflected = direct_reflected;
        stats.timings_ms["surfel_area_lights"] = t.ms();
    }
    baked->octree.update_radiance(cloud, false);
    const DirectLobes direct_lobes{cloud.lobe_offset, cloud.lobes};
    for (int b = 1; b < settings.bounces; ++b) {
        t = Timer();
        gather_onto_surfels(*baked, gopt, gathered, gstats, progress);
        refit_glossy_lobes(scene, baked->octree, gopt, direct_lobes, settings.vmf_lobes, cloud,
                           progress);
        for (size_t i = 0; i < cloud.size(); ++i)
            cloud.reflected[i] = direct_reflected[i] + gathered[i];
        baked->octree.update_radiance(cloud, false);
        stats.timings_ms["bounce_" + std::to_string(b)] = t.ms();
    }
    // Camera gathers see emitters as surfels only when area lights are not sampled.
    if (area_as_surfels) baked->octree.update_radiance(cloud, true);

    const OctreeStats& os = baked->octree.stats();
    stats.counts["octree_nodes"] = double(os.nodes);
    stats.counts["octree_leaves"] = double(os.leaves);
    stats.counts["octree_depth"] = double(os.depth);
    stats.counts["nodes_disk"] = double(os.disk_nodes);
    stats.counts["nodes_sh_area"] = double(os.sh_area_nodes);
    stats.counts["nodes_sh_power"] = double(os.sh_power_nodes);
    stats.counts["nodes_with_sh"] = double(os.sh_area_nodes + os.sh_power_nodes);
    stats.counts["cloud_bytes"] = double(cloud.bytes());
    stats.counts["octree_bytes"] = double(os.bytes);
    add_glossy_counts(glossy, cloud, stats.counts);
    if (!baked->octree.node_lobes.empty()) {
        stats.counts["nodes_lobes"] = double(os.lobe_nodes);
        stats.counts["nodes_lobe_sh_fallback"] = double(os.lobe_sh_fallbacks);
        stats.counts["octree_lobe_bytes"] = double(os.lobe_bytes);
    }
    if (gstats.gathers > 0) stats.counts["surfel_gathers"] = double(gstats.gathers);
    return baked;
}

}  // namespace pbgi
