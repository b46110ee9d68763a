#pragma once
/// Direct lighting at a surface point: exact shadowed punctual lights, and emissive triangles as
/// area lights. Camera points and surfels share this code, so Step I and the image agree.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "lighting/light_set.h"
#include "material/bsdf.h"

namespace pbgi {

/// Which light sources direct lighting includes.
struct DirectOptions {
    int samples = 16;         ///< shadow-ray samples per emissive triangle (stratified)
    bool punctual = true;     ///< KHR_lights_punctual lights
    bool area_lights = true;  ///< emissive triangles sampled with shadow rays
};

/// Where a camera sample draws its emitter points: sample `index` of the pixel's Owen-scrambled
/// Sobol sequence `seed` (math/sobol.h).
struct SequenceSample {
    uint32_t seed;
    uint32_t index;
};

/// Direct-light queries over a scene's LightSet.
class DirectLighting {
  public:
    /// Keeps a reference to `lights` (it must outlive this).
    explicit DirectLighting(const LightSet& lights);

    /// Irradiance (W/m^2 per channel) arriving at p on the side of unit normal n. `stream` selects
    /// the deterministic sample pattern (a pixel or surfel id).
    Color irradiance(const Vec3& p, const Vec3& n, const DirectOptions& options,
                     uint32_t stream) const;
    /// The same for camera samples: emitter points from the pixel's low-discrepancy sequence, so
    /// the pixel's samples stratify every emitter together (penumbras converge faster than 1/N).
    Color irradiance(const Vec3& p, const Vec3& n, const DirectOptions& options,
                     const SequenceSample& at) const;
    /// Punctual lights only.
    Color punctual_irradiance(const Vec3& p, const Vec3& n) const;
    /// Emissive triangles only: analytic unoccluded irradiance (Lambert's polygon formula on the
    /// part above the receiver's horizon) times a shadow-ray estimate of the visible fraction.
    Color area_irradiance(const Vec3& p, const Vec3& n, int samples, uint32_t stream) const;

    /// Radiance reflected towards unit world direction wo (from p to the viewer) by a surface
    /// with `bsdf` at p, shading normal n, from the lights `options` selects. Lambert: exactly
    /// base / pi x irradiance(). Otherwise punctual lights are exact (f cos E) and emitters use
    /// the same stratified points as area_irradiance, weighted by f.
    Color reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                    const DirectOptions& options, uint32_t stream) const;
    /// Punctual lights only: sum of f(wo, l) cos E_light.
    Color punctual_reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf) const;
    /// Emissive triangles only: the analytic unoccluded irradiance times the geometry-weighted
    /// mean over stratified points of f x visibility x radiance (area_irradiance with f = 1).
    Color area_reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                         int samples, uint32_t stream, bool diffuse_only = false) const;

    /// Emissive triangles' light reflected by a glossy `bsdf` at p towards wo, for a caller that
    /// also traces `bsdf_samples` GGX samples (Bsdf::sample_specular) and meets emitters with them:
    /// the diffuse part as area_reflected(diffuse_only), plus the specular part by uniform points
    /// on each triangle, weighted by the power heuristic against those GGX samples (Veach 1997,
    /// sec. 9.2), on the same points and shadow rays. The caller weights an emitter it meets
    /// with the complement, from emitter_pdf().
    Color area_reflected_mis(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                             int samples, uint32_t stream, int bsdf_samples) const;
    /// Density per steradian with which area_reflected_mis picks the direction from p to point x
    /// of emissive triangle `triangle`, per point (uniform on its area); 0 for other triangles.
    float emitter_pdf(uint32_t triangle, const Vec3& p, const Vec3& x) const;
    /// Points area_reflected_mis (and area_reflected) take per triangle for `samples`.
    static int points_per_emitter(int samples) {
        const int grid = std::max(1, int(std::ceil(std::sqrt(float(std::max(samples, 1))))));
        return grid * grid;
    }

    bool has_area_lights() const { return !lights_.emitters().empty(); }
    size_t emitter_count() const { return lights_.emitters().size(); }

  private:
    /// Lambert's polygon irradiance of each emitter times its visible fraction, estimated at the
    /// points `points(emitter, visit)` yields (unit-square coordinates, `points.count()` per
    /// emitter), each point's radiance scaled by response(l), l the unit direction to it;
    /// per_point(emitter, l, cos_r cos_e / d^2, radiance, count) is called at each visible point.
    template <class Points, class Response, class PerPoint>
    Color area_light(const Vec3& p, const Vec3& n, Points points, Response response,
                     PerPoint per_point) const;
    const LightSet& lights_;
};

}  // namespace pbgi
