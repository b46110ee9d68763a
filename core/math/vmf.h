#pragma once
/// Von Mises-Fisher (vMF) lobes: the Hemispherical Radiance Approximation (HRA) of non-diffuse
/// surfels in NDPBGI (Daemen 2014, "The Non Diffuse PBGI algorithm"). A lobe is a normalised vMF
/// density on the sphere scaled by an RGB amplitude, so its integral over the sphere is exactly its
/// amplitude; merging by moment matching (Banerjee et al. 2005) therefore conserves energy.
#include <cstdint>
#include <vector>

#include "math/vecmath.h"

namespace pbgi {

/// One lobe: amplitude x vMF density(mean, sharpness). Units of amplitude: whatever the caller
/// integrates (radiance x sr for a surfel's HRA, area x radiance x sr for a cluster's).
struct VmfLobe {
    Color amplitude{0.0f};
    Vec3 mean{0.0f, 0.0f, 1.0f};  ///< unit
    float sharpness = 0.0f;       ///< kappa >= 0; 0 = uniform over the sphere
};

/// The normalised vMF density at cos(angle to the mean): kappa / (2 pi (1 - e^{-2 kappa}))
/// e^{kappa (cos - 1)}, the overflow-free form; 1 / (4 pi) as kappa -> 0.
float vmf_density(float kappa, float cos_to_mean);

/// The lobe's value in unit direction w.
inline Color vmf_eval(const VmfLobe& lobe, const Vec3& w) {
    return lobe.amplitude * vmf_density(lobe.sharpness, glm::dot(lobe.mean, w));
}

/// The lobe's mean over directions spread about w with angular variance `spread2` (rad^2 per
/// axis): a vMF is near a Gaussian of variance 1 / kappa per axis, so the mean is the lobe with
/// 1 / kappa + spread2 (amplitude kept). spread2 = 0 is vmf_eval exactly.
inline Color vmf_eval_spread(const VmfLobe& lobe, const Vec3& w, float spread2) {
    const float kappa = lobe.sharpness / (1.0f + lobe.sharpness * spread2);
    return lobe.amplitude * vmf_density(kappa, glm::dot(lobe.mean, w));
}

/// Angular spread (rad^2) for a lobe on a disk of `area` seen by a receiver at squared distance
/// dist2 and cosine cos_e: the footprint's mean squared angular radius, r^2 (1 + cos_e^2) /
/// (2 dist2), four times the disk's own per-axis variance. Summed over a tiling of such surfels, a
/// lobe spread this wide integrates to within 1% (tests/unit/test_nondiffuse.cpp); the disk's
/// variance alone still leaves 46% aliasing, the centres alone 355%.
inline float vmf_disk_spread(float area, float dist2, float cos_e) {
    return area * kInvPi * (1.0f + cos_e * cos_e) / (2.0f * dist2);
}

/// Mean resultant length A(kappa) = coth(kappa) - 1/kappa of a vMF: |E[w]|, in [0, 1).
float vmf_mean_resultant(float kappa);

/// Sharpness from a mean resultant length r in [0, 1) (Banerjee et al. 2005:
/// kappa = r (3 - r^2) / (1 - r^2)), clamped to kMaxSharpness.
float vmf_sharpness_from_resultant(float r);

/// Sharpest lobe kept (about 1.6 degrees wide); mirror-like surfaces are clamped to it.
constexpr float kMaxVmfSharpness = 2.0e4f;

/// Weight a lobe has in moment matching: the luminance of its amplitude (never negative).
inline float vmf_weight(const VmfLobe& lobe) { return std::max(0.0f, luminance(lobe.amplitude)); }

/// Moment-matching merge: amplitudes add (energy conserved exactly), the mean resultant vectors
/// average with the amplitudes' luminance as weights, and kappa follows from the averaged length.
VmfLobe vmf_merge(const VmfLobe& a, const VmfLobe& b);

/// What merging a and b loses of their directional concentration, as a fraction of their
/// combined weighted resultant length: 0 for identical lobes, 1 for opposite equal ones.
float vmf_merge_cost(const VmfLobe& a, const VmfLobe& b);

/// Reduces `lobes` to at most `max_lobes` by merging, greedily, the pair with the least
/// vmf_merge_cost. Returns the largest merge cost incurred (0 when nothing was merged). Energy
/// (the sum of amplitudes) is conserved. Zero-weight lobes are dropped first.
float vmf_reduce(std::vector<VmfLobe>& lobes, int max_lobes);

/// Order-2 SH coefficients (the basis of octree/spherical_harmonics.h, same ordering) of a lobe,
/// per channel, added into c[3][9]: amplitude x a_l(kappa) x Y_lm(mean), a_0 = 1, a_1 = A(kappa),
/// a_2 = 1 - 3 A(kappa) / kappa (ratios of modified Bessel functions).
void vmf_add_sh(const VmfLobe& lobe, float c[3][9]);

/// The exact GGX specular lobe, glTF metallic-roughness style: D_GGX x height-correlated Smith
/// visibility x Schlick Fresnel / (4 cos_i cos_o) (glTF 2.0 spec, appendix B).
struct GgxLobe {
    float alpha = 0.25f;  ///< roughness^2, clamped to kMinGgxAlpha
    Color f0{0.04f};      ///< Fresnel at normal incidence
    /// BRDF value for unit directions in the local frame (z = normal), wi towards the light.
    Color eval(const Vec3& wi, const Vec3& wo) const;
};

/// Smallest alpha the fit and the lobe accept (a perfect mirror is not representable).
constexpr float kMinGgxAlpha = 1.0e-3f;

/// A GGX reflection lobe fitted as one vMF lobe. For light arriving from local direction wi
/// (z = normal) with irradiance `irradiance` on a surface facing it (W/m^2, before the cosine),
/// the reflected radiance L(wo) = f(wi, wo) irradiance cos_i is approximated by one lobe whose
/// mean (in the plane of incidence) and sharpness minimise the L2 error over the hemisphere, and
/// whose amplitude makes its integral over the hemisphere equal the exact integral of L (F0 via
/// the split Schlick integral). Moment matching would fit GGX's long tail and come out far too
/// wide. Tabulated over (cos_i, roughness), bilinear. Returned in the local frame.
VmfLobe fit_ggx_lobe(const GgxLobe& lobe, const Vec3& wi, const Color& irradiance);

/// Size of the GGX fit table: entries over cos_i (rows) x roughness (columns).
constexpr int kGgxFitCos = 24, kGgxFitRough = 24;

/// Recomputes the table fit_ggx_lobe interpolates (per entry: the lobe's energy integrals with
/// and without the Schlick term, the fitted mean's elevation and log kappa; ~1 s). The shipped
/// table, math/vmf_fit_table.inc, is its output (`pbgi_vmf_bench --table` prints it).
std::vector<float> compute_ggx_fit_table();

/// Accuracy of an approximation of a reflected-radiance lobe, by quadrature over the hemisphere.
struct LobeFitError {
    double relative_l2 = 0;   ///< sqrt(int (approx - exact)^2) / sqrt(int exact^2), luminance
    double energy_ratio = 0;  ///< int approx / int exact, luminance
    /// The integrals themselves (of squared error, squared exact, approx, exact), to pool them.
    double error2 = 0, exact2 = 0, approx_energy = 0, exact_energy = 0;
};

/// Light arriving from local direction wi (unit, z = normal) with irradiance `irradiance` on a
/// surface facing it.
struct IncidentLight {
    Vec3 wi;
    Color irradiance;
};

/// Error of `approx` (local frame) against the exact GGX reflection of `lights` (the sum of
/// f(wi, wo) irradiance cos_i over them), over the hemisphere of wo: n x n stratified directions
/// per light in its half-vector space plus n x n uniform ones, combined by the balance heuristic,
/// so sharp and wide lobes are both resolved.
LobeFitError ggx_fit_error(const GgxLobe& lobe, const std::vector<IncidentLight>& lights,
                           const std::vector<VmfLobe>& approx, int n = 128);

}  // namespace pbgi
