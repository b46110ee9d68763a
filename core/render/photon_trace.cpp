#include "render/photon_trace.h"

#include <algorithm>
#include <cmath>

#include "lighting/direct.h"
#include "lighting/light_set.h"
#include "material/bsdf.h"
#include "math/sobol.h"
#include "math/warp.h"
#include "render/sampling.h"
#include "util/parallel.h"

namespace pbgi {
namespace {

// Photons per work item: the unit of progress, cancel checks and the per-chunk output that is
// concatenated in order (so the map does not depend on the thread count).
constexpr int64_t kPhotonChunk = 4096;

// Sobol pairs a photon draws: where it leaves, which way, which face; then two per scatter.
enum PhotonPair : uint32_t {
    kPairOrigin = 0,
    kPairDirection = 1,
    kPairSide = 2,
    kPairScatter = 3,  ///< + 2 x scatter: (lobe, roulette), + 1: the lobe's direction
};

// The spot falloff of direct.cpp, ((cos - cos_outer) / w)^2 clamped to [0, 1] with w = cos_inner
// - cos_outer (at least 1e-3), integrated over cos in [cos_outer, 1] and inverted, so that
// photons leave with density proportional to it and all carry the same power.
struct SpotProfile {
    double co = 0.0, w = 1.0, total = 0.0;
    explicit SpotProfile(const PunctualLight& l) {
        co = std::cos(double(l.outer_cone));
        w = std::max(0.001, std::cos(double(l.inner_cone)) - co);
        const double span = 1.0 - co;
        total = span <= w ? span * span * span / (3.0 * w * w) : w / 3.0 + (span - w);
    }
    // The cosine whose cumulative falloff is u x total.
    double cos_at(double u) const {
        const double x = u * total;
        if (x < w / 3.0) return std::min(1.0, co + std::cbrt(3.0 * w * w * x));
        return std::min(1.0, co + w + (x - w / 3.0));
    }
};

// A scene light's disk for directional photons: centred on the bounds, radius covering them.
float directional_radius(const Bounds3& b) { return 0.5f * b.diagonal() * 1.01f + 1e-6f; }

// One source of photons: a punctual light or an emissive triangle of the scene's LightSet, with
// its analytic power.
struct Source {
    const PunctualLight* light = nullptr;  // or null for an emitter
    const Emitter* emitter = nullptr;
    Color power{0.0f};    // W, RGB
    double weight = 0.0;  // luminance power: the share of photons it gets
};

// Punctual lights, then emitters (by triangle), each with power: the order photons are dealt in.
std::vector<Source> collect_sources(const LightSet& lights) {
    std::vector<Source> out;
    for (const PunctualLight& l : lights.scene().lights) {
        Source s;
        s.light = &l;
        s.power = punctual_power(l, lights.scene().bounds);
        s.weight = double(luminance(s.power));
        if (s.weight > 0.0 && std::isfinite(s.weight)) out.push_back(s);
    }
    for (const Emitter& em : lights.emitters()) {
        Source s;
        s.emitter = &em;
        // Lambertian emitter: M = pi L per face.
        s.power = em.radiance * (kPi * em.area * (em.double_sided ? 2.0f : 1.0f));
        s.weight = double(luminance(s.power));
        if (s.weight > 0.0 && std::isfinite(s.weight)) out.push_back(s);
    }
    return out;
}

// Uniform direction on the sphere.
Vec3 uniform_sphere(Vec2 u) {
    const float z = 1.0f - 2.0f * u.x;
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const float phi = 2.0f * kPi * u.y;
    return Vec3(r * std::cos(phi), r * std::sin(phi), z);
}

struct Emission {
    Ray ray;
    Color power{0.0f};
    float range = 0.0f;  // the light's glTF range (windowing at the first hit), 0 = none
};

// Photon k of `count` leaving source `s` (sequence seed `seq`).
Emission emit(const LightSet& lights, const Source& s, int64_t count, uint32_t k, uint32_t seq) {
    const Scene& scene = lights.scene();
    Emission e;
    const Vec2 u0 = sobol_2d(k, seq, kPairOrigin), u1 = sobol_2d(k, seq, kPairDirection);
    const float share = 1.0f / float(count);
    if (s.light) {
        const PunctualLight& l = *s.light;
        e.power = s.power * share;
        if (l.type == LightType::Directional) {
            const Frame f = Frame::from_normal(glm::normalize(l.direction));
            const float r = directional_radius(scene.bounds);
            const Vec2 d = concentric_disk(u0) * r;
            e.ray.origin = scene.bounds.center() - f.n * (2.0f * r) + d.x * f.t + d.y * f.b;
            e.ray.direction = f.n;
            return e;
        }
        e.ray.origin = l.position;
        e.range = l.range;
        if (l.type == LightType::Point) {
            e.ray.direction = uniform_sphere(u1);
        } else {
            const SpotProfile profile(l);
            const float c = float(profile.cos_at(double(u1.x)));
            const float sn = std::sqrt(std::max(0.0f, 1.0f - c * c));
            const float phi = 2.0f * kPi * u1.y;
            const Frame f = Frame::from_normal(glm::normalize(l.direction));
            e.ray.direction =
                glm::normalize(f.to_world(Vec3(sn * std::cos(phi), sn * std::sin(phi), c)));
        }
        return e;
    }
    const Emitter& em = *s.emitter;
    const Vec2 b = uniform_triangle(u0);
    const float b0 = 1.0f - b.x - b.y;
    const Vec3 p = LightSet::point_on(em, b0, b.x, b.y);
    Vec3 n = em.normal;
    if (em.double_sided && sobol_2d(k, seq, kPairSide).x >= 0.5f) n = -n;
    const Color radiance = lights.emission_at(em, b0, b.x, b.y);
    // Uniform on the area, cosine in direction: the photon carries pi L A (x 2 faces) / count.
    e.power = radiance * (kPi * em.area * (em.double_sided ? 2.0f : 1.0f) * share);
    const Frame f = Frame::from_normal(n);
    e.ray.direction = glm::normalize(f.to_world(cosine_hemisphere(u1)));
    e.ray.origin = lights.tracer().spawn_point(p, n, e.ray.direction);
    return e;
}

}  // namespace

Color punctual_power(const PunctualLight& light, const Bounds3& scene_bounds) {
    switch (light.type) {
        case LightType::Point:
            return light.intensity * (4.0f * kPi);
        case LightType::Spot:
            return light.intensity * float(2.0 * M_PI * SpotProfile(light).total);
        case LightType::Directional: {
            const float r = directional_radius(scene_bounds);
            return light.intensity * (kPi * r * r);
        }
    }
    return Color(0.0f);
}

PhotonMap trace_photons(const Scene& scene, const RayTracer& tracer, const PhotonOptions& options,
                        PhotonTraceStats* stats, Progress* progress) {
    return trace_photons(LightSet(scene, tracer), options, stats, progress);
}

PhotonMap trace_photons(const LightSet& lights, const PhotonOptions& options,
                        PhotonTraceStats* stats, Progress* progress) {
    const Scene& scene = lights.scene();
    const RayTracer& tracer = lights.tracer();
    PhotonMap map;
    const std::vector<Source> sources = collect_sources(lights);
    PhotonTraceStats st;
    st.emitters = int64_t(sources.size());
    const int64_t n = sources.empty() ? 0 : std::max<int64_t>(0, options.photons);
    // Photon j goes to the source whose power interval holds (j + 1/2) / n: every source gets its
    // share within one photon, in one contiguous run of j (first[s] .. first[s + 1]).
    std::vector<int64_t> first(sources.size() + 1, 0);
    double total = 0.0;
    for (const Source& s : sources) total += s.weight;
    double running = 0.0;
    for (size_t i = 0; i < sources.size(); ++i) {
        st.emitter_power += sources[i].weight;
        running += sources[i].weight;
        const double edge = i + 1 == sources.size() ? double(n) : double(n) * running / total;
        first[i + 1] = std::clamp<int64_t>(int64_t(std::ceil(edge - 0.5)), first[i], n);
    }
    first.back() = n;

    const int64_t chunks = (n + kPhotonChunk - 1) / kPhotonChunk;
    std::vector<PhotonMap> per_chunk(static_cast<size_t>(chunks));
    std::vector<int64_t> chunk_rays(static_cast<size_t>(chunks), 0);
    std::vector<double> chunk_power(static_cast<size_t>(chunks), 0.0);
    parallel_for(chunks, 1, [&](int64_t cb, int64_t ce) {
        for (int64_t c = cb; c < ce; ++c) {
            check_canceled(progress);
            PhotonMap& out = per_chunk[size_t(c)];
            for (int64_t j = c * kPhotonChunk; j < std::min(n, (c + 1) * kPhotonChunk); ++j) {
                const size_t si =
                    size_t(std::upper_bound(first.begin(), first.end(), j) - first.begin()) - 1;
                const Source& src = sources[si];
                const int64_t count = first[si + 1] - first[si];
                const uint32_t k = uint32_t(j - first[si]);
                const uint32_t seq = hash_u32(options.seed * 0x9E3779B9u ^ hash_u32(uint32_t(si)));
                Emission e = emit(lights, src, count, k, seq);
                chunk_power[size_t(c)] += double(luminance(e.power));
                if (options.max_hits < 2) continue;
                Color power = e.power;
                Ray ray = e.ray;
                for (int hit_index = 1;; ++hit_index) {
                    SurfaceHit hit;
                    ++chunk_rays[size_t(c)];
                    if (!tracer.intersect(ray, hit)) break;
                    if (hit_index == 1 && e.range > 0.0f) {
                        const float r = hit.t / e.range;
                        power *= std::clamp(1.0f - r * r * r * r, 0.0f, 1.0f);
                    }
                    if (hit_index >= 2) {
                        out.positions.push_back(hit.position);
                        out.normals.push_back(hit.geometric_normal);
                        out.power.push_back(power);
                        const float c =
                            std::min(1.0f, std::abs(glm::dot(ray.direction, hit.geometric_normal)));
                        const float s = 1.0f - c, s2 = s * s;
                        out.schlick.push_back(s2 * s2 * s);
                    }
                    if (hit_index >= options.max_hits) break;
                    const SurfaceSample m = evaluate_material(scene, hit.triangle, hit.uv);
                    const Bsdf bsdf(m);
                    if (bsdf.lambert_only() && !(max_component(m.albedo) > 0.0f)) break;
                    const Frame frame = Frame::from_normal(hit.shading_normal);
                    const Vec3 wo = frame.to_local(-ray.direction);
                    if (!(wo.z > 0.0f)) break;
                    const uint32_t pair = kPairScatter + 2u * uint32_t(hit_index - 1);
                    const Vec2 ul = sobol_2d(k, seq, pair);
                    const BsdfSample bs = bsdf.sample(wo, ul.x, sobol_2d(k, seq, pair + 1));
                    const Vec3 wi = glm::normalize(frame.to_world(bs.wi));
                    if (!(bs.pdf > 0.0f) || !(glm::dot(hit.geometric_normal, wi) > 0.0f)) break;
                    // Unbiased roulette on the scatter's own weight (f cos / pdf): survivors keep
                    // about the power they arrived with (Jensen 2001, sec. 5.2).
                    const float q = std::min(1.0f, max_component(bs.weight));
                    if (!(ul.y < q)) break;
                    power *= bs.weight / q;
                    ray = Ray{};
                    ray.origin = tracer.spawn_point(hit.position, hit.geometric_normal, wi);
                    ray.direction = wi;
                }
            }
        }
    });
    size_t stored = 0;
    for (const PhotonMap& m : per_chunk) stored += m.size();
    map.positions.reserve(stored);
    map.normals.reserve(stored);
    map.power.reserve(stored);
    map.schlick.reserve(stored);
    for (size_t c = 0; c < per_chunk.size(); ++c) {
        const PhotonMap& m = per_chunk[c];
        map.positions.insert(map.positions.end(), m.positions.begin(), m.positions.end());
        map.normals.insert(map.normals.end(), m.normals.begin(), m.normals.end());
        map.power.insert(map.power.end(), m.power.begin(), m.power.end());
        map.schlick.insert(map.schlick.end(), m.schlick.begin(), m.schlick.end());
        st.rays += chunk_rays[c];
        st.emitted_power += chunk_power[c];
    }
    st.emitted = n;
    if (stats) *stats = st;
    return map;
}

}  // namespace pbgi
