#pragma once
/// Density estimation over a photon map (Jensen 2001, eq. 7.6): the irradiance at a point is the
/// power of the photons around it over the area they cover, E = sum(Phi) / (pi r^2), with r the
/// distance to the k-th nearest photon (at most max_radius). Only photons in the receiver's own
/// plane and normal cone count, so light on the other side of a thin wall or on a nearby crossing
/// surface stays there. The neighbour search is nanoflann's k-d tree.
#include <memory>

#include "render/photon_trace.h"

namespace pbgi {

/// Which photons an estimate takes.
struct DensityOptions {
    int k = 64;               ///< nearest photons searched
    float max_radius = 1.0f;  ///< world units; the disk never grows past this
    float min_cos_normal =
        0.8f;  ///< a photon's surface normal within this cosine of the receiver's
    float max_plane_offset = 0.25f;  ///< |distance off the receiver's plane| / r, at most
};

/// A k-d tree over a photon map's positions; queries are thread-safe.
class PhotonDensity {
  public:
    /// Builds the tree over `map`, which must outlive this.
    explicit PhotonDensity(const PhotonMap& map);
    ~PhotonDensity();
    PhotonDensity(const PhotonDensity&) = delete;
    PhotonDensity& operator=(const PhotonDensity&) = delete;

    /// Irradiance (W/m^2, RGB) arriving at p on the side of unit normal n.
    Color irradiance(const Vec3& p, const Vec3& n, const DensityOptions& options) const;
    /// Bytes of the tree's index (not the map).
    size_t bytes() const;

  private:
    struct Impl;
    const PhotonMap& map_;
    std::unique_ptr<Impl> impl_;
};

}  // namespace pbgi
