#include "octree/octree.h"

#include <algorithm>
#include <cmath>

#include "math/morton.h"
#include "util/parallel.h"

namespace pbgi {
namespace {

// A node whose normals all lie within ~18 degrees of their mean is planar enough that the
// aggregate disk's projected area is within about 5% of the true one.
constexpr float kPlanarConeCos = 0.95f;

float angle_between(const Vec3& a, const Vec3& b) {
    return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

struct Builder {
    const std::vector<uint64_t>& codes;
    int leaf_size;
    std::vector<OctreeNode>& nodes;
    int max_depth = 0;

    // Fills nodes[index] for surfels [begin, end) sharing the Morton prefix above `level`.
    void build(uint32_t index, uint32_t begin, uint32_t end, int level, int depth) {
        max_depth = std::max(max_depth, depth);
        nodes[index].begin = begin;
        nodes[index].end = end;
        if (end - begin <= uint32_t(leaf_size)) return;
        // Skip levels where every surfel falls in the same octant, so there are no chains.
        uint32_t cuts[9];
        int count = 0;
        for (; level < kMortonBits; ++level) {
            const int shift = 3 * (kMortonBits - 1 - level);
            count = 0;
            cuts[0] = begin;
            for (uint64_t digit = 0; digit < 8; ++digit) {
                auto it = std::upper_bound(
                    codes.begin() + begin, codes.begin() + end, digit,
                    [shift](uint64_t d, uint64_t code) { return d < ((code >> shift) & 7u); });
                cuts[digit + 1] = uint32_t(it - codes.begin());
            }
            for (int d = 0; d < 8; ++d) count += cuts[d + 1] > cuts[d];
            if (count > 1) break;
        }
        if (level >= kMortonBits) return;  // coincident surfels: one oversized leaf
        const uint32_t first = uint32_t(nodes.size());
        nodes[index].first_child = first;
        nodes[index].child_count = uint8_t(count);
        nodes.resize(nodes.size() + size_t(count));
        uint32_t child = first;
        for (int d = 0; d < 8; ++d) {
            if (cuts[d + 1] > cuts[d]) build(child++, cuts[d], cuts[d + 1], level + 1, depth + 1);
        }
    }
};

}  // namespace

Octree Octree::build(PointCloud& cloud, const OctreeOptions& options, bool include_emission) {
    Octree tree;
    tree.options_ = options;
    const size_t n = cloud.size();
    if (n == 0) return tree;

    // Morton order: sort surfels along a space-filling curve so every node is a contiguous range.
    Bounds3 b;
    for (const Vec3& p : cloud.positions) b.expand(p);
    Vec3 ext = glm::max(b.extent(), Vec3(1e-30f));
    // A cube, so octants are cubes and the solid-angle cut treats every axis alike.
    float side = max_component(ext);
    Vec3 inv(1.0f / side);
    // Key: the normal's octant first, then the Morton code. The root's children split the cloud by
    // which way surfels face, so no cluster mixes opposite normals: order-2 SH would ring light
    // from a lit side through to a dark side (two-sided and thin surfaces).
    struct Key {
        uint32_t octant;
        uint64_t code;
        uint32_t index;
        bool operator<(const Key& o) const {
            return octant != o.octant ? octant < o.octant
                   : code != o.code   ? code < o.code
                                      : index < o.index;
        }
    };
    std::vector<Key> keyed(n);
    parallel_for(int64_t(n), 4096, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
            const Vec3& nn = cloud.normals[size_t(i)];
            uint32_t octant =
                (nn.x < 0.0f ? 1u : 0u) | (nn.y < 0.0f ? 2u : 0u) | (nn.z < 0.0f ? 4u : 0u);
            keyed[size_t(i)] = {octant, morton_code(cloud.positions[size_t(i)], b, inv),
                                uint32_t(i)};
        }
    });
    std::sort(keyed.begin(), keyed.end());
    std::vector<uint32_t> order(n);
    std::vector<uint64_t> codes(n);
    for (size_t i = 0; i < n; ++i) {
        order[i] = keyed[i].index;
        codes[i] = keyed[i].code;
    }
    cloud.reorder(order);

    tree.nodes.reserve(2 * n / size_t(std::max(1, options.leaf_size)) + 16);
    tree.nodes.resize(1);
    Builder builder{codes, std::max(1, options.leaf_size), tree.nodes};
    std::vector<std::pair<uint32_t, uint32_t>> groups;  // surfel range per normal octant
    for (uint32_t i = 0; i < n;) {
        uint32_t j = i;
        while (j < n && keyed[j].octant == keyed[i].octant) ++j;
        groups.emplace_back(i, j);
        i = j;
    }
    if (groups.size() == 1 || n <= uint32_t(options.leaf_size)) {
        builder.build(0, 0, uint32_t(n), 0, 0);
    } else {
        tree.nodes[0].begin = 0;
        tree.nodes[0].end = uint32_t(n);
        tree.nodes[0].first_child = 1;
        tree.nodes[0].child_count = uint8_t(groups.size());
        tree.nodes.resize(1 + groups.size());
        for (size_t g = 0; g < groups.size(); ++g)
            builder.build(uint32_t(1 + g), groups[g].first, groups[g].second, 0, 1);
    }

    // Bottom-up geometry: children always come after their parent.
    for (size_t k = tree.nodes.size(); k-- > 0;) {
        OctreeNode& node = tree.nodes[k];
        Vec3 weighted_pos(0.0f), weighted_normal(0.0f);
        float area = 0.0f;
        Bounds3 bounds;
        if (node.leaf()) {
            for (uint32_t i = node.begin; i < node.end; ++i) {
                float a = cloud.areas[i];
                float r = std::sqrt(a * kInvPi);
                area += a;
                weighted_pos += a * cloud.positions[i];
                weighted_normal += a * cloud.normals[i];
                bounds.expand(cloud.positions[i] - Vec3(r));
                bounds.expand(cloud.positions[i] + Vec3(r));
            }
        } else {
            for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
                const OctreeNode& ch = tree.nodes[c];
                area += ch.area;
                weighted_pos += ch.area * ch.centroid;
                weighted_normal += ch.area * ch.normal;
                bounds.expand(ch.bounds);
            }
        }
        node.area = area;
        node.bounds = bounds;
        node.centroid = area > 0.0f ? weighted_pos / area : bounds.center();
        float len = glm::length(weighted_normal);
        node.normal = len > 0.0f ? weighted_normal / len : Vec3(0, 0, 1);
        float half_angle = 0.0f, radius = 0.0f;
        if (node.leaf()) {
            for (uint32_t i = node.begin; i < node.end; ++i) {
                half_angle = std::max(half_angle, angle_between(node.normal, cloud.normals[i]));
                radius = std::max(radius, glm::length(cloud.positions[i] - node.centroid) +
                                              std::sqrt(cloud.areas[i] * kInvPi));
            }
        } else {
            for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
                const OctreeNode& ch = tree.nodes[c];
                float child_half = ch.cone_cos <= -1.0f ? kPi : std::acos(ch.cone_cos);
                half_angle =
                    std::max(half_angle, angle_between(node.normal, ch.normal) + child_half);
                radius = std::max(radius, glm::length(ch.centroid - node.centroid) + ch.radius);
            }
        }
        node.cone_cos = half_angle >= kPi ? -1.0f : std::cos(half_angle);
        node.radius = radius;
    }

    tree.stats_.nodes = int64_t(tree.nodes.size());
    tree.stats_.depth = builder.max_depth;
    for (const OctreeNode& node : tree.nodes) tree.stats_.leaves += node.leaf();
    tree.update_radiance(cloud, include_emission);
    return tree;
}

void Octree::update_radiance(const PointCloud& cloud, bool include_emission) {
    include_emission_ = include_emission;
    const size_t nn = nodes.size();
    power.assign(nn, Color(0.0f));
    std::vector<Color> lo(nn, Color(INFINITY)), hi(nn, Color(-INFINITY));
    // Full SH sums during the pass (they add up the tree linearly); only needed ones are kept.
    std::vector<Sh9> area_sh(options_.cluster_sh ? nn : 0);
    std::vector<std::array<Sh9, 3>> power_sh(options_.cluster_sh ? nn : 0);
    for (size_t k = nn; k-- > 0;) {
        OctreeNode& node = nodes[k];
        Color pw(0.0f), mn(INFINITY), mx(-INFINITY);
        Sh9 a{};
        std::array<Sh9, 3> p{};
        if (node.leaf()) {
            for (uint32_t i = node.begin; i < node.end; ++i) {
                Color l = gathered_radiance(cloud, i);
                pw += cloud.areas[i] * l;
                mn = glm::min(mn, l);
                mx = glm::max(mx, l);
                if (options_.cluster_sh) {
                    Sh9 cc = sh_clamped_cosine(cloud.normals[i], cloud.areas[i]);
                    for (int j = 0; j < 9; ++j) {
                        a[j] += cc[j];
                        for (int c = 0; c < 3; ++c) p[c][j] += cc[j] * l[c];
                    }
                }
            }
        } else {
            for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
                pw += power[c];
                mn = glm::min(mn, lo[c]);
                mx = glm::max(mx, hi[c]);
                if (options_.cluster_sh) {
                    for (int j = 0; j < 9; ++j) {
                        a[j] += area_sh[c][j];
                        for (int ch = 0; ch < 3; ++ch) p[ch][j] += power_sh[c][ch][j];
                    }
                }
            }
        }
        power[k] = pw;
        lo[k] = mn;
        hi[k] = mx;
        if (options_.cluster_sh) {
            area_sh[k] = a;
            power_sh[k] = p;
        }
    }

    sh_area.clear();
    sh_power.clear();
    stats_.disk_nodes = stats_.sh_area_nodes = stats_.sh_power_nodes = 0;
    for (size_t k = 0; k < nn; ++k) {
        OctreeNode& node = nodes[k];
        node.model = ClusterModel::Disk;
        node.sh_area = node.sh_power = -1;
        if (options_.cluster_sh && node.cone_cos < kPlanarConeCos) {
            node.model = ClusterModel::ShArea;
            node.sh_area = int32_t(sh_area.size());
            sh_area.push_back(area_sh[k]);
            float spread = max_component(hi[k] - lo[k]);
            float scale = std::max(max_component(hi[k]), 1e-30f);
            if (spread > options_.sh_tolerance * scale) {
                node.model = ClusterModel::ShAreaPower;
                node.sh_power = int32_t(sh_power.size());
                sh_power.push_back(power_sh[k]);
            }
        }
        switch (node.model) {
            case ClusterModel::Disk:
                ++stats_.disk_nodes;
                break;
            case ClusterModel::ShArea:
                ++stats_.sh_area_nodes;
                break;
            case ClusterModel::ShAreaPower:
                ++stats_.sh_power_nodes;
                break;
        }
    }
    update_lobes(cloud);
    stats_.bytes = nodes.size() * (sizeof(OctreeNode) + sizeof(Color)) +
                   sh_area.size() * sizeof(Sh9) + sh_power.size() * sizeof(std::array<Sh9, 3>) +
                   stats_.lobe_bytes;
}

void Octree::update_lobes(const PointCloud& cloud) {
    node_lobes.clear();
    lobe_sets.clear();
    cluster_lobes.clear();
    lobe_sh.clear();
    stats_.lobe_nodes = stats_.lobe_sh_fallbacks = 0;
    stats_.lobe_bytes = 0;
    if (!cloud.has_glossy()) return;
    const size_t nn = nodes.size();
    node_lobes.assign(nn, -1);
    // Bottom up (children follow their parents), so a node's children are done before it. Each
    // set's lobes are appended when it is made; sets are indexed in that order.
    std::vector<VmfLobe> work;
    for (size_t k = nn; k-- > 0;) {
        const OctreeNode& node = nodes[k];
        work.clear();
        std::array<Sh9, 3> sh{};
        bool any = false, child_sh = false;
        if (node.leaf()) {
            for (size_t g = cloud.first_glossy_at(node.begin);
                 g < cloud.glossy.size() && cloud.glossy[g] < node.end; ++g) {
                any = true;
                const float area = cloud.areas[cloud.glossy[g]];
                for (uint32_t j = cloud.lobe_offset[g]; j < cloud.lobe_offset[g + 1]; ++j) {
                    VmfLobe l = cloud.lobes[j];
                    l.amplitude *= area;
                    work.push_back(l);
                    float c[3][9] = {};
                    vmf_add_sh(l, c);
                    for (int ch = 0; ch < 3; ++ch)
                        for (int i = 0; i < 9; ++i) sh[size_t(ch)][size_t(i)] += c[ch][i];
                }
            }
        } else {
            for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
                const int32_t set = node_lobes[c];
                if (set < 0) continue;
                any = true;
                const LobeSet& ls = lobe_sets[size_t(set)];
                child_sh = child_sh || ls.sh;
                work.insert(work.end(), cluster_lobes.begin() + ls.first,
                            cluster_lobes.begin() + ls.first + ls.count);
                for (int ch = 0; ch < 3; ++ch)
                    for (int i = 0; i < 9; ++i)
                        sh[size_t(ch)][size_t(i)] += lobe_sh[size_t(set)][size_t(ch)][size_t(i)];
            }
        }
        if (!any) continue;
        const float cost = vmf_reduce(work, options_.max_lobes);
        LobeSet ls;
        ls.first = uint32_t(cluster_lobes.size());
        ls.count = uint8_t(work.size());
        ls.sh = child_sh || cost > kLobeMergeTolerance;
        cluster_lobes.insert(cluster_lobes.end(), work.begin(), work.end());
        node_lobes[k] = int32_t(lobe_sets.size());
        lobe_sets.push_back(ls);
        lobe_sh.push_back(sh);
        ++(ls.sh ? stats_.lobe_sh_fallbacks : stats_.lobe_nodes);
    }
    stats_.lobe_bytes = node_lobes.size() * sizeof(int32_t) + lobe_sets.size() * sizeof(LobeSet) +
                        cluster_lobes.size() * sizeof(VmfLobe) +
                        lobe_sh.size() * sizeof(std::array<Sh9, 3>);
}

Color Octree::lobe_radiance(uint32_t k, const Vec3& w, float spread2) const {
    if (node_lobes.empty() || node_lobes[k] < 0) return Color(0.0f);
    const size_t set = size_t(node_lobes[k]);
    const LobeSet& ls = lobe_sets[set];
    Color l(0.0f);
    if (ls.sh) {
        const Sh9 basis = sh_basis(w);
        const auto& c = lobe_sh[set];
        l = glm::max(Color(sh_eval(c[0].data(), basis), sh_eval(c[1].data(), basis),
                           sh_eval(c[2].data(), basis)),
                     Color(0.0f));
    } else {
        for (uint32_t j = ls.first; j < ls.first + ls.count; ++j)
            l += vmf_eval_spread(cluster_lobes[j], w, spread2);
    }
    return l / nodes[k].area;
}

}  // namespace pbgi
