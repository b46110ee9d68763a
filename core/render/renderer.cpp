#include "render/renderer.h"

#include <atomic>
#include <cmath>

#include "gather/gather.h"
#include "material/bsdf.h"
#include "render/camera.h"
#include "render/glossy_shading.h"
#include "render/path_tracer.h"
#include "render/pixel_output.h"
#include "render/sampling.h"
#include "render/screen_irradiance.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi {
namespace {

constexpr int kTile = 32;

}  // namespace

void check_job_limits(const RenderJob& job) {
    if (job.width < 1 || job.height < 1 || job.width > 65536 || job.height > 65536)
        throw InvalidSettings("width", "image size " + std::to_string(job.width) + "x" +
                                           std::to_string(job.height) + " outside 1..65536");
    const int64_t samples = int64_t(job.width) * job.height * job.settings.spp;
    if (samples > job.max_pixels)
        throw LimitExceeded("width", "width x height x spp = " + std::to_string(samples) +
                                         " exceeds the limit of " + std::to_string(job.max_pixels) +
                                         " samples");
}

RenderResult render(const PreparedScene& prepared, const RenderJob& job,
                    std::shared_ptr<const BakedCloud> baked, Progress* progress) {
    check_job_limits(job);
    const RenderSettings& settings = job.settings;
    RenderResult result;
    Timer total;
    if (settings.method == RenderMethod::PathTrace) {
        result = render_path_traced(prepared, job, progress);
        result.stats.timings_ms["total"] = total.ms();
        return result;
    }

    const bool gather = needs_point_cloud(settings);
    if (gather && !baked) {
        if (progress) progress->phase("baking");
        Timer t;
        baked = bake_point_cloud(prepared, settings, progress);
        result.stats.timings_ms["bake"] = t.ms();
    }
    if (baked) result.stats.merge(baked->stats);
    if (progress) progress->phase("gathering");

    const Scene& scene = prepared.scene();
    const RayTracer& tracer = prepared.tracer();
    const DirectLighting& lights = prepared.lights();
    DirectOptions direct;
    direct.samples = settings.direct_samples;
    direct.area_lights = !(gather && settings.area_lights == AreaLightMode::Surfels);
    const GatherOptions gopt = gather_options(settings);
    const CameraRays camera(job.camera, job.width, job.height);

    Image& image = result.image;
    image = Image(job.width, job.height);
    PixelOutput output(image, settings.aovs);

    const int tiles_x = (job.width + kTile - 1) / kTile;
    const int tiles_y = (job.height + kTile - 1) / kTile;
    const int64_t tiles = int64_t(tiles_x) * tiles_y;
    std::vector<GatherStats> tile_stats(static_cast<size_t>(tiles));
    std::vector<int64_t> tile_direct_gathers(static_cast<size_t>(tiles), 0);
    std::atomic<int64_t> done{0};
    Timer t;
    parallel_for(tiles, 1, [&](int64_t tb, int64_t te) {
        std::unique_ptr<Gatherer> gatherer;
        if (gather) gatherer = std::make_unique<Gatherer>(baked->octree, baked->cloud, gopt);
        const GlossyShading glossy{
            scene,           tracer,         lights,
            direct,          gatherer.get(), kSmoothAlphaPerRes / float(gopt.microbuffer_res),
            settings.bounces};
        ScreenIrradiance cache(settings.gather_spacing);
        PixelGathers own;  // this pixel's own gathers, where the anchors failed it
        const bool cached = gather && settings.gather_spacing > 1;
        for (int64_t tile = tb; tile < te; ++tile) {
            check_canceled(progress);
            const int x0 = int(tile % tiles_x) * kTile, y0 = int(tile / tiles_x) * kTile;
            if (cached)
                cache.build(x0, y0, std::min(x0 + kTile, job.width),
                            std::min(y0 + kTile, job.height), job.width, job.height, camera, tracer,
                            *gatherer, &tile_stats[size_t(tile)]);
            for (int y = y0; y < std::min(y0 + kTile, job.height); ++y) {
                for (int x = x0; x < std::min(x0 + kTile, job.width); ++x) {
                    const uint32_t pixel_id = uint32_t(y) * uint32_t(job.width) + uint32_t(x);
                    PixelSum sum;
                    own.clear();
                    for (int s = 0; s < settings.spp; ++s) {
                        const uint32_t stream = camera_stream(pixel_id, settings.seed, s);
                        Vec2 off = stratified_pixel_sample(s, settings.spp, stream);
                        Ray ray = camera.generate(float(x) + off.x, float(y) + off.y);
                        SurfaceHit hit;
                        if (!tracer.intersect(ray, hit)) continue;
                        SurfaceSample m = evaluate_material(scene, hit.triangle, hit.uv);
                        const Vec3 n = hit.shading_normal;
                        Color emitted = (hit.front_face || m.double_sided) ? m.emission : Color(0);
                        const Bsdf bsdf(m);
                        if (!bsdf.lambert_only()) {
                            // Glossy: view-dependent, so gathered here, never interpolated.
                            Color l_direct, l_indirect;
                            const int64_t before = tile_stats[size_t(tile)].gathers;
                            glossy.shade(hit, -ray.direction, bsdf, stream,
                                         &tile_stats[size_t(tile)], l_direct, l_indirect);
                            if (tile_stats[size_t(tile)].gathers > before)
                                ++tile_direct_gathers[size_t(tile)];
                            sum.add(emitted, l_direct, l_indirect, m.albedo, n, hit.t);
                            continue;
                        }
                        Color e_direct = lights.irradiance(hit.position, n, direct, stream);
                        Color e_indirect(0.0f);
                        const Vec2 film(float(x) + off.x, float(y) + off.y);
                        if (gatherer && !(cached && cache.lookup(film, hit.position, n, hit.t,
                                                                 camera, e_indirect))) {
                            const float reach = PixelGathers::reach(camera.footprint(hit.t),
                                                                    glm::dot(n, ray.direction));
                            if (!(cached && own.find(hit.position, n, reach, e_indirect))) {
                                e_indirect = gatherer->irradiance(hit.position, n,
                                                                  &tile_stats[size_t(tile)]);
                                ++tile_direct_gathers[size_t(tile)];
                                if (cached) own.add(hit.position, n, e_indirect);
                            }
                        }
                        sum.add(emitted, m.albedo * kInvPi * e_direct,
                                m.albedo * kInvPi * e_indirect, m.albedo, n, hit.t);
                    }
                    output.store(size_t(pixel_id), sum, settings.spp);
                }
            }
            if (progress) progress->fraction(double(++done) / double(tiles));
        }
    });
    result.stats.timings_ms["gather"] = t.ms();
    GatherStats gs;
    for (const GatherStats& s : tile_stats) gs.add(s);
    if (gs.gathers > 0) {
        result.stats.counts["camera_gathers"] = double(gs.gathers);
        int64_t own = 0;
        for (int64_t g : tile_direct_gathers) own += g;
        result.stats.counts["samples_gathered_directly"] = double(own);
        result.stats.counts["mean_nodes_visited"] = double(gs.nodes_visited) / double(gs.gathers);
        result.stats.counts["mean_clusters_splatted"] =
            double(gs.clusters_splatted) / double(gs.gathers);
        result.stats.counts["mean_surfels_splatted"] =
            double(gs.surfels_splatted) / double(gs.gathers);
        result.stats.counts["mean_near_field_exact"] =
            double(gs.near_field_exact) / double(gs.gathers);
    }
    result.stats.timings_ms["total"] = total.ms();
    return result;
}

}  // namespace pbgi
