// The reference path tracer: unidirectional paths from the camera with next-event estimation of
// punctual lights (exact) and emissive triangles (sampled by power), the glTF BRDF
// (material/bsdf) at every vertex, both kinds of light from the scene's LightSet, emitters hit
// by BSDF rays weighted by multiple importance sampling (Veach 1997, ch. 9, power heuristic),
// unbiased Russian roulette after a few bounces, no clamping. Structure, AOVs and sample streams
// mirror render/renderer.cpp, so a pixel depends only on (seed, pixel, sample), never on threads.
#include "render/path_tracer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "material/bsdf.h"
#include "render/camera.h"
#include "render/pixel_output.h"
#include "render/sampling.h"
#include "render/tile_driver.h"
#include "util/error.h"
#include "util/timer.h"

namespace pbgi {
namespace {

constexpr int kTile = 16;
// Bounces taken before Russian roulette may end a path: short paths stay roulette-free, so the
// common bounces <= 3 renders carry no roulette noise.
constexpr int kRouletteAfter = 3;

// What one camera path found; beauty = emitted + direct + indirect.
struct PathValue {
    Color emitted{0.0f}, direct{0.0f}, indirect{0.0f}, albedo{0.0f};
    Vec3 normal{0.0f};
    float depth = INFINITY;  // a miss until the camera ray hits (PixelSum counts no hit)
};

struct PathTracer {
    const Scene& scene;
    const RayTracer& tracer;
    const DirectLighting& lights;
    const LightSet& light_set;
    int bounces;
    int64_t* rays;  // this tile's ray count

    // Radiance along the camera ray. Vertex 0 is the camera hit; at vertices 0..bounces the path
    // takes next-event estimates and one BSDF-sampled ray, so the light reaching the pixel has
    // reflected at most bounces + 1 times (the furnace sums rho^k for k = 0..bounces + 1).
    PathValue trace(const Ray& camera_ray, Pcg32& rng) const {
        PathValue out;
        SurfaceHit hit;
        ++*rays;
        if (!tracer.intersect(camera_ray, hit)) return out;
        SurfaceSample m = evaluate_material(scene, hit.triangle, hit.uv);
        out.albedo = m.albedo;
        out.normal = hit.shading_normal;
        out.depth = hit.t;
        if (hit.front_face || m.double_sided) out.emitted = m.emission;

        Color beta(1.0f);  // path throughput up to the current vertex
        Vec3 toward_viewer = -camera_ray.direction;
        for (int depth = 0; depth <= bounces; ++depth) {
            // Light arriving at the camera hit is direct lighting; anything later is indirect.
            Color& target = depth == 0 ? out.direct : out.indirect;
            const Bsdf bsdf(m);
            // A black Lambertian surface reflects nothing (a black dielectric keeps its 4%).
            if (bsdf.lambert_only() && !(max_component(m.albedo) > 0.0f)) break;
            const Vec3 p = hit.position, n = hit.shading_normal, ng = hit.geometric_normal;
            const Frame frame = Frame::from_normal(n);
            const Vec3 wo = frame.to_local(toward_viewer);

            // Punctual lights: delta distributions, so next-event estimation is the only way.
            if (!scene.lights.empty()) {
                *rays += int64_t(scene.lights.size());
                if (bsdf.lambert_only())
                    target += beta * (m.albedo * kInvPi) * lights.punctual_irradiance(p, n);
                else
                    target += beta * lights.punctual_reflected(p, n, toward_viewer, bsdf);
            }

            // Emissive triangles: one picked by power (LightSet::pick_emitter), a uniform point
            // on it, MIS-weighted against the BSDF's lobe.
            if (light_set.can_pick_emitter()) {
                const float u_pick = rng.next_float();
                const Vec2 u = rng.next_2d();
                const Emitter& em = light_set.pick_emitter(double(u_pick));
                const Vec2 b = uniform_triangle(u);
                const float b0 = 1.0f - b.x - b.y;
                const Vec3 position = LightSet::point_on(em, b0, b.x, b.y);
                const Color radiance = light_set.emission_at(em, b0, b.x, b.y);
                const Vec3 d = position - p;
                const float dist2 = glm::dot(d, d);
                if (dist2 > 0.0f) {
                    const Vec3 wi = d / std::sqrt(dist2);
                    const float cos_r = glm::dot(n, wi);
                    float cos_e = -glm::dot(em.normal, wi);  // > 0 on the emitter's front
                    if (em.double_sided) cos_e = std::abs(cos_e);
                    if (cos_r > 0.0f && glm::dot(ng, wi) > 0.0f && cos_e > 0.0f &&
                        max_component(radiance) > 0.0f) {
                        ++*rays;
                        if (!tracer.occluded(p, ng, position)) {
                            const float pdf_light =
                                light_set.pick_pdf_area(em.triangle) * dist2 / cos_e;  // per sr
                            // Lambert: eval = albedo / pi and pdf = cos / pi exactly.
                            const Vec3 wi_local = frame.to_local(wi);
                            const float pdf_bsdf = bsdf.pdf(wo, wi_local);
                            const Color brdf = bsdf.eval(wo, wi_local);
                            const float w = power_heuristic(pdf_light, pdf_bsdf);
                            if (pdf_light > 0.0f && std::isfinite(pdf_light))
                                target += beta * brdf * radiance * (cos_r * w / pdf_light);
                        }
                    }
                }
            }

            // The last vertex's BSDF ray is traced only to find emitters for MIS.
            if (depth == bounces && !light_set.can_pick_emitter()) break;
            // Lambert draws no lobe choice, so diffuse scenes keep their random streams.
            const float u_lobe = bsdf.lambert_only() ? 0.0f : rng.next_float();
            const BsdfSample bs = bsdf.sample(wo, u_lobe, rng.next_2d());
            const Vec3 wi = glm::normalize(frame.to_world(bs.wi));
            const float pdf_bsdf = bs.pdf;
            // Below the true surface (interpolated normals): the path ends rather than leak.
            if (!(pdf_bsdf > 0.0f) || !(glm::dot(ng, wi) > 0.0f)) break;
            beta *= bs.weight;  // f cos / pdf; the albedo for a cosine-sampled Lambertian lobe
            if (depth >= kRouletteAfter) {
                // Unbiased roulette: survivors are divided by their survival probability.
                const float q = std::min(1.0f, max_component(beta));
                if (!(rng.next_float() < q)) break;
                beta /= q;
            }

            Ray ray;
            ray.origin = tracer.spawn_point(p, ng, wi);
            ray.direction = wi;
            SurfaceHit next;
            ++*rays;
            if (!tracer.intersect(ray, next)) break;
            const SurfaceSample nm = evaluate_material(scene, next.triangle, next.uv);
            if ((next.front_face || nm.double_sided) && max_component(nm.emission) > 0.0f) {
                float w = 1.0f;
                if (light_set.can_pick_emitter()) {
                    const float cos_e = std::abs(glm::dot(wi, next.geometric_normal));
                    const float pdf_light =
                        light_set.pick_pdf_area(next.triangle) * next.t * next.t / cos_e;
                    w = power_heuristic(pdf_bsdf, pdf_light);
                }
                target += beta * nm.emission * w;
            }
            hit = next;
            m = nm;
            toward_viewer = -wi;
        }
        return out;
    }
};

}  // namespace

RenderResult render_path_traced(const PreparedScene& prepared, const RenderJob& job,
                                Progress* progress) {
    check_job_limits(job);
    const RenderSettings& settings = job.settings;
    if (settings.spp < 1) throw InvalidSettings("spp", "must be at least 1");
    if (settings.bounces < 0) throw InvalidSettings("bounces", "must be at least 0");
    if (progress) progress->phase("path tracing");

    const Scene& scene = prepared.scene();
    const CameraRays camera(job.camera, job.width, job.height);

    RenderResult result;
    Image& image = result.image;
    image = Image(job.width, job.height);
    PixelOutput output(image, settings.aovs);

    const TileGrid grid{job.width, job.height, kTile};
    std::vector<int64_t> tile_rays(static_cast<size_t>(grid.count()), 0);
    Timer t;
    for_each_tile(grid, progress, [&](const TileRange& range) {
        for (const Tile tile : range) {
            const PathTracer pt{scene,
                                prepared.tracer(),
                                prepared.lights(),
                                prepared.light_set(),
                                settings.bounces,
                                &tile_rays[size_t(tile.index)]};
            for (int y = tile.y0; y < tile.y1; ++y) {
                check_canceled(progress);  // per row: a tile at high spp can take seconds
                for (int x = tile.x0; x < tile.x1; ++x) {
                    const uint32_t pixel_id = uint32_t(y) * uint32_t(job.width) + uint32_t(x);
                    PixelSum sum;
                    for (int s = 0; s < settings.spp; ++s) {
                        const uint32_t stream = camera_stream(pixel_id, settings.seed, s);
                        const Vec2 off = stratified_pixel_sample(s, settings.spp, stream);
                        Pcg32 rng = sample_generator(settings.seed, pixel_id, uint32_t(s));
                        const PathValue v =
                            pt.trace(camera.generate(float(x) + off.x, float(y) + off.y), rng);
                        sum.add(v.emitted, v.direct, v.indirect, v.albedo, v.normal, v.depth);
                    }
                    output.store(size_t(pixel_id), sum, settings.spp);
                }
            }
        }
    });
    result.stats.timings_ms["pathtrace"] = t.ms();
    int64_t rays = 0;
    for (int64_t r : tile_rays) rays += r;
    result.stats.counts["pt_rays"] = double(rays);
    result.stats.counts["pt_paths"] = double(int64_t(job.width) * job.height * settings.spp);
    result.stats.counts["pt_emissive_triangles"] = double(scene.stats.emissive_triangles);
    return result;
}

}  // namespace pbgi
