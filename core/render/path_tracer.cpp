// The reference path tracer: unidirectional paths from the camera with next-event estimation of
// punctual lights (exact) and emissive triangles (sampled by power), the glTF BRDF
// (material/bsdf) at every vertex, emitters hit by BSDF rays
// weighted by multiple importance sampling (Veach 1997, ch. 9, power heuristic), unbiased Russian
// roulette after a few bounces, no clamping. Structure, AOVs and sample streams mirror
// render/renderer.cpp, so a pixel depends only on (seed, pixel, sample), never on threads.
#include "render/path_tracer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include "material/bsdf.h"
#include "render/camera.h"
#include "render/pixel_output.h"
#include "render/sampling.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace pbgi {
namespace {

constexpr int kTile = 16;
// Bounces taken before Russian roulette may end a path: short paths stay roulette-free, so the
// common bounces <= 3 renders carry no roulette noise.
constexpr int kRouletteAfter = 3;

// Emissive triangles picked with probability proportional to power (area x luminance of the
// emissive factor), then a uniform point on the picked one. The density of a point on triangle t
// is therefore luminance(emissive_t) / total power, whatever t's area.
class EmitterSampler {
  public:
    explicit EmitterSampler(const Scene& scene) : scene_(scene) {
        for (uint32_t tri : scene.emissive_triangle_indices()) {
            const Material& m = scene.materials[scene.triangle_material[tri]];
            const glm::uvec3& t = scene.triangles[tri];
            Emitter e;
            e.triangle = tri;
            e.v0 = scene.positions[t.x];
            e.v1 = scene.positions[t.y];
            e.v2 = scene.positions[t.z];
            const Vec3 cross = scene.triangle_cross(tri);
            e.normal = glm::normalize(cross);
            e.double_sided = m.double_sided;
            e.textured = m.emissive_texture >= 0;
            e.radiance = m.emissive;
            const double power = 0.5 * double(glm::length(cross)) * double(luminance(m.emissive));
            if (!(power > 0.0)) continue;
            total_ += power;
            emitters_.push_back(e);
            cdf_.push_back(total_);
        }
        if (!(total_ > 0.0) || !std::isfinite(total_)) {
            emitters_.clear();
            cdf_.clear();
        }
    }

    bool empty() const { return emitters_.empty(); }

    // A point on an emitter: where, its front normal, its radiance, and its area density.
    struct Sample {
        Vec3 position, normal;
        Color radiance;
        bool double_sided = false;
        float pdf_area = 0.0f;
    };

    Sample sample(float u_pick, Vec2 u) const {
        const double target = double(u_pick) * total_;
        size_t i = size_t(std::upper_bound(cdf_.begin(), cdf_.end(), target) - cdf_.begin());
        i = std::min(i, emitters_.size() - 1);
        const Emitter& e = emitters_[i];
        const Vec2 b = uniform_triangle(u);
        const float b0 = 1.0f - b.x - b.y;
        Sample s;
        s.position = b0 * e.v0 + b.x * e.v1 + b.y * e.v2;
        s.normal = e.normal;
        s.double_sided = e.double_sided;
        s.radiance = e.radiance;
        if (e.textured) {
            const glm::uvec3& t = scene_.triangles[e.triangle];
            const Vec2 uv = b0 * scene_.uvs[t.x] + b.x * scene_.uvs[t.y] + b.y * scene_.uvs[t.z];
            s.radiance = evaluate_material(scene_, e.triangle, uv).emission;
        }
        s.pdf_area = pdf_area(e.triangle);
        return s;
    }

    // Area density with which sample() picks a point on emissive triangle `tri`.
    float pdf_area(uint32_t tri) const {
        const Material& m = scene_.materials[scene_.triangle_material[tri]];
        return float(double(luminance(m.emissive)) / total_);
    }

  private:
    struct Emitter {
        uint32_t triangle;
        Vec3 v0, v1, v2;
        Vec3 normal;  // unit front normal
        bool double_sided;
        bool textured;
        Color radiance;  // the emissive factor
    };
    const Scene& scene_;
    std::vector<Emitter> emitters_;
    std::vector<double> cdf_;  // running power, for the pick
    double total_ = 0.0;
};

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
    const EmitterSampler& emitters;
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

            // Emissive triangles: one point by power, MIS-weighted against the cosine lobe.
            if (!emitters.empty()) {
                const float u_pick = rng.next_float();
                const Vec2 u = rng.next_2d();
                const EmitterSampler::Sample ls = emitters.sample(u_pick, u);
                const Vec3 d = ls.position - p;
                const float dist2 = glm::dot(d, d);
                if (dist2 > 0.0f) {
                    const Vec3 wi = d / std::sqrt(dist2);
                    const float cos_r = glm::dot(n, wi);
                    float cos_e = -glm::dot(ls.normal, wi);  // > 0 on the emitter's front
                    if (ls.double_sided) cos_e = std::abs(cos_e);
                    if (cos_r > 0.0f && glm::dot(ng, wi) > 0.0f && cos_e > 0.0f &&
                        max_component(ls.radiance) > 0.0f) {
                        ++*rays;
                        if (!tracer.occluded(p, ng, ls.position)) {
                            const float pdf_light = ls.pdf_area * dist2 / cos_e;  // per sr
                            // Lambert: eval = albedo / pi and pdf = cos / pi exactly.
                            const Vec3 wi_local = frame.to_local(wi);
                            const float pdf_bsdf = bsdf.pdf(wo, wi_local);
                            const Color brdf = bsdf.eval(wo, wi_local);
                            const float w = power_heuristic(pdf_light, pdf_bsdf);
                            if (pdf_light > 0.0f && std::isfinite(pdf_light))
                                target += beta * brdf * ls.radiance * (cos_r * w / pdf_light);
                        }
                    }
                }
            }

            // The last vertex's BSDF ray is traced only to find emitters for MIS.
            if (depth == bounces && emitters.empty()) break;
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
                if (!emitters.empty()) {
                    const float cos_e = std::abs(glm::dot(wi, next.geometric_normal));
                    const float pdf_light =
                        emitters.pdf_area(next.triangle) * next.t * next.t / cos_e;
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
    const EmitterSampler emitters(scene);
    const CameraRays camera(job.camera, job.width, job.height);

    RenderResult result;
    Image& image = result.image;
    image = Image(job.width, job.height);
    PixelOutput output(image, settings.aovs);

    const int tiles_x = (job.width + kTile - 1) / kTile;
    const int tiles_y = (job.height + kTile - 1) / kTile;
    const int64_t tiles = int64_t(tiles_x) * tiles_y;
    std::vector<int64_t> tile_rays(static_cast<size_t>(tiles), 0);
    std::atomic<int64_t> done{0};
    Timer t;
    parallel_for(tiles, 1, [&](int64_t tb, int64_t te) {
        for (int64_t tile = tb; tile < te; ++tile) {
            const PathTracer pt{scene,    prepared.tracer(), prepared.lights(),
                                emitters, settings.bounces,  &tile_rays[size_t(tile)]};
            const int x0 = int(tile % tiles_x) * kTile, y0 = int(tile / tiles_x) * kTile;
            for (int y = y0; y < std::min(y0 + kTile, job.height); ++y) {
                check_canceled(progress);  // per row: a tile at high spp can take seconds
                for (int x = x0; x < std::min(x0 + kTile, job.width); ++x) {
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
            if (progress) progress->fraction(double(++done) / double(tiles));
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
