#include "render/photon_density.h"

#include <algorithm>
#include <cmath>
// Ties between equally distant photons go to the lower index, so estimates never depend on
// the search order.
#define NANOFLANN_FIRST_MATCH
#include <nanoflann.hpp>
#include <vector>

namespace pbgi {
namespace {

// nanoflann's dataset adaptor over the map's positions.
struct PositionsAdaptor {
    const std::vector<Vec3>& points;
    size_t kdtree_get_point_count() const { return points.size(); }
    float kdtree_get_pt(size_t i, size_t dim) const { return points[i][int(dim)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
        return false;  // let the tree compute it
    }
};

using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PositionsAdaptor>,
                                        PositionsAdaptor, 3, uint32_t>;

}  // namespace

struct PhotonDensity::Impl {
    PositionsAdaptor adaptor;
    Tree tree;
    explicit Impl(const PhotonMap& map)
        : adaptor{map.positions}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
        tree.buildIndex();
    }
};

PhotonDensity::PhotonDensity(const PhotonMap& map) : map_(map) {
    if (map.size() > 0) impl_ = std::make_unique<Impl>(map);
}

PhotonDensity::~PhotonDensity() = default;

Color PhotonDensity::irradiance(const Vec3& p, const Vec3& n, const DensityOptions& options) const {
    if (!impl_ || options.k < 1) return Color(0.0f);
    const size_t k = size_t(options.k);
    thread_local std::vector<uint32_t> index;
    thread_local std::vector<float> dist2;
    index.resize(k);
    dist2.resize(k);
    nanoflann::KNNResultSet<float, uint32_t> result(k);
    result.init(index.data(), dist2.data());
    // Seeding the worst distance caps the search at max_radius (photons beyond never enter).
    const float r_max2 = options.max_radius * options.max_radius;
    dist2[k - 1] = r_max2;
    const float query[3] = {p.x, p.y, p.z};
    impl_->tree.findNeighbors(result, query, nanoflann::SearchParams());
    const size_t found = result.size();
    // The disk reaches the k-th photon when k were found, else the cap.
    const float r2 = found == k ? std::min(dist2[k - 1], r_max2) : r_max2;
    if (!(r2 > 0.0f)) return Color(0.0f);
    const float max_offset = options.max_plane_offset * std::sqrt(r2);
    Color sum(0.0f);
    for (size_t i = 0; i < found; ++i) {
        const uint32_t j = index[i];
        if (glm::dot(map_.normals[j], n) < options.min_cos_normal) continue;
        if (std::abs(glm::dot(map_.positions[j] - p, n)) > max_offset) continue;
        sum += map_.power[j];
    }
    return sum / (kPi * r2);
}

size_t PhotonDensity::bytes() const { return impl_ ? impl_->tree.usedMemory(impl_->tree) : 0; }

}  // namespace pbgi
