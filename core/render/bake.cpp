#include "render/bake.h"

#include <atomic>

#include "gather/gather.h"
#include "material/bsdf.h"
#include "pointcloud/glossy_radiance.h"
#include "render/bounce_receivers.h"
#include "render/glossy_bounce.h"
#include "render/photon_light.h"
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

GlossyOptions glossy_options(const RenderSettings& s) {
    return GlossyOptions{s.nondiffuse == NonDiffuseMode::Black, s.vmf_lobes, 4, s.seed};
}

// Where each stage ends, as a fraction of the whole bake (the host's "baking" phase). The
// geometry stage is cheap next to lighting; the gathers share what the direct light leaves.
constexpr double kPlacedFraction = 0.10, kGeometryFraction = 0.15, kDirectFraction = 0.45;
// Receivers per gather work item (progress and cancel granularity).
constexpr int64_t kGatherChunk = 512;

// One stage's items counted into its slice [lo, hi] of the bake's progress. Thread-safe; the
// host keeps the reported fraction monotonic when chunks finish out of order.
class StageProgress {
  public:
    StageProgress(Progress* p, double lo, double hi, int64_t total)
        : p_(p), lo_(lo), hi_(hi), total_(std::max<int64_t>(1, total)) {
        if (p_) p_->fraction(lo_);
    }
    void add(int64_t n) {
        if (!p_) return;
        const int64_t d = done_.fetch_add(n) + n;
        p_->fraction(lo_ + (hi_ - lo_) * std::min(1.0, double(d) / double(total_)));
    }

  private:
    Progress* p_;
    double lo_, hi_;
    int64_t total_;
    std::atomic<int64_t> done_{0};
};

// Gathers at the surfels `at` (all when null): out[k] = irradiance at surfel at[k] from the
// octree's current radiance.
// With `schlick`, also each gather's Schlick moment.
void gather_irradiance(const BakedCloud& baked, const GatherOptions& options,
                       const std::vector<uint32_t>* at, std::vector<Color>& out, GatherStats& stats,
                       Progress* progress, StageProgress& stage,
                       std::vector<Color>* schlick = nullptr) {
    const PointCloud& cloud = baked.cloud;
    const int64_t n = at ? int64_t(at->size()) : int64_t(cloud.size());
    const int64_t chunks = (n + kGatherChunk - 1) / kGatherChunk;
    std::vector<GatherStats> per_chunk(static_cast<size_t>(chunks));
    out.resize(size_t(n));
    if (schlick) schlick->resize(size_t(n));
    parallel_for(chunks, 1, [&](int64_t cb, int64_t ce) {
        Gatherer gatherer(baked.octree, cloud, options);
        std::vector<GatherReceiver> batch;
        for (int64_t c = cb; c < ce; ++c) {
            check_canceled(progress);
            // One chunk of (Morton-ordered) surfels is one batch of the gather interface.
            const int64_t begin = c * kGatherChunk, end = std::min(n, (c + 1) * kGatherChunk);
            batch.clear();
            for (int64_t k = begin; k < end; ++k) {
                const size_t i = at ? (*at)[size_t(k)] : size_t(k);
                batch.push_back({cloud.positions[i], cloud.normals[i]});
            }
            gatherer.irradiance(batch.data(), batch.size(), out.data() + begin,
                                &per_chunk[size_t(c)], schlick ? schlick->data() + begin : nullptr);
            stage.add(1);
        }
    });
    for (const GatherStats& s : per_chunk) stats.add(s);
}

// Turns irradiance at every surfel into reflected radiance, albedo/pi x E, in place.
void reflect(const PointCloud& cloud, std::vector<Color>& e) {
    for (size_t i = 0; i < cloud.size(); ++i) e[i] = cloud.albedo[i] * kInvPi * e[i];
}

}  // namespace

std::shared_ptr<const CloudGeometry> bake_geometry(const PreparedScene& prepared,
                                                   const RenderSettings& settings,
                                                   Progress* progress) {
    const Scene& scene = prepared.scene();
    auto geometry = std::make_shared<CloudGeometry>();
    RenderStats& stats = geometry->stats;
    if (progress) progress->fraction(0.0);

    Timer t;
    PlacementOptions placement;
    placement.spacing = settings.surfel_spacing;
    placement.group_small = settings.group_small_triangles;
    placement.target_count =
        settings.surfel_count > 0 ? settings.surfel_count : RenderSettings::kDefaultSurfels;
    std::vector<Vec2> uvs;
    PointCloud& cloud = geometry->cloud;
    cloud = place_surfels(scene, placement, &uvs);
    stats.timings_ms["surfel_placement"] = t.ms();
    stats.counts["surfels"] = double(cloud.size());
    stats.counts["surfel_spacing"] = resolve_spacing(scene, placement);
    stats.counts["bytes_per_surfel"] = double(PointCloud::kBytesPerSurfel);
    // Emission belongs to the lighting stage: the geometry must not depend on it.
    std::fill(cloud.emission.begin(), cloud.emission.end(), Color(0.0f));
    if (progress) progress->fraction(kPlacedFraction);
    check_canceled(progress);
    // Which surfels are glossy depends on materials only (NDPBGI); their lobes are lighting.
    geometry->glossy = mark_glossy_surfels(scene, glossy_options(settings), cloud);

    t = Timer();
    OctreeOptions tree_options;
    tree_options.leaf_size = settings.leaf_size;
    tree_options.cluster_sh = false;  // the shape only; the lighting stage sets the SH options
    tree_options.max_lobes = settings.vmf_lobes;
    // The octree reorders the cloud; carry each surfel's placement index through the triangle
    // array (which the build does not read) to reorder uvs and keep the per-surfel seeds.
    std::vector<uint32_t> triangles = cloud.triangle;
    for (size_t i = 0; i < cloud.size(); ++i) cloud.triangle[i] = uint32_t(i);
    geometry->octree = Octree::build(cloud, tree_options, false);
    geometry->placement_index.swap(cloud.triangle);
    const std::vector<uint32_t>& order = geometry->placement_index;
    cloud.triangle.resize(order.size());
    geometry->uvs.resize(order.size());
    for (size_t i = 0; i < order.size(); ++i) {
        cloud.triangle[i] = triangles[order[i]];
        geometry->uvs[i] = uvs[order[i]];
    }
    stats.timings_ms["octree_build"] = t.ms();
    if (progress) progress->fraction(kGeometryFraction);
    return geometry;
}

std::shared_ptr<const BakedCloud> light_point_cloud(const PreparedScene& prepared,
                                                    const CloudGeometry& geometry,
                                                    const RenderSettings& settings,
                                                    Progress* progress) {
    const Scene& scene = prepared.scene();
    auto baked = std::make_shared<BakedCloud>();
    RenderStats& stats = baked->stats;
    stats = geometry.stats;
    baked->cloud = geometry.cloud;
    baked->octree = geometry.octree;
    baked->octree.set_sh_options(settings.cluster_sh, float(settings.sh_tolerance));
    PointCloud& cloud = baked->cloud;
    const bool area_as_surfels = settings.area_lights == AreaLightMode::Surfels;
    const bool area_gather =
        area_as_surfels && settings.bounces >= 1 && prepared.lights().has_area_lights();
    const int gathers = (area_gather ? 1 : 0) + std::max(0, settings.bounces - 1);
    const double direct_end = gathers > 0 ? kDirectFraction : 1.0;
    const double per_gather = (1.0 - kDirectFraction) / std::max(1, gathers);
    const int64_t gather_chunks = (int64_t(cloud.size()) + kGatherChunk - 1) / kGatherChunk;
    double at = direct_end;

    // Emission, then direct light at every surfel, with the same code camera points use.
    Timer t;
    DirectOptions direct;
    direct.samples = settings.direct_samples;
    direct.area_lights = !area_as_surfels;
    std::vector<Color> direct_reflected(cloud.size());
    StageProgress direct_stage(progress, kGeometryFraction, direct_end, int64_t(cloud.size()));
    parallel_for(int64_t(cloud.size()), 256, [&](int64_t b, int64_t e) {
        check_canceled(progress);
        for (int64_t i = b; i < e; ++i) {
            size_t k = size_t(i);
            const uint32_t tri = cloud.triangle[k];
            if (scene.materials[scene.triangle_material[tri]].emits())
                cloud.emission[k] = evaluate_material(scene, tri, geometry.uvs[k]).emission;
            // Seeded by the placement index, so the samples do not depend on the sort.
            const uint32_t seed_index = geometry.placement_index[k];
            Color irr = prepared.lights().irradiance(cloud.positions[k], cloud.normals[k], direct,
                                                     seed_index ^ settings.seed * 0x9E3779B9u);
            direct_reflected[k] = cloud.albedo[k] * kInvPi * irr;
        }
        direct_stage.add(e - b);
    });
    // Glossy surfels with a diffuse part weight it by the Fresnel terms (glossy_radiance.h).
    glossy_diffuse_direct(
        scene, prepared.light_set(), prepared.lights(), direct, cloud,
        [&](uint32_t i) { return geometry.placement_index[i] ^ settings.seed * 0x9E3779B9u; },
        direct_reflected);
    stats.timings_ms["surfel_direct"] = t.ms();
    cloud.reflected = direct_reflected;
    GlossyStats glossy = geometry.glossy;
    t = Timer();
    fit_glossy_lobes(prepared.light_set(), glossy_options(settings), !area_as_surfels, cloud,
                     glossy);
    if (glossy.surfels > 0) stats.timings_ms["glossy_fit"] = t.ms();

    const GatherOptions gopt = gather_options(settings);
    GatherStats gstats;
    std::vector<Color> gathered;
    if (area_gather) {
        // Area lights as surfels: their direct light on the cloud is itself a gather of emission,
        // with shadows as sharp as the camera's, so at every surfel.
        t = Timer();
        StageProgress stage(progress, at, at + per_gather, gather_chunks);
        at += per_gather;
        std::fill(cloud.reflected.begin(), cloud.reflected.end(), Color(0.0f));
        baked->octree.update_radiance(cloud, true);
        gather_irradiance(*baked, gopt, nullptr, gathered, gstats, progress, stage);
        reflect(cloud, gathered);
        for (size_t i = 0; i < cloud.size(); ++i) direct_reflected[i] += gathered[i];
        cloud.reflected = direct_reflected;
        stats.timings_ms["surfel_area_lights"] = t.ms();
    }
    baked->octree.update_radiance(cloud, false);
    // The cloud one bounce back, for traced specular rays' hit gathers (BakedCloud::one_back).
    bool keep_one_back = false;
    for (const Material& m : scene.materials) keep_one_back |= is_nondiffuse(m);
    keep_one_back &= settings.bounces >= 2;
    auto snapshot_one_back = [&] {
        auto level = std::make_shared<CloudLevel>();
        level->cloud = cloud;
        level->octree = baked->octree;
        if (area_as_surfels) level->octree.update_radiance(level->cloud, true);
        baked->one_back = std::move(level);
    };
    // Bounces 2: the direct-lit cloud; above, each route keeps the level before its last bounce.
    if (keep_one_back && settings.bounces == 2) snapshot_one_back();
    if (bake_photons(settings)) {
        // The photon route: all the bounces from one photon map (render/photon_light.h).
        const std::vector<Color> indirect =
            photon_indirect(prepared, cloud, settings, stats, progress);
        if (settings.bounces > 1 && cloud.has_glossy()) {
            // Photons light the surfels' diffuse part only; glossy surfels' lobes take their
            // indirect light from one gather of the direct-lit cloud, as the gather route's first
            // bounce does (without it a metal floor reflected no indirect light: the glossy
            // scene's tall block, which sees the walls in it, was 29% short of its second
            // bounce). Before the radiance changes, so leaves and clusters agree.
            t = Timer();
            const DirectLobes direct_lobes{cloud.lobe_offset, cloud.lobes};
            gstats.gathers += refit_glossy_lobes(scene, baked->octree, gopt, direct_lobes,
                                                 settings.vmf_lobes, cloud, progress);
            stats.timings_ms["glossy_refit"] = t.ms();
        }
        if (keep_one_back && settings.bounces >= 3) {
            // B - 2 bounces from a photon map of one bounce less (the lobes keep their refit).
            t = Timer();
            RenderSettings back = settings;
            back.bounces = settings.bounces - 1;
            RenderStats back_stats;
            const std::vector<Color> back_indirect =
                photon_indirect(prepared, cloud, back, back_stats, progress);
            for (size_t i = 0; i < cloud.size(); ++i)
                cloud.reflected[i] = direct_reflected[i] + back_indirect[i];
            baked->octree.update_radiance(cloud, false);
            snapshot_one_back();
            stats.timings_ms["photon_one_back"] = t.ms();
        }
        for (size_t i = 0; i < cloud.size(); ++i)
            cloud.reflected[i] = direct_reflected[i] + indirect[i];
        baked->octree.update_radiance(cloud, false);
    } else if (settings.bounces > 1) {
        t = Timer();
        const BounceReceivers receivers = BounceReceivers::plan(cloud, settings.bounce_spacing);
        const bool all = receivers.receivers().size() == cloud.size();
        stats.timings_ms["bounce_receivers"] = t.ms();
        stats.counts["bounce_receivers"] = double(receivers.receivers().size());
        const DirectLobes direct_lobes{cloud.lobe_offset, cloud.lobes};
        const int64_t bounce_chunks =
            (int64_t(receivers.receivers().size()) + kGatherChunk - 1) / kGatherChunk;
        std::vector<Color> at_receivers, e5, at_receivers5;
        std::vector<Color>* moment = cloud.has_glossy() ? (all ? &e5 : &at_receivers5) : nullptr;
        for (int b = 1; b < settings.bounces; ++b) {
            t = Timer();
            if (keep_one_back && b == settings.bounces - 1 && b > 1) snapshot_one_back();
            StageProgress stage(progress, at, at + per_gather, bounce_chunks);
            at += per_gather;
            if (all) {
                gather_irradiance(*baked, gopt, nullptr, gathered, gstats, progress, stage, moment);
            } else {
                gather_irradiance(*baked, gopt, &receivers.receivers(), at_receivers, gstats,
                                  progress, stage, moment);
                receivers.interpolate(at_receivers, gathered);
                if (moment) receivers.interpolate(at_receivers5, e5);
            }
            const std::vector<Color> e = moment ? gathered : std::vector<Color>{};
            reflect(cloud, gathered);
            // Glossy surfels' diffuse part weights incident light by 1 - F (glossy_radiance.h).
            if (moment) glossy_diffuse_indirect(scene, cloud, e, e5, gathered);
            refit_glossy_lobes(scene, baked->octree, gopt, direct_lobes, settings.vmf_lobes, cloud,
                               progress);
            for (size_t i = 0; i < cloud.size(); ++i)
                cloud.reflected[i] = direct_reflected[i] + gathered[i];
            baked->octree.update_radiance(cloud, false);
            stats.timings_ms["bounce_" + std::to_string(b)] = t.ms();
        }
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
    if (progress) progress->fraction(1.0);
    return baked;
}

std::shared_ptr<const BakedCloud> bake_point_cloud(const PreparedScene& prepared,
                                                   const RenderSettings& settings,
                                                   Progress* progress) {
    auto geometry = bake_geometry(prepared, settings, progress);
    return light_point_cloud(prepared, *geometry, settings, progress);
}

}  // namespace pbgi
