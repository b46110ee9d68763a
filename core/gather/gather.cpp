#include "gather/gather.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace pbgi {
namespace {

// True when every surfel of the node faces away from p: the normal cone, widened by the angle the
// bounding sphere subtends, lies entirely beyond 90 degrees from the direction to p.
// v = p - centroid and d its length.
bool back_facing(const OctreeNode& node, const Vec3& v, float d) {
    if (node.cone_cos <= 0.0f) return false;
    if (d <= node.radius) return false;
    // Cull when angle(normal, v) > 90 + alpha + delta, with sin(delta) = r / d; in cosines:
    // cos(angle) < -sin(alpha + delta), valid while alpha + delta < 90 degrees.
    const float sin_d = node.radius / d, cos_d = std::sqrt(1.0f - sin_d * sin_d);
    const float cos_a = node.cone_cos, sin_a = std::sqrt(1.0f - cos_a * cos_a);
    if (cos_a * cos_d - sin_a * sin_d <= 0.0f) return false;
    return glm::dot(node.normal, v) < -(sin_a * cos_d + cos_a * sin_d) * d;
}

// True when the node's box lies entirely on or below the receiver's tangent plane.
bool below_horizon(const Bounds3& b, const Vec3& p, const Vec3& n) {
    Vec3 c = b.center() - p, h = 0.5f * b.extent();
    return glm::dot(n, c) + glm::dot(glm::abs(n), h) <= 0.0f;
}

// Solid angle of a cluster of projected area `projected` at squared distance d2, as that of a
// facing disk of the same area: 2 pi (1 - 1 / sqrt(1 + r^2 / d^2)). projected / d2 alone, its
// small-angle limit, overstates a cluster of 0.3 sr by 6.5% (an open box gathered +1.1% at
// draft's cut), which a closed box hid by clamping its overfull pixels.
float disk_solid_angle(float projected, float d2) {
    const float x = projected * kInvPi / d2;
    // 1 - 1 / sqrt(1 + x) = x / (sqrt(1 + x) (1 + sqrt(1 + x))), without cancellation.
    const float s = std::sqrt(1.0f + x);
    return 2.0f * kPi * x / (s * (1.0f + s));
}

}  // namespace

Gatherer::Gatherer(const Octree& octree, const PointCloud& cloud, const GatherOptions& options)
    : octree_(octree), cloud_(cloud), options_(options), buffer_(options.microbuffer_res) {
    stack_.reserve(256);
    splats_.reserve(4096);
}

Color Gatherer::irradiance(const Vec3& p, const Vec3& n, GatherStats* stats) {
    if (octree_.empty()) return Color(0.0f);
    rasterize(p, n, stats);
    return buffer_.irradiance();
}

void Gatherer::irradiance(const GatherReceiver* receivers, size_t count, Color* out,
                          GatherStats* stats, Color* schlick) {
    for (size_t i = 0; i < count; ++i) {
        out[i] = irradiance(receivers[i].position, receivers[i].normal, stats);
        if (schlick) schlick[i] = schlick_moment();
    }
}

void Gatherer::rasterize(const Vec3& p, const Vec3& n, GatherStats* stats) {
    if (octree_.empty()) {
        buffer_.clear();
        return;
    }
    GatherStats local;
    const Frame frame = Frame::from_normal(n);
    splats_.clear();
    stack_.clear();
    stack_.push_back(0);
    while (!stack_.empty()) {
        const uint32_t k = stack_.back();
        stack_.pop_back();
        const OctreeNode& node = octree_.nodes[k];
        ++local.nodes_visited;
        if (below_horizon(node.bounds, p, n)) continue;
        const Vec3 v = node.centroid - p;
        const float d2 = glm::dot(v, v);
        const float d = std::sqrt(d2);
        if (back_facing(node, -v, d)) continue;
        // The cut: a whole cluster when it is small in solid angle and the receiver is well
        // outside it (Christensen's d > 1.5 r refinement guard, after Buchholz 2012).
        // Curved clusters (SH) are approximate in their projected area, planar ones exact, so
        // curved ones are cut finer.
        // Clusters whose normals span more than a hemisphere (two-sided and thin objects) are
        // cut finer still, and their leaves are never merged: SH ringing would let the lit side's
        // light leak through to the dark side.
        const bool opposed = node.cone_cos < 0.0f;
        const float limit = options_.max_solid_angle * (node.model == ClusterModel::Disk ? 1.0f
                                                        : opposed ? kOpposedCutScale
                                                                  : kCurvedCutScale);
        if (d > 1.5f * node.radius && node.area < limit * d2 && !(opposed && node.leaf())) {
            const Vec3 w = -v / d;  // from the cluster towards the receiver
            float projected;
            Color radiance;
            if (node.model == ClusterModel::Disk) {
                projected = node.area * std::max(0.0f, glm::dot(node.normal, w));
                radiance = octree_.power[k] / node.area;
            } else {
                Sh9 basis = sh_basis(w);
                projected = sh_eval(octree_.sh_area[size_t(node.sh_area)].data(), basis);
                if (node.model == ClusterModel::ShArea) {
                    radiance = octree_.power[k] / node.area;
                } else {
                    const auto& sp = octree_.sh_power[size_t(node.sh_power)];
                    float inv = projected > 0.0f ? 1.0f / projected : 0.0f;
                    radiance =
                        glm::max(Color(sh_eval(sp[0].data(), basis), sh_eval(sp[1].data(), basis),
                                       sh_eval(sp[2].data(), basis)) *
                                     inv,
                                 Color(0.0f));
                }
            }
            // NDPBGI: a cluster over glossy surfels adds its lobes towards the receiver, over
            // its angular extent (radius / d), as a surfel over its footprint: sharp merged
            // lobes taken at the centre alone banded the gold block's caustic on the ceiling.
            if (!octree_.node_lobes.empty())
                radiance += octree_.lobe_radiance(k, w, node.radius * node.radius / d2);
            if (projected > 0.0f) {
                // Everything the splat pass needs, while the node is in cache.
                splats_.push_back({d, k, uint8_t(node.model == ClusterModel::Disk ? 0 : 3),
                                   disk_solid_angle(projected, d2), frame.to_local(v / d), radiance,
                                   frame.to_local(node.normal), node.radius});
            }
            continue;
        }
        if (!node.leaf()) {
            for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c)
                stack_.push_back(c);
            continue;
        }
        // Cursor into the cloud's glossy table (its end when the leaf has no glossy surfels).
        size_t glossy = cloud_.glossy.size();
        if (!octree_.node_lobes.empty() && octree_.node_lobes[k] >= 0)
            glossy = cloud_.first_glossy_at(node.begin);
        for (uint32_t i = node.begin; i < node.end; ++i) {
            const Vec3 q = cloud_.positions[i] - p;
            const float qd2 = glm::dot(q, q);
            if (!(qd2 > 0.0f)) continue;
            const float qd = std::sqrt(qd2);
            const float cos_e = -glm::dot(cloud_.normals[i], q) / qd;
            if (cos_e <= 0.0f) continue;  // back-facing or edge-on
            const float area = cloud_.areas[i];
            Color radiance = octree_.gathered_radiance(cloud_, i);
            while (glossy < cloud_.glossy.size() && cloud_.glossy[glossy] < i) ++glossy;
            if (glossy < cloud_.glossy.size() && cloud_.glossy[glossy] == i)
                // Its HRA towards p, over the surfel's footprint: a lobe sharper than the
                // surfels' spacing seen from p, taken at centres only, missed or hit its peak.
                radiance += cloud_.lobe_radiance(glossy, -q / qd,
                                                 vmf_disk_spread(cloud_.areas[i], qd2, cos_e));
            const float r = std::sqrt(area * kInvPi);
            const bool exact = qd < kExactDiskDistance * r || area > kExactDiskSolidAngle * qd2;
            // Depth tolerance: the surfel's own size plus how far its surface recedes across one
            // microbuffer pixel when seen obliquely, so a receding surface stays one surface.
            splats_.push_back({qd, i, uint8_t(exact ? 2 : 1), area * cos_e / qd2,
                               frame.to_local(q / qd), radiance,
                               exact ? Vec3(0.0f) : frame.to_local(cloud_.normals[i]), r});
        }
    }

    // Nearest first, so coverage compositing lets near surfaces hide far ones. Sort 64-bit keys
    // (the bits of a non-negative float order like the float), ties broken by position in the
    // list, which traversal makes deterministic.
    // A stable LSD radix sort of the distance bits (four 8-bit digits) over indices in list
    // order gives exactly that order in O(n), without a comparison sort's log n.
    const size_t count = splats_.size();
    order_.resize(count);
    order_tmp_.resize(count);
    keys_.resize(count);
    for (size_t i = 0; i < count; ++i) {
        std::memcpy(&keys_[i], &splats_[i].distance, sizeof(uint32_t));
        order_[i] = uint32_t(i);
    }
    for (int shift = 0; count > 1 && shift < 32; shift += 8) {
        uint32_t histogram[257] = {};
        for (size_t i = 0; i < count; ++i) ++histogram[((keys_[i] >> shift) & 0xFFu) + 1];
        if (histogram[((keys_[0] >> shift) & 0xFFu) + 1] == count) continue;  // one digit
        for (int b = 0; b < 256; ++b) histogram[b + 1] += histogram[b];
        for (size_t i = 0; i < count; ++i) {
            const uint32_t k = order_[i];
            order_tmp_[histogram[(keys_[k] >> shift) & 0xFFu]++] = k;
        }
        order_.swap(order_tmp_);
    }
    buffer_.clear();
    for (uint32_t index : order_) {
        const Splat& s = splats_[index];
        if (s.kind == 2) {
            const uint32_t i = s.index;
            const Vec3 c = frame.to_local(cloud_.positions[i] - p);
            const Vec3 e1 = frame.to_local(cloud_.edge1[i]), e2 = frame.to_local(cloud_.edge2[i]);
            buffer_.splat_triangle(c - (e1 + e2) / 3.0f, c + (2.0f * e1 - e2) / 3.0f,
                                   c + (2.0f * e2 - e1) / 3.0f, s.radiance);
            ++local.near_field_exact;
        } else {
            SplatDepth where;
            where.point = s.dir * s.distance;
            where.distance = s.distance;
            where.radius = s.radius;
            where.planar = s.kind != 3;
            where.normal = s.normal;
            buffer_.splat_solid_angle(s.dir, s.solid_angle, s.radiance, where);
            if (s.kind == 1)
                ++local.surfels_splatted;
            else
                ++local.clusters_splatted;
        }
    }
    buffer_.settle();
    local.gathers = 1;
    if (stats) stats->add(local);
}

}  // namespace pbgi
