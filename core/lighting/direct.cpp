#include "lighting/direct.h"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "lighting/triangle_irradiance.h"
#include "math/mis.h"
#include "math/sobol.h"

namespace pbgi {
namespace {

// area_light's per-point hook when a caller needs none.
constexpr auto no_point = [](const auto&, const Vec3&, double, const Color&, int) {};

// area_light's response for irradiance (f = 1): the ratio estimator alone, no control variate.
struct UnitResponse {
    Color operator()(const Vec3&) const { return Color(1.0f); }
};

}  // namespace

DirectLighting::DirectLighting(const LightSet& lights) : lights_(lights) {}

Color DirectLighting::irradiance(const Vec3& p, const Vec3& n, const DirectOptions& options,
                                 uint32_t stream) const {
    Color e(0.0f);
    if (options.punctual) e += punctual_irradiance(p, n);
    if (options.area_lights && has_area_lights())
        e += area_irradiance(p, n, options.samples, stream);
    return e;
}

Color DirectLighting::punctual_irradiance(const Vec3& p, const Vec3& n) const {
    Color e(0.0f);
    lights_.visit_punctual(p, n, [&](const PunctualArrival& a) { e += a.irradiance(); });
    return e;
}

Color DirectLighting::punctual_reflected(const Vec3& p, const Vec3& n, const Vec3& wo,
                                         const Bsdf& bsdf) const {
    const Frame frame = Frame::from_normal(n);
    const Vec3 wo_local = frame.to_local(wo);
    Color l_out(0.0f);
    lights_.visit_punctual(p, n, [&](const PunctualArrival& a) {
        l_out += bsdf.eval(wo_local, frame.to_local(a.l)) * a.irradiance();
    });
    return l_out;
}

template <class Points, class Response, class PerPoint>
Color DirectLighting::area_light(const Vec3& p, const Vec3& n, Points points, Response response,
                                 PerPoint per_point) const {
    const std::vector<Emitter>& emitters = lights_.emitters();
    const RayTracer& tracer = lights_.tracer();
    Color total(0.0f);
    for (size_t j = 0; j < emitters.size(); ++j) {
        const Emitter& em = emitters[j];
        // One-sided emitters light only the half-space in front of them.
        float side = glm::dot(em.normal, p - em.v0);
        if (!em.double_sided && side <= 0.0f) continue;
        const float geometric = triangle_irradiance(p, n, em.v0, em.v1, em.v2);
        if (!(geometric > 0.0f)) continue;
        // Visible fraction, weighted by the geometry term: exact when unoccluded and untextured.
        double weight_sum = 0.0;
        glm::dvec3 visible_sum(0.0);
        // A response that varies over the triangle (a glossy BRDF) is not a constant the ratio
        // estimator may pull out: with one point it averages it by area, not by cos_r cos_e / d^2
        // (a glossy dielectric face lit at grazing incidence read 15% dark at direct_samples 1).
        // So the ratio estimator takes the response at the centroid, r_c, and plain Monte Carlo
        // adds f - r_c at the points (a control variate: unbiased, and exact while f is flat).
        constexpr bool varying = !std::is_same_v<Response, UnitResponse>;
        Color r_c(1.0f);
        glm::dvec3 varying_sum(0.0);
        if constexpr (varying) {
            Vec3 c = (em.v0 + em.v1 + em.v2) / 3.0f;
            if (!(glm::dot(n, c - p) > 0.0f)) {
                const Vec3 verts[3] = {em.v0, em.v1, em.v2};
                Vec3 above[4];
                const int m = clip_to_hemisphere(p, n, verts, 3, above);
                if (m >= 3) {
                    c = Vec3(0.0f);
                    for (int k = 0; k < m; ++k) c += above[k];
                    c /= float(m);
                }
            }
            r_c = response(glm::normalize(c - p));
        }
        points(uint32_t(j), [&](float u, float v) {
            float su = std::sqrt(u);
            float b0 = 1.0f - su, b1 = v * su, b2 = 1.0f - b0 - b1;
            Vec3 x = LightSet::point_on(em, b0, b1, b2);
            Vec3 d = x - p;
            float dist2 = glm::dot(d, d);
            if (!(dist2 > 0.0f)) return;
            Vec3 l = d / std::sqrt(dist2);
            float cos_r = glm::dot(n, l);
            float cos_e = std::abs(glm::dot(em.normal, l));
            if (cos_r <= 0.0f) return;
            double w = double(cos_r) * double(cos_e) / double(dist2);
            weight_sum += w;
            const Color le = lights_.emission_at(em, b0, b1, b2);
            if (!tracer.occluded(p, n, x)) {
                if constexpr (varying) {
                    visible_sum += w * glm::dvec3(le);
                    varying_sum += w * glm::dvec3(le * (response(l) - r_c));
                } else {
                    visible_sum += w * glm::dvec3(le * response(l));
                }
                per_point(em, l, w, le, points.count());
            }
        });
        if (weight_sum > 0.0) {
            total += geometric * Color(visible_sum / weight_sum) * r_c;
            // Uniform points on the area: density 1 / A each.
            if constexpr (varying)
                total += Color(varying_sum * (double(em.area) / double(points.count())));
        } else {
            // Every point fell below the horizon (the emitter straddles it, so with one point
            // per emitter this is common): judge visibility by the centroid of the part above
            // it. The whole triangle's centroid may lie below, where the shadow ray meets the
            // receiver's own surface: that read 8.6% dark on the Cornell tall block's face at
            // direct_samples 1, against the path tracer.
            const Vec3 verts[3] = {em.v0, em.v1, em.v2};
            Vec3 above[4];
            const int m = clip_to_hemisphere(p, n, verts, 3, above);
            Vec3 c = (em.v0 + em.v1 + em.v2) / 3.0f;
            if (m >= 3) {
                c = Vec3(0.0f);
                for (int k = 0; k < m; ++k) c += above[k];
                c /= float(m);
            }
            // (r_c when the response varies: the control variate above must see the same value.)
            if (!tracer.occluded(p, n, c))
                total +=
                    geometric * (em.radiance * (varying ? r_c : response(glm::normalize(c - p))));
        }
    }
    return total;
}

namespace {

/// The emitter points of surfels and the path tracer: a grid x grid stratification of the
/// triangle's unit square with hashed jitter, from the receiver's stream.
struct StratifiedPoints {
    int samples;
    uint32_t stream;
    int count() const { return DirectLighting::points_per_emitter(samples); }
    template <class Visit>
    void operator()(uint32_t emitter, Visit visit) const {
        const int grid = std::max(1, int(std::ceil(std::sqrt(float(std::max(samples, 1))))));
        uint32_t seed = hash_u32(stream * 0x9E3779B9u ^ emitter * 0x85EBCA6Bu);
        for (int sy = 0; sy < grid; ++sy) {
            for (int sx = 0; sx < grid; ++sx) {
                seed = hash_u32(seed + 0x632BE5ABu);
                float u = (float(sx) + u32_to_unit(seed)) / float(grid);
                float v = (float(sy) + u32_to_unit(hash_u32(seed ^ 0xA511E9B3u))) / float(grid);
                visit(u, v);
            }
        }
    }
};

/// The emitter points of camera samples: `samples` consecutive points of the pixel's
/// Owen-scrambled Sobol sequence per emitter, so a pixel's samples jointly stratify each emitter.
struct SequencePoints {
    int samples;
    SequenceSample at;
    int count() const { return samples; }
    template <class Visit>
    void operator()(uint32_t emitter, Visit visit) const {
        for (int k = 0; k < samples; ++k) {
            const Vec2 u = sobol_2d(at.index * uint32_t(samples) + uint32_t(k), at.seed,
                                    kSobolEmitters + emitter);
            visit(u.x, u.y);
        }
    }
};

}  // namespace

Color DirectLighting::area_irradiance(const Vec3& p, const Vec3& n, int samples,
                                      uint32_t stream) const {
    return area_light(p, n, StratifiedPoints{samples, stream}, UnitResponse{}, no_point);
}

Color DirectLighting::irradiance(const Vec3& p, const Vec3& n, const DirectOptions& options,
                                 const SequenceSample& at) const {
    Color e(0.0f);
    if (options.punctual) e += punctual_irradiance(p, n);
    if (options.area_lights && has_area_lights())
        e += area_light(p, n, SequencePoints{options.samples, at}, UnitResponse{}, no_point);
    return e;
}

Color DirectLighting::area_reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                                     int samples, uint32_t stream, bool diffuse_only) const {
    const Frame frame = Frame::from_normal(n);
    const Vec3 wo_local = frame.to_local(wo);
    return area_light(
        p, n, StratifiedPoints{samples, stream},
        [&](const Vec3& l) {
            const Vec3 wi = frame.to_local(l);
            return diffuse_only ? bsdf.eval_diffuse(wo_local, wi) : bsdf.eval(wo_local, wi);
        },
        no_point);
}

Color DirectLighting::area_reflected_mis(const Vec3& p, const Vec3& n, const Vec3& wo,
                                         const Bsdf& bsdf, int samples, uint32_t stream,
                                         int bsdf_samples) const {
    const Frame frame = Frame::from_normal(n);
    const Vec3 wo_local = frame.to_local(wo);
    glm::dvec3 specular(0.0);
    // Uniform points on a triangle of area A: density d^2 / (cos_e A) per steradian, so one
    // point's estimate is f L cos_r / pdf = f L w A with w = cos_r cos_e / d^2.
    auto per_point = [&](const Emitter& em, const Vec3& l, double w, const Color& le, int count) {
        const Vec3 wi = frame.to_local(l);
        const Color f = bsdf.eval_specular(wo_local, wi);
        if (!(max_component(f) > 0.0f)) return;
        const double pdf_light = 1.0 / (w / double(wi.z) * double(em.area));  // per sr
        const double pdf_bsdf = bsdf.pdf_specular(wo_local, wi);
        const double mis = power_weight(count, pdf_light, bsdf_samples, pdf_bsdf);
        specular += glm::dvec3(f * le) * (w * double(em.area) * mis / double(count));
    };
    const Color diffuse = area_light(
        p, n, StratifiedPoints{samples, stream},
        [&](const Vec3& l) { return bsdf.eval_diffuse(wo_local, frame.to_local(l)); }, per_point);
    return diffuse + Color(specular);
}

float DirectLighting::emitter_pdf(uint32_t triangle, const Vec3& p, const Vec3& x) const {
    const Emitter* it = lights_.find_emitter(triangle);
    if (!it || !(it->area > 0.0f)) return 0.0f;
    const Vec3 d = x - p;
    const float dist2 = glm::dot(d, d);
    const float cos_e = std::abs(glm::dot(it->normal, d)) / std::sqrt(dist2);
    if (!(cos_e > 0.0f)) return 0.0f;
    return dist2 / (cos_e * it->area);
}

Color DirectLighting::reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                                const DirectOptions& options, uint32_t stream) const {
    if (bsdf.lambert_only()) return bsdf.base() * kInvPi * irradiance(p, n, options, stream);
    Color l_out(0.0f);
    if (options.punctual) l_out += punctual_reflected(p, n, wo, bsdf);
    if (options.area_lights && has_area_lights())
        l_out += area_reflected(p, n, wo, bsdf, options.samples, stream);
    return l_out;
}

}  // namespace pbgi
