#include "render/photon_density.h"

#include <algorithm>
#include <cmath>
// Ties between equally distant points go to the lower index, so estimates never depend on the
// search order.
#define NANOFLANN_FIRST_MATCH
#include <nanoflann.hpp>

namespace pbgi {
namespace {

// nanoflann's dataset adaptor over a positions array.
struct PositionsAdaptor {
    const std::vector<Vec3>* points;
    size_t kdtree_get_point_count() const { return points->size(); }
    float kdtree_get_pt(size_t i, size_t dim) const { return (*points)[i][int(dim)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
        return false;  // let the tree compute it
    }
};

using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PositionsAdaptor>,
                                        PositionsAdaptor, 3, uint32_t>;

// Biweight (quartic) weight of a point at squared distance d2 in a ball of squared radius r2.
// Smooth to its edge, so the surfels' lattice sums it as the plane integrates it: within 0.2% at
// r = 3 spacings (Epanechnikov's kink leaves 2-4% there, which biased the furnace).
inline float kernel(float d2, float r2) {
    const float w = std::max(0.0f, 1.0f - d2 / r2);
    return w * w;
}

}  // namespace

struct PhotonDensity::Impl {
    const PhotonMap& map;
    const std::vector<Vec3>& surfel_normals;
    const std::vector<float>& surfel_areas;
    PositionsAdaptor photons_adaptor, surfels_adaptor;
    Tree photons, surfels;
    Impl(const PhotonMap& m, const std::vector<Vec3>& sp, const std::vector<Vec3>& sn,
         const std::vector<float>& sa)
        : map(m),
          surfel_normals(sn),
          surfel_areas(sa),
          photons_adaptor{&m.positions},
          surfels_adaptor{&sp},
          photons(3, photons_adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)),
          surfels(3, surfels_adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
        photons.buildIndex();
        surfels.buildIndex();
    }

    // Whether a point at x with normal m lies in the receiver's plane and normal cone.
    static bool same_surface(const Vec3& x, const Vec3& m, const Vec3& p, const Vec3& n,
                             float max_offset, const DensityOptions& o) {
        return glm::dot(m, n) >= o.min_cos_normal && std::abs(glm::dot(x - p, n)) <= max_offset;
    }
};

PhotonDensity::PhotonDensity(const PhotonMap& map, const std::vector<Vec3>& surfel_positions,
                             const std::vector<Vec3>& surfel_normals,
                             const std::vector<float>& surfel_areas) {
    if (map.size() > 0 && !surfel_positions.empty())
        impl_ = std::make_unique<Impl>(map, surfel_positions, surfel_normals, surfel_areas);
}

PhotonDensity::~PhotonDensity() = default;

Color PhotonDensity::irradiance(const Vec3& p, const Vec3& n, const DensityOptions& options,
                                Color* schlick) const {
    if (schlick) *schlick = Color(0.0f);
    if (!impl_ || options.k < 1) return Color(0.0f);
    const size_t k = size_t(options.k);
    thread_local std::vector<uint32_t> index;
    thread_local std::vector<float> dist2;
    thread_local std::vector<std::pair<uint32_t, float>> near;
    index.resize(k);
    dist2.resize(k);
    nanoflann::KNNResultSet<float, uint32_t> result(k);
    result.init(index.data(), dist2.data());
    // Seeding the worst distance caps the search at max_radius (photons beyond never enter).
    const float r_max2 = options.max_radius * options.max_radius;
    dist2[k - 1] = r_max2;
    const float query[3] = {p.x, p.y, p.z};
    impl_->photons.findNeighbors(result, query, nanoflann::SearchParams());
    const size_t found = result.size();
    // The ball reaches the k-th photon when k were found, else the cap.
    float r2 = found == k ? std::min(dist2[k - 1], r_max2) : r_max2;
    nanoflann::SearchParams params;
    params.sorted = false;
    const PhotonMap& map = impl_->map;
    near.clear();
    if (r2 < options.min_radius * options.min_radius) {
        // Dense photons: the smallest ball, with every photon in it.
        r2 = options.min_radius * options.min_radius;
        impl_->photons.radiusSearch(query, r2, near, params);
    } else {
        for (size_t i = 0; i < found; ++i) near.emplace_back(index[i], dist2[i]);
    }
    if (!(r2 > 0.0f)) return Color(0.0f);
    const float max_offset = options.max_plane_offset * std::sqrt(r2);
    Color power(0.0f), power5(0.0f);
    for (const auto& [j, d2] : near) {
        if (!Impl::same_surface(map.positions[j], map.normals[j], p, n, max_offset, options))
            continue;
        const Color w = map.power[j] * kernel(d2, r2);
        power += w;
        power5 += w * map.schlick[j];
    }
    if (!(max_component(power) > 0.0f)) return Color(0.0f);
    // The surface area in the same ball, weighted alike.
    near.clear();
    impl_->surfels.radiusSearch(query, r2, near, params);
    double area = 0.0;
    for (const auto& [j, d2] : near) {
        if (!Impl::same_surface((*impl_->surfels_adaptor.points)[j], impl_->surfel_normals[j], p, n,
                                max_offset, options))
            continue;
        area += double(impl_->surfel_areas[j]) * double(kernel(d2, r2));
    }
    // The receiver itself is always inside (weight 1), so the area is never 0 but for a bad
    // surfel.
    if (!(area > 0.0)) return Color(0.0f);
    if (schlick) *schlick = power5 / float(area);
    return power / float(area);
}

size_t PhotonDensity::bytes() const {
    return impl_ ? impl_->photons.usedMemory(impl_->photons) +
                       impl_->surfels.usedMemory(impl_->surfels)
                 : 0;
}

}  // namespace pbgi
