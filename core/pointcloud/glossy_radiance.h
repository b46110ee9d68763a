#pragma once
/// Step I for non-diffuse surfaces (NDPBGI, Daemen 2014): which surfels are glossy, and each one's
/// Hemispherical Radiance Approximation (HRA) = diffuse radiance + up to K vMF lobes fitted to the
/// light it reflects. Classic PBGI makes them black surfels that only occlude.
#include <cstdint>
#include <map>
#include <string>

#include "lighting/direct.h"
#include "lighting/light_set.h"
#include "pointcloud/point_cloud.h"
#include "raytrace/raytracer.h"
#include "scene/scene.h"

namespace pbgi {

/// How glossy surfels are represented.
struct GlossyOptions {
    bool black = false;    ///< classic PBGI: no outgoing light at all (they still occlude)
    int max_lobes = 3;     ///< K: lobes kept per surfel after merging
    int area_samples = 4;  ///< points per emissive triangle (at most kMaxAreaSamples in all)
    uint32_t seed = 0;
    static constexpr int kMaxAreaSamples = 64;
    /// Surfels whose HRA error is measured (evenly spread over the glossy ones).
    static constexpr int kErrorSurfels = 256;
};

/// What the fit did, for the stats report.
struct GlossyStats {
    int mode = 0;           ///< 0 off (no non-diffuse material), 1 black, 2 vmf
    int64_t surfels = 0;    ///< glossy surfels
    int64_t lobes = 0;      ///< lobes stored in all
    int64_t incident = 0;   ///< incident light samples fitted, before merging
    double fit_error = 0;   ///< relative L2 (luminance) of the specular HRA vs exact GGX
    double fit_energy = 0;  ///< integral of HRA / integral of exact, over measured surfels
    int64_t measured = 0;   ///< surfels measured
};

/// True when any material of the scene is non-diffuse (else nondiffuse is `off`).
bool scene_has_nondiffuse(const Scene& scene);

/// After placement: finds the glossy surfels (their shading-point BRDF is not pure Lambert). With
/// `black` their albedo becomes 0, so the bake gives them no reflected light; otherwise their
/// albedo becomes the BRDF's diffuse colour and they enter cloud.glossy (lobes still empty).
/// Leaves the cloud of a scene without non-diffuse materials untouched (mode off).
GlossyStats mark_glossy_surfels(const Scene& scene, const GlossyOptions& options,
                                PointCloud& cloud);

/// Fits each glossy surfel's lobes to the direct light of `lights`: one lobe per visible punctual
/// light around its mirror direction, and one per shadow-tested point sampled on the emissive
/// triangles (with `sample_area_lights`), merged to K by moment matching. Measures the HRA error on
/// up to kErrorSurfels surfels against the exact GGX reflection of the same incident light.
void fit_glossy_lobes(const LightSet& lights, const GlossyOptions& options, bool sample_area_lights,
                      PointCloud& cloud, GlossyStats& stats);

/// Direct light that glossy surfels with a diffuse part reflect diffusely, written over
/// reflected[i] (which holds albedo / pi x irradiance): the BRDF's diffuse lobe weights incident
/// light by 1 - F(n.l), so it is c_diff (1 - f0) / pi x (E - E5) (E5 the irradiance's Schlick
/// moment, from area_reflected's diffuse part), times 20/21, the cosine-weighted mean of the
/// outgoing weight (1 - F(n.v)) / (1 - f0): one radiance for every direction. stream_of(i) is
/// surfel i's light-sampling stream.
template <class StreamOf>
void glossy_diffuse_direct(const Scene& scene, const LightSet& set, const DirectLighting& lights,
                           const DirectOptions& direct, const PointCloud& cloud, StreamOf stream_of,
                           std::vector<Color>& reflected);

/// Indirect light (irradiance e, its Schlick moment e5) that glossy surfels with a diffuse part
/// reflect diffusely, written over reflected[i]: c_diff (1 - f0) / pi x (e - e5) x 20/21, as
/// glossy_diffuse_direct does for direct light (bounces >= 2; albedo / pi x e before).
void glossy_diffuse_indirect(const Scene& scene, const PointCloud& cloud,
                             const std::vector<Color>& e, const std::vector<Color>& e5,
                             std::vector<Color>& reflected);

/// The GGX lobe of glossy surfel i's BRDF (at its shading point).
GgxLobe glossy_specular(const Scene& scene, const PointCloud& cloud, uint32_t i);

/// Lobes fitted to light arriving from `lights` (local frame, z = normal), appended to `out`:
/// the `keep` strongest one lobe each, the rest merged into one lobe (energy kept).
void fit_incident_lobes(const GgxLobe& specular, const std::vector<IncidentLight>& lights, int keep,
                        std::vector<VmfLobe>& out);

/// Adds the stats report's counts: nondiffuse (0 off, 1 black, 2 vmf), glossy_surfels and, with
/// lobes, glossy_lobes, glossy_incident_samples, hra_fit_error, hra_fit_energy,
/// bytes_per_glossy_surfel.
void add_glossy_counts(const GlossyStats& stats, const PointCloud& cloud,
                       std::map<std::string, double>& counts);

/// Surfel i's material at its shading point.
SurfaceSample glossy_surfel_material(const Scene& scene, const PointCloud& cloud, uint32_t i);

/// glossy_diffuse_direct at one surfel (0 when its BRDF has no diffuse part).
Color glossy_surfel_diffuse_direct(const Scene& scene, const LightSet& set,
                                   const DirectLighting& lights, const DirectOptions& direct,
                                   const PointCloud& cloud, uint32_t i, uint32_t stream);

template <class StreamOf>
void glossy_diffuse_direct(const Scene& scene, const LightSet& set, const DirectLighting& lights,
                           const DirectOptions& direct, const PointCloud& cloud, StreamOf stream_of,
                           std::vector<Color>& reflected) {
    for (uint32_t i : cloud.glossy)
        reflected[i] =
            glossy_surfel_diffuse_direct(scene, set, lights, direct, cloud, i, stream_of(i));
}

}  // namespace pbgi
