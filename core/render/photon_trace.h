#pragma once
/// Photon tracing for Step I's photon route (cloud_light=photons): Jensen's global photon map
/// ("Realistic Image Synthesis Using Photon Mapping", 2001, ch. 5), here only to light the surfels
/// (Christensen 2008, sec. 7: PBGI as the final gather of a photon map). Photons leave every
/// emitter (punctual lights and emissive triangles) in proportion to its power, on Owen-scrambled
/// Sobol points (math/sobol.h), scatter by the glTF BRDF (material/bsdf) with unbiased Russian
/// roulette, and are stored from their second hit on: the first hit is direct light, which the
/// surfels compute exactly. A photon stored at hit k carries light that has reflected k - 1 times.
#include <cstdint>
#include <vector>

#include "lighting/light_set.h"
#include "raytrace/raytracer.h"
#include "scene/scene.h"
#include "util/progress.h"

namespace pbgi {

/// Stored photons as parallel arrays (linear Rec.709 RGB power, W per photon).
struct PhotonMap {
    std::vector<Vec3> positions;
    std::vector<Vec3> normals;  ///< unit geometric normal on the side the photon arrived from
    std::vector<Color> power;   ///< flux the photon carries onto the surface
    /// (1 - cos)^5 of its arrival angle: its weight in the Schlick moment of the irradiance,
    /// which a glossy surfel's diffuse lobe needs (Bsdf::diffuse_reflected)
    std::vector<float> schlick;
    size_t size() const { return positions.size(); }
    /// Bytes held by the arrays.
    size_t bytes() const { return size() * (2 * sizeof(Vec3) + sizeof(Color) + sizeof(float)); }
};

/// How many photons, and how far they go.
struct PhotonOptions {
    int64_t photons = 200000;  ///< photons emitted over all emitters together
    /// Surface hits a photon path may take; hits 2..max_hits are stored. 1 stores nothing. Russian
    /// roulette ends long paths, so a large value means "until absorbed".
    int max_hits = 2;
    uint32_t seed = 0;  ///< the Sobol scramble; the map is a pure function of the options
};

/// What the tracing did: counts, and the power balance the tests check.
struct PhotonTraceStats {
    int64_t emitted = 0;         ///< photons that left an emitter
    int64_t emitters = 0;        ///< emitters with power (punctual lights + emissive triangles)
    double emitter_power = 0.0;  ///< analytic luminance power of all emitters, W
    double emitted_power = 0.0;  ///< sum of the emitted photons' luminance power, W
    int64_t rays = 0;            ///< closest-hit rays traced
};

/// Analytic radiant power (W, RGB) of a punctual light: 4 pi I for a point, 2 pi I times the
/// integral of the spot falloff over cos(theta) for a spot. Directional lights: their irradiance
/// times the area of the disk that covers the scene's bounds (the disk photons leave from).
Color punctual_power(const PunctualLight& light, const Bounds3& scene_bounds);

/// Traces options.photons photons from the scene's lights (punctual lights and emitters with
/// power, in the LightSet's order) and returns the stored ones, in photon order (bit-identical
/// for any thread count). Polls `progress` for cancellation. Throws Canceled.
PhotonMap trace_photons(const LightSet& lights, const PhotonOptions& options,
                        PhotonTraceStats* stats = nullptr, Progress* progress = nullptr);
/// The same over a LightSet built here (for callers without a prepared scene).
PhotonMap trace_photons(const Scene& scene, const RayTracer& tracer, const PhotonOptions& options,
                        PhotonTraceStats* stats = nullptr, Progress* progress = nullptr);

}  // namespace pbgi
