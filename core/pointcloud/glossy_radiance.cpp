#include "pointcloud/glossy_radiance.h"

#include <algorithm>
#include <cmath>

#include "lighting/light_set.h"
#include "material/bsdf.h"
#include "util/parallel.h"

namespace pbgi {
namespace {

// The surfel's BRDF (material/bsdf.h) split as the HRA needs it: the GGX lobe, fitted by lobes,
// and a diffuse albedo for the reflected term.
struct SurfelBrdf {
    bool lambert = true;
    Color diffuse{0.0f};
    GgxLobe specular;
};

SurfelBrdf surfel_brdf(const SurfaceSample& s) {
    const Bsdf bsdf(s);
    SurfelBrdf b;
    b.lambert = bsdf.lambert_only();
    b.specular.f0 = bsdf.f0();
    b.specular.alpha = bsdf.alpha();
    // The diffuse lobe's Fresnel weight (1 - F(n.v)) (1 - F(n.l)) / (1 - f0) taken at normal
    // incidence, 1 - f0: the surfel's diffuse part must be one radiance for every direction.
    b.diffuse = b.lambert ? bsdf.diffuse_color() : bsdf.diffuse_color() * (Color(1.0f) - bsdf.f0());
    return b;
}

// Texture coordinate of point p on triangle t (barycentric interpolation).
Vec2 uv_at(const Scene& scene, uint32_t t, const Vec3& p) {
    const glm::uvec3& tri = scene.triangles[t];
    const Vec3 a = scene.positions[tri.x], e1 = scene.positions[tri.y] - a,
               e2 = scene.positions[tri.z] - a, d = p - a;
    const float d11 = glm::dot(e1, e1), d12 = glm::dot(e1, e2), d22 = glm::dot(e2, e2);
    const float dp1 = glm::dot(d, e1), dp2 = glm::dot(d, e2);
    const float den = d11 * d22 - d12 * d12;
    if (!(std::abs(den) > 0.0f)) return scene.uvs[tri.x];
    const float b1 = (d22 * dp1 - d12 * dp2) / den, b2 = (d11 * dp2 - d12 * dp1) / den;
    return (1.0f - b1 - b2) * scene.uvs[tri.x] + b1 * scene.uvs[tri.y] + b2 * scene.uvs[tri.z];
}

SurfaceSample surfel_material(const Scene& scene, const PointCloud& cloud, uint32_t i) {
    const uint32_t t = cloud.triangle[i];
    return evaluate_material(scene, t, uv_at(scene, t, cloud.positions[i]));
}

// The light arriving at surfel i (world directions): punctual lights exactly, emitters as
// shadow-tested point samples, each with its irradiance on a surface facing it.
void incident_light(const LightSet& lights, int area_samples, uint32_t stream, const Vec3& p,
                    const Vec3& n, std::vector<IncidentLight>& out) {
    out.clear();
    lights.visit_punctual(p, n, [&](const PunctualArrival& a) {
        out.push_back({a.l, a.normal_irradiance()});
    });
    if (!lights.can_pick_emitter() || area_samples <= 0) return;
    const int count =
        std::min(GlossyOptions::kMaxAreaSamples,
                 area_samples * int(std::min<size_t>(lights.pickable_emitters(), 1024)));
    uint32_t seed = hash_u32(stream ^ 0x68E31DA4u);
    for (int s = 0; s < count; ++s) {
        // Stratified over the power CDF, then a uniform point on the picked triangle.
        seed = hash_u32(seed + 0x9E3779B9u);
        const Emitter& em =
            lights.pick_emitter((double(s) + double(u32_to_unit(seed))) / double(count));
        const float u1 = u32_to_unit(hash_u32(seed ^ 0xB5297A4Du)),
                    u2 = u32_to_unit(hash_u32(seed ^ 0x1B56C4E9u));
        const float su = std::sqrt(u1);
        const Vec3 x = LightSet::point_on(em, 1.0f - su, u2 * su, (1.0f - u2) * su);
        const Vec3 d = x - p;
        const float dist2 = glm::dot(d, d);
        if (!(dist2 > 0.0f)) continue;
        const Vec3 l = d / std::sqrt(dist2);
        const float cos_e = -glm::dot(em.normal, l);
        if (glm::dot(n, l) <= 0.0f || (!em.double_sided && cos_e <= 0.0f)) continue;
        // Irradiance of this sample's share: Le cos_e / (pdf_area d^2 count), pdf_area =
        // luminance(Le) / total power.
        const float lum = em.luminance;
        if (!(lum > 0.0f) || lights.tracer().occluded(p, n, x)) continue;
        const float weight =
            float(lights.total_power() / (double(lum) * double(dist2) * double(count))) *
            std::abs(cos_e);
        out.push_back({l, em.radiance * weight});
    }
}

}  // namespace

bool scene_has_nondiffuse(const Scene& scene) {
    std::vector<bool> used(scene.materials.size(), false);
    for (uint32_t m : scene.triangle_material) used[m] = true;
    for (size_t m = 0; m < scene.materials.size(); ++m)
        if (used[m] && is_nondiffuse(scene.materials[m])) return true;
    return false;
}

GlossyStats mark_glossy_surfels(const Scene& scene, const GlossyOptions& options,
                                PointCloud& cloud) {
    GlossyStats stats;
    cloud.glossy.clear();
    cloud.lobe_offset.clear();
    cloud.lobes.clear();
    if (!scene_has_nondiffuse(scene)) return stats;
    stats.mode = options.black ? 1 : 2;
    std::vector<uint8_t> is_glossy(cloud.size(), 0);
    parallel_for(int64_t(cloud.size()), 1024, [&](int64_t b, int64_t e) {
        for (int64_t ii = b; ii < e; ++ii) {
            const uint32_t i = uint32_t(ii);
            if (!is_nondiffuse(scene.materials[scene.triangle_material[cloud.triangle[i]]]))
                continue;
            const SurfelBrdf brdf = surfel_brdf(surfel_material(scene, cloud, i));
            if (brdf.lambert) continue;
            is_glossy[i] = 1;
            cloud.albedo[i] = options.black ? Color(0.0f) : brdf.diffuse;
        }
    });
    for (uint8_t g : is_glossy) stats.surfels += g;
    if (options.black) return stats;
    for (uint32_t i = 0; i < uint32_t(cloud.size()); ++i)
        if (is_glossy[i]) cloud.glossy.push_back(i);
    cloud.lobe_offset.assign(cloud.glossy.size() + 1, 0);
    return stats;
}

SurfaceSample glossy_surfel_material(const Scene& scene, const PointCloud& cloud, uint32_t i) {
    return surfel_material(scene, cloud, i);
}

Color glossy_surfel_diffuse_direct(const Scene& scene, const LightSet& set,
                                   const DirectLighting& lights, const DirectOptions& direct,
                                   const PointCloud& cloud, uint32_t i, uint32_t stream) {
    const Bsdf bsdf(surfel_material(scene, cloud, i));
    if (!(max_component(bsdf.diffuse_color()) > 0.0f)) return Color(0.0f);
    const Vec3 p = cloud.positions[i], n = cloud.normals[i];
    const Frame frame = Frame::from_normal(n);
    const Vec3 up(0.0f, 0.0f, 1.0f);  // wo = n: the outgoing weight is 1 there
    Color l(0.0f);
    if (direct.punctual)
        set.visit_punctual(p, n, [&](const PunctualArrival& a) {
            l += bsdf.eval_diffuse(up, frame.to_local(a.l)) * a.irradiance();
        });
    if (direct.area_lights && lights.has_area_lights())
        l += lights.area_reflected(p, n, n, bsdf, direct.samples, stream, /*diffuse_only=*/true);
    return l * (20.0f / 21.0f);
}

void glossy_diffuse_indirect(const Scene& scene, const PointCloud& cloud,
                             const std::vector<Color>& e, const std::vector<Color>& e5,
                             std::vector<Color>& reflected) {
    const Vec3 up(0.0f, 0.0f, 1.0f);  // wo = n, then the outgoing weight's mean (20/21)
    for (uint32_t i : cloud.glossy) {
        const Bsdf bsdf(surfel_material(scene, cloud, i));
        reflected[i] = max_component(bsdf.diffuse_color()) > 0.0f
                           ? bsdf.diffuse_reflected(up, e[i], e5[i]) * (20.0f / 21.0f)
                           : Color(0.0f);
    }
}

GgxLobe glossy_specular(const Scene& scene, const PointCloud& cloud, uint32_t i) {
    return surfel_brdf(surfel_material(scene, cloud, i)).specular;
}

void fit_incident_lobes(const GgxLobe& specular, const std::vector<IncidentLight>& lights, int keep,
                        std::vector<VmfLobe>& out) {
    const size_t first = out.size();
    for (const IncidentLight& l : lights) {
        const VmfLobe v = fit_ggx_lobe(specular, l.wi, l.irradiance);
        if (vmf_weight(v) > 0.0f) out.push_back(v);
    }
    if (out.size() - first <= size_t(std::max(0, keep))) return;
    // Strongest `keep` first; the tail folds into one lobe by moment matching, O(n).
    std::sort(out.begin() + std::ptrdiff_t(first), out.end(),
              [](const VmfLobe& a, const VmfLobe& b) { return vmf_weight(a) > vmf_weight(b); });
    const size_t tail = first + size_t(std::max(0, keep));
    VmfLobe rest = out[tail];
    for (size_t j = tail + 1; j < out.size(); ++j) rest = vmf_merge(rest, out[j]);
    out.resize(tail);
    out.push_back(rest);
}

void add_glossy_counts(const GlossyStats& stats, const PointCloud& cloud,
                       std::map<std::string, double>& counts) {
    counts["nondiffuse"] = double(stats.mode);
    counts["glossy_surfels"] = double(stats.surfels);
    if (stats.mode != 2 || stats.surfels == 0) return;
    counts["glossy_lobes"] = double(stats.lobes);
    counts["glossy_incident_samples"] = double(stats.incident);
    counts["hra_fit_error"] = stats.fit_error;
    counts["hra_fit_energy"] = stats.fit_energy;
    counts["hra_fit_measured"] = double(stats.measured);
    counts["glossy_bytes"] = double(cloud.glossy_bytes());
    counts["bytes_per_glossy_surfel"] = double(cloud.glossy_bytes()) / double(stats.surfels);
}

void fit_glossy_lobes(const LightSet& lights, const GlossyOptions& options, bool sample_area_lights,
                      PointCloud& cloud, GlossyStats& stats) {
    const size_t ng = cloud.glossy.size();
    if (ng == 0) return;
    const Scene& scene = lights.scene();
    const int area = sample_area_lights ? options.area_samples : 0;
    const size_t k = size_t(std::max(1, options.max_lobes));
    // Fixed K slots per surfel while fitting (written by index), compacted afterwards.
    std::vector<VmfLobe> slots(ng * k);
    std::vector<uint8_t> counts(ng, 0);
    std::vector<int64_t> incident(ng, 0);
    const size_t stride = std::max<size_t>(1, ng / size_t(GlossyOptions::kErrorSurfels));
    const size_t measured = (ng + stride - 1) / stride;
    std::vector<double> err2(measured, 0.0), ref2(measured, 0.0), ea(measured, 0.0),
        er(measured, 0.0);
    parallel_for(int64_t(ng), 64, [&](int64_t b, int64_t e) {
        std::vector<IncidentLight> world, local;
        std::vector<VmfLobe> lobes;
        for (int64_t gi = b; gi < e; ++gi) {
            const size_t g = size_t(gi);
            const uint32_t i = cloud.glossy[g];
            const Vec3 p = cloud.positions[i], n = cloud.normals[i];
            const SurfelBrdf brdf = surfel_brdf(surfel_material(scene, cloud, i));
            incident_light(lights, area, i ^ options.seed * 0x9E3779B9u, p, n, world);
            incident[g] = int64_t(world.size());
            const Frame frame = Frame::from_normal(n);
            local.clear();
            lobes.clear();
            for (const IncidentLight& l : world) {
                local.push_back({frame.to_local(l.wi), l.irradiance});
                VmfLobe v = fit_ggx_lobe(brdf.specular, local.back().wi, l.irradiance);
                if (vmf_weight(v) > 0.0f) lobes.push_back(v);
            }
            vmf_reduce(lobes, int(k));
            if (g % stride == 0) {
                // The merged lobes against the exact GGX reflection of the same light.
                const LobeFitError fe = ggx_fit_error(brdf.specular, local, lobes, 16);
                const size_t m = g / stride;
                err2[m] = fe.error2;
                ref2[m] = fe.exact2;
                ea[m] = fe.approx_energy;
                er[m] = fe.exact_energy;
            }
            for (size_t j = 0; j < lobes.size(); ++j) {
                VmfLobe w = lobes[j];
                w.mean = glm::normalize(frame.to_world(w.mean));
                slots[g * k + j] = w;
            }
            counts[g] = uint8_t(lobes.size());
        }
    });
    cloud.lobe_offset.assign(ng + 1, 0);
    cloud.lobes.clear();
    for (size_t g = 0; g < ng; ++g) {
        cloud.lobes.insert(cloud.lobes.end(), slots.begin() + std::ptrdiff_t(g * k),
                           slots.begin() + std::ptrdiff_t(g * k + counts[g]));
        cloud.lobe_offset[g + 1] = uint32_t(cloud.lobes.size());
        stats.incident += incident[g];
    }
    stats.lobes = int64_t(cloud.lobes.size());
    double se = 0, sr = 0, sa = 0, sx = 0;
    for (size_t m = 0; m < measured; ++m) {
        se += err2[m];
        sr += ref2[m];
        sa += ea[m];
        sx += er[m];
    }
    stats.measured = int64_t(measured);
    stats.fit_error = sr > 0 ? std::sqrt(se / sr) : 0.0;
    stats.fit_energy = sx > 0 ? sa / sx : 0.0;
}

}  // namespace pbgi
