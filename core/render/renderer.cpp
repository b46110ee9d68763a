#include "render/renderer.h"

#include <cmath>

#include "gather/gather.h"
#include "material/bsdf.h"
#include "math/sobol.h"
#include "render/adaptive_sampling.h"
#include "render/camera.h"
#include "render/glossy_shading.h"
#include "render/path_tracer.h"
#include "render/pixel_output.h"
#include "render/sampling.h"
#include "render/screen_irradiance.h"
#include "render/tile_driver.h"
#include "util/error.h"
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

    const TileGrid grid{job.width, job.height, kTile};
    const int64_t tiles = grid.count();
    std::vector<GatherStats> tile_stats(static_cast<size_t>(tiles));
    std::vector<AnchorStats> tile_anchor_stats(static_cast<size_t>(tiles));
    std::vector<int64_t> tile_direct_gathers(static_cast<size_t>(tiles), 0);
    std::vector<int64_t> tile_samples(static_cast<size_t>(tiles), 0);
    const AdaptiveSchedule schedule{settings.spp, settings.noise_threshold};
    Timer t;
    for_each_tile(grid, progress, [&](const TileRange& range) {
        std::unique_ptr<Gatherer> gatherer;
        if (gather) gatherer = std::make_unique<Gatherer>(baked->octree, baked->cloud, gopt);
        std::unique_ptr<Gatherer> hit_gatherer;
        if (gather && baked->one_back)
            hit_gatherer = std::make_unique<Gatherer>(
                baked->one_back->octree, baked->one_back->cloud, hit_gather_options(gopt));
        const GlossyShading glossy{scene,
                                   tracer,
                                   lights,
                                   direct,
                                   gatherer.get(),
                                   traced_alpha(gopt.microbuffer_res),
                                   settings.bounces,
                                   kSpecularRays,
                                   schedule.first_round(),
                                   hit_gatherer.get()};
        ScreenIrradiance cache(settings.gather_spacing, float(settings.gather_tolerance));
        const bool cached = gather && settings.gather_spacing > 1;
        // Per pixel of the tile: its sums and its variance (the gathers it made itself are
        // kept by the cache, for its neighbours too).
        struct PixelState {
            PixelSum sum;
            PixelVariance variance;
        };
        std::vector<PixelState> pixels;
        std::vector<uint8_t> unconverged, active;
        for (const Tile tile_at : range) {
            const size_t tile = size_t(tile_at.index);
            GatherStats* gstats = &tile_stats[tile];
            AnchorStats* astats = &tile_anchor_stats[tile];
            const int x0 = tile_at.x0, y0 = tile_at.y0, x1 = tile_at.x1, y1 = tile_at.y1;
            const int tw = x1 - x0, th = y1 - y0;
            if (cached) cache.begin_tile(x0, y0, x1, y1, job.width, job.height);
            pixels.assign(size_t(tw) * size_t(th), PixelState{});

            // One camera sample s of pixel (x, y): a primary ray, its direct light from the
            // pixel's Sobol sequence, and indirect light from the anchors where they serve it.
            auto sample = [&](int x, int y, int s, PixelState& px) {
                const uint32_t pixel_id = uint32_t(y) * uint32_t(job.width) + uint32_t(x);
                const uint32_t stream = camera_stream(pixel_id, settings.seed, s);
                const uint32_t sequence = pixel_sequence(pixel_id, settings.seed);
                const Vec2 off =
                    settings.spp == 1 ? Vec2(0.5f) : sobol_2d(uint32_t(s), sequence, kSobolFilm);
                const Ray ray = camera.generate(float(x) + off.x, float(y) + off.y);
                SurfaceHit hit;
                if (!tracer.intersect(ray, hit)) {
                    px.variance.add(0.0);
                    return;
                }
                const SurfaceSample m = evaluate_material(scene, hit.triangle, hit.uv);
                const Vec3 n = hit.shading_normal;
                const Color emitted = (hit.front_face || m.double_sided) ? m.emission : Color(0);
                const Bsdf bsdf(m);
                const Vec2 film(float(x) + off.x, float(y) + off.y);
                const float view_cos = glm::dot(n, ray.direction);
                // Indirect irradiance at the hit (and, with e5, its Schlick moment): from the
                // anchors where they serve it, else its pixel's or a neighbour's own gathers, else
                // a new gather.
                auto indirect = [&](Color& e, Color* e5) {
                    if (cached && cache.lookup(film, hit.position, n, hit.t, camera, tracer,
                                               *gatherer, gstats, astats, e, e5))
                        return;
                    const float reach = PixelGathers::reach(camera.footprint(hit.t), view_cos);
                    if (cached && cache.find_own(x, y, hit.position, n, reach, e, e5)) return;
                    e = gatherer->irradiance(hit.position, n, gstats);
                    const Color moment = gatherer->schlick_moment();
                    if (e5) *e5 = moment;
                    ++tile_direct_gathers[tile];
                    if (cached) cache.add_own(x, y, hit.position, n, e, moment);
                };
                if (!bsdf.lambert_only()) {
                    // Glossy: the view-dependent parts are gathered or traced here. A smooth
                    // receiver's diffuse part depends on the view only through 1 - F(n.v)
                    // (Bsdf::diffuse_reflected), so it comes from the anchors like Lambert's.
                    Color l_direct, l_indirect, diffuse(0.0f);
                    const int64_t before = gstats->gathers;
                    const bool anchored_diffuse = gatherer && glossy.smooth(bsdf) &&
                                                  max_component(bsdf.diffuse_color()) > 0.0f;
                    if (anchored_diffuse) {
                        Color e, e5;
                        indirect(e, &e5);
                        diffuse = bsdf.diffuse_reflected(
                            Frame::from_normal(n).to_local(-ray.direction), e, e5);
                    }
                    const int64_t after_diffuse = gstats->gathers;
                    glossy.shade(hit, -ray.direction, bsdf, stream,
                                 SequenceSample{sequence, uint32_t(s)}, gstats, l_direct,
                                 l_indirect, anchored_diffuse ? &diffuse : nullptr);
                    if (gstats->gathers > after_diffuse && after_diffuse == before)
                        ++tile_direct_gathers[tile];
                    px.sum.add(emitted, l_direct, l_indirect, m.albedo, n, hit.t);
                    px.variance.add(luminance(emitted + l_direct + l_indirect));
                    return;
                }
                const Color e_direct = lights.irradiance(hit.position, n, direct,
                                                         SequenceSample{sequence, uint32_t(s)});
                Color e_indirect(0.0f);
                if (gatherer) indirect(e_indirect, nullptr);
                const Color l_direct = m.albedo * kInvPi * e_direct;
                const Color l_indirect = m.albedo * kInvPi * e_indirect;
                px.sum.add(emitted, l_direct, l_indirect, m.albedo, n, hit.t);
                px.variance.add(luminance(emitted + l_direct + l_indirect));
            };

            // Rounds: every pixel takes the first round, then the unconverged ones (dilated)
            // double their count until they converge or reach spp.
            int target = schedule.first_round();
            unconverged.assign(pixels.size(), 1);
            active.assign(pixels.size(), 1);
            for (;;) {
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) {
                        const size_t i = size_t(y - y0) * size_t(tw) + size_t(x - x0);
                        if (!active[i]) continue;
                        PixelState& px = pixels[i];
                        for (int s = px.variance.n; s < target; ++s) sample(x, y, s, px);
                    }
                if (target >= schedule.spp) break;
                for (size_t i = 0; i < pixels.size(); ++i)
                    unconverged[i] = !schedule.converged(pixels[i].variance);
                if (dilate_active(unconverged, tw, th, active) == 0) break;
                target = schedule.next_round(target);
            }
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    const PixelState& px = pixels[size_t(y - y0) * size_t(tw) + size_t(x - x0)];
                    tile_samples[tile] += px.variance.n;
                    output.store(size_t(y) * size_t(job.width) + size_t(x), px.sum, px.variance.n);
                }
        }
    });
    result.stats.timings_ms["gather"] = t.ms();
    int64_t samples = 0;
    AnchorStats as;
    for (size_t i = 0; i < size_t(tiles); ++i) {
        samples += tile_samples[i];
        as.add(tile_anchor_stats[i]);
    }
    result.stats.counts["camera_samples"] = double(samples);
    result.stats.counts["mean_spp"] = double(samples) / double(int64_t(job.width) * job.height);
    if (gather && settings.gather_spacing > 1) {
        result.stats.counts["anchor_gathers"] = double(as.anchors);
        result.stats.counts["anchor_refinements"] = double(as.refined);
    }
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
