#include "render/bounce_receivers.h"

#include <cmath>
#include <unordered_map>

#include "util/parallel.h"

namespace pbgi {
namespace {

// A uniform grid of receivers hashed by cell; cells are as wide as the interpolation radius, so
// a query looks at the 3x3x3 cells around a point.
class ReceiverGrid {
  public:
    explicit ReceiverGrid(float cell) : inv_cell_(1.0f / cell) {}
    void insert(const Vec3& p, uint32_t receiver) { cells_[key(cell_of(p))].push_back(receiver); }
    template <class F>
    void for_each_near(const Vec3& p, F&& f) const {
        const glm::ivec3 c = cell_of(p);
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    auto it = cells_.find(key(c + glm::ivec3(dx, dy, dz)));
                    if (it == cells_.end()) continue;
                    for (uint32_t r : it->second)
                        if (f(r)) return;
                }
    }

  private:
    glm::ivec3 cell_of(const Vec3& p) const { return glm::ivec3(glm::floor(p * inv_cell_)); }
    static uint64_t key(const glm::ivec3& c) {
        auto u = [](int v) { return uint64_t(uint32_t(v) & 0x1FFFFFu); };
        return u(c.x) | (u(c.y) << 21) | (u(c.z) << 42);
    }
    float inv_cell_;
    std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;
};

// How much receiver j (at pj, nj) stands for a surfel at (p, n), in (0, 1], or 0 where it does
// not (other facing, off the tangent plane, outside the radius).
float stand_in_weight(const Vec3& p, const Vec3& n, const Vec3& pj, const Vec3& nj, float radius2) {
    const float facing = (glm::dot(n, nj) - BounceReceivers::kMinNormalCos) /
                         (1.0f - BounceReceivers::kMinNormalCos);
    if (!(facing > 1e-3f)) return 0.0f;
    const Vec3 d = pj - p;
    const float d2 = glm::dot(d, d);
    if (d2 >= radius2) return 0.0f;
    const float h = std::max(std::abs(glm::dot(n, d)), std::abs(glm::dot(nj, d)));
    if (h * h > BounceReceivers::kMaxHeight * BounceReceivers::kMaxHeight * d2) return 0.0f;
    const float fall = 1.0f - d2 / radius2;
    return std::min(facing, 1.0f) * fall * fall;
}

}  // namespace

BounceReceivers BounceReceivers::plan(const PointCloud& cloud, double spacing) {
    BounceReceivers r;
    const size_t n = cloud.size();
    r.surfels_ = n;
    r.slot_.assign(n, ~0u);
    r.offsets_.assign(n + 1, 0);
    double area = 0.0;
    for (float a : cloud.areas) area += double(a);
    const float min_distance = float(spacing * std::sqrt(area / double(std::max<size_t>(1, n))));
    if (spacing <= 1.0 || n == 0 || !(min_distance > 0.0f)) {
        r.receivers_.resize(n);
        for (size_t i = 0; i < n; ++i) r.receivers_[i] = r.slot_[i] = uint32_t(i);
        return r;
    }
    const float radius = kRadiusScale * min_distance;
    const float radius2 = radius * radius, min2 = min_distance * min_distance;
    ReceiverGrid grid(radius);
    // Greedy in Morton order: a surfel becomes a receiver unless one already stands for it
    // within min_distance. Sequential, so the choice does not depend on the thread count.
    for (size_t i = 0; i < n; ++i) {
        const Vec3& p = cloud.positions[i];
        const Vec3& nn = cloud.normals[i];
        bool covered = false;
        grid.for_each_near(p, [&](uint32_t k) {
            const uint32_t j = r.receivers_[k];
            covered = stand_in_weight(p, nn, cloud.positions[j], cloud.normals[j], min2) > 0.0f;
            return covered;
        });
        if (covered) continue;
        r.slot_[i] = uint32_t(r.receivers_.size());
        grid.insert(p, r.slot_[i]);
        r.receivers_.push_back(uint32_t(i));
    }
    // Each other surfel's weights over the receivers within the radius, normalised. Its covering
    // receiver is among them with a positive weight, so the sum is never zero.
    auto for_each_weight = [&](size_t i, auto&& f) {
        const Vec3& p = cloud.positions[i];
        const Vec3& nn = cloud.normals[i];
        grid.for_each_near(p, [&](uint32_t k) {
            const uint32_t j = r.receivers_[k];
            const float w = stand_in_weight(p, nn, cloud.positions[j], cloud.normals[j], radius2);
            if (w > 0.0f) f(k, w);
            return false;
        });
    };
    std::vector<uint32_t> counts(n, 0);
    parallel_for(int64_t(n), 1024, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i)
            if (r.slot_[size_t(i)] == ~0u)
                for_each_weight(size_t(i), [&](uint32_t, float) { ++counts[size_t(i)]; });
    });
    for (size_t i = 0; i < n; ++i) r.offsets_[i + 1] = r.offsets_[i] + counts[i];
    r.weights_.resize(r.offsets_[n]);
    parallel_for(int64_t(n), 1024, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
            if (r.slot_[size_t(i)] != ~0u) continue;
            Weight* w = r.weights_.data() + r.offsets_[size_t(i)];
            size_t m = 0;
            float sum = 0.0f;
            for_each_weight(size_t(i), [&](uint32_t k, float wk) {
                w[m++] = {k, wk};
                sum += wk;
            });
            for (size_t q = 0; q < m; ++q) w[q].w /= sum;
        }
    });
    return r;
}

void BounceReceivers::interpolate(const std::vector<Color>& at_receivers,
                                  std::vector<Color>& out) const {
    out.resize(surfels_);
    parallel_for(int64_t(surfels_), 4096, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
            const size_t k = size_t(i);
            if (slot_[k] != ~0u) {
                out[k] = at_receivers[slot_[k]];
                continue;
            }
            Color c(0.0f);
            for (uint32_t q = offsets_[k]; q < offsets_[k + 1]; ++q)
                c += weights_[q].w * at_receivers[weights_[q].receiver];
            out[k] = c;
        }
    });
}

}  // namespace pbgi
