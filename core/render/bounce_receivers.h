#pragma once
/// Where the surfel bounces of Step I gather (bounces >= 2). Light after a bounce is smooth, and
/// gathering it at every surfel was nearly all of a multi-bounce bake, so the bounces gather at a
/// subset of the surfels, the receivers, and interpolate their irradiance to the others on the
/// same surface (the irradiance-caching argument, Ward 1988, applied to the cloud itself). A
/// surfel no receiver can stand for (a crease, a step, a thin part) is a receiver itself, so
/// nothing is extrapolated across geometry.
#include <cstdint>
#include <vector>

#include "math/vecmath.h"
#include "pointcloud/point_cloud.h"

namespace pbgi {

/// The receivers of a cloud and each other surfel's interpolation weights. Depends on the
/// geometry only, so one plan serves every bounce.
class BounceReceivers {
  public:
    /// Receivers at least `spacing` apart, in units of the cloud's mean surfel spacing
    /// (sqrt(area / count)), picked greedily in the cloud's (Morton) order. spacing <= 1: every
    /// surfel is a receiver and interpolate() is the identity.
    static BounceReceivers plan(const PointCloud& cloud, double spacing);

    /// Surfel indices that gather, ascending.
    const std::vector<uint32_t>& receivers() const { return receivers_; }
    /// Irradiance at every surfel from `at_receivers` (one per receivers() entry, in order):
    /// receivers keep theirs; the others take a normalised weighted mean of nearby ones.
    void interpolate(const std::vector<Color>& at_receivers, std::vector<Color>& out) const;

    /// A receiver stands for surfel i when its normal is within acos(kMinNormalCos) of i's and
    /// it lies near i's tangent plane (height below kMaxHeight x distance, both ways).
    static constexpr float kMinNormalCos = 0.9f;
    static constexpr float kMaxHeight = 0.3f;
    /// Interpolation radius in receiver spacings: each surfel's own covering receiver is within
    /// one spacing, so every weight sum is positive, and the kernel overlaps several receivers.
    static constexpr float kRadiusScale = 2.0f;

  private:
    struct Weight {
        uint32_t receiver;  ///< index into receivers_
        float w;
    };
    size_t surfels_ = 0;
    std::vector<uint32_t> receivers_;
    /// Per surfel: its receiver index (receiver) or ~0 (interpolated).
    std::vector<uint32_t> slot_;
    /// Interpolated surfels' weights, CSR by surfel (offsets_[i]..offsets_[i + 1]).
    std::vector<uint32_t> offsets_;
    std::vector<Weight> weights_;
};

}  // namespace pbgi
