#pragma once
/// Density estimation over a photon map (Jensen 2001, ch. 7), on surfels: the irradiance at a
/// surfel is the photons' power around it over the surface area around it, both in the same
/// ball (radius: the k-th nearest photon, at most max_radius) and both weighted by the same
/// biweight kernel, E = sum(w Phi) / sum(w A). The area comes from the surfels themselves,
/// which tile the surfaces exactly, instead of pi r^2: a ball that crosses an edge or a crease
/// loses photons and area alike, so the estimate has no boundary bias (the classic photon map
/// darkens corners). Only photons and surfels in the receiver's own plane and normal cone count,
/// so light on the other side of a thin wall or a crossing surface stays there. The neighbour
/// searches are nanoflann k-d trees.
#include <memory>
#include <vector>

#include "render/photon_trace.h"

namespace pbgi {

/// Which photons and surfels an estimate takes.
struct DensityOptions {
    int k = 100;              ///< nearest photons searched; they set the ball's radius
    float max_radius = 1.0f;  ///< world units; the ball never grows past this
    /// World units; the ball never shrinks below this, so it holds enough surfels to measure the
    /// area (3 surfel spacings; all photons inside count then, however many)
    float min_radius = 0.0f;
    float min_cos_normal = 0.8f;     ///< a point's normal within this cosine of the receiver's
    float max_plane_offset = 0.25f;  ///< |distance off the receiver's plane| / r, at most
};

/// Points with normals and weights (photons: power; surfels: area) in a k-d tree. Queries are
/// thread-safe.
class PhotonDensity {
  public:
    /// Builds the trees over `map` and over the surfels (positions, normals, areas), which must
    /// outlive this.
    PhotonDensity(const PhotonMap& map, const std::vector<Vec3>& surfel_positions,
                  const std::vector<Vec3>& surfel_normals, const std::vector<float>& surfel_areas);
    ~PhotonDensity();
    PhotonDensity(const PhotonDensity&) = delete;
    PhotonDensity& operator=(const PhotonDensity&) = delete;

    /// Irradiance (W/m^2, RGB) arriving at p on the side of unit normal n; with `schlick`, also
    /// its Schlick moment (the same estimate of the photons' power x (1 - cos)^5).
    Color irradiance(const Vec3& p, const Vec3& n, const DensityOptions& options,
                     Color* schlick = nullptr) const;
    /// Bytes of the trees' indices (not the points).
    size_t bytes() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace pbgi
