#pragma once
/// Clustering of the point cloud (Christensen 2008, sec. 4): an octree over Morton-ordered surfels.
/// Every node stores its bounds, area, area-weighted centroid and normal, normal cone, and power.
/// Only where the cloud needs it does a node carry spherical harmonics: planar nodes are exact as
/// an aggregate disk; curved nodes of uniform radiance need only the SH of projected area; curved
/// nodes of varying radiance add the SH of power (per colour channel).
#include <cstdint>
#include <vector>

#include "math/vecmath.h"
#include "octree/spherical_harmonics.h"
#include "pointcloud/point_cloud.h"

namespace pbgi {

/// How a node represents itself when splatted as a whole.
enum class ClusterModel : uint8_t {
    Disk,        ///< planar: projected area A max(0, n.w), radiance power/A
    ShArea,      ///< curved, uniform radiance: SH projected area, radiance power/A
    ShAreaPower  ///< curved, varying radiance: SH projected area and SH power
};

/// One octree node. Children are contiguous in Octree::nodes.
struct OctreeNode {
    Bounds3 bounds;
    Vec3 centroid;       ///< area-weighted surfel position
    Vec3 normal;         ///< unit area-weighted mean normal
    float area = 0;      ///< total surfel area
    float radius = 0;    ///< bounding sphere radius around centroid (including surfel radii)
    float cone_cos = 1;  ///< cosine of the normal cone's half-angle around `normal`; -1 = any
    uint32_t begin = 0, end = 0;  ///< surfel range (Morton order)
    uint32_t first_child = 0;
    uint8_t child_count = 0;  ///< 0 = leaf
    ClusterModel model = ClusterModel::Disk;
    int32_t sh_area = -1;   ///< index into Octree::sh_area, or -1
    int32_t sh_power = -1;  ///< index into Octree::sh_power, or -1
    bool leaf() const { return child_count == 0; }
};

/// Options for building the clusters.
struct OctreeOptions {
    int leaf_size = 8;
    bool cluster_sh = true;      ///< false: aggregate disks everywhere (the Aqsis way)
    float sh_tolerance = 0.05f;  ///< relative radiance spread that counts as uniform
    int max_lobes = 3;           ///< vMF lobes kept per node over glossy surfels (NDPBGI)
};

/// A node's aggregate HRA (NDPBGI): its glossy surfels' lobes, area-weighted (amplitude in area x
/// radiance x sr) and merged to at most max_lobes; or, where merging them would lose more than
/// kLobeMergeTolerance of their concentration (lobes pointing apart), their order-2 SH instead.
struct LobeSet {
    uint32_t first = 0;  ///< into Octree::cluster_lobes
    uint8_t count = 0;
    bool sh = false;  ///< true: use Octree::lobe_sh[this set] instead of the lobes
};

/// Node counts by model, for the stats report.
struct OctreeStats {
    int64_t nodes = 0, leaves = 0, disk_nodes = 0, sh_area_nodes = 0, sh_power_nodes = 0;
    int64_t lobe_nodes = 0;         ///< nodes with glossy surfels, as merged lobes
    int64_t lobe_sh_fallbacks = 0;  ///< nodes with glossy surfels whose lobes disagreed: SH
    size_t lobe_bytes = 0;          ///< of the node lobe tables (included in bytes)
    int depth = 0;
    size_t bytes = 0;
};

/// The clustered cloud. Owns no surfels: it reorders the cloud it is built over.
class Octree {
  public:
    /// Sorts `cloud` into Morton order (in place) and builds the tree over it.
    static Octree build(PointCloud& cloud, const OctreeOptions& options, bool include_emission);

    /// Recomputes every node's power and SH from the cloud's current radiance, keeping the shape
    /// (used after each bounce), and re-decides which nodes need SH. With `include_emission` the
    /// gathered radiance is emission + reflected (area lights as surfels), else reflected only.
    void update_radiance(const PointCloud& cloud, bool include_emission);

    /// Changes the SH settings the next update_radiance uses; the shape is kept (a relit cloud
    /// reuses one geometry's tree under other cluster settings).
    void set_sh_options(bool cluster_sh, float sh_tolerance) {
        options_.cluster_sh = cluster_sh;
        options_.sh_tolerance = sh_tolerance;
    }

    /// Radiance a surfel sends into the gather.
    Color gathered_radiance(const PointCloud& cloud, uint32_t i) const {
        return include_emission_ ? cloud.reflected[i] + cloud.emission[i] : cloud.reflected[i];
    }

    std::vector<OctreeNode> nodes;  ///< nodes[0] is the root
    std::vector<Color> power;       ///< per node: sum of area x radiance
    std::vector<Sh9> sh_area;       ///< SH of projected area, for ShArea/ShAreaPower nodes
    std::vector<std::array<Sh9, 3>> sh_power;  ///< SH of power per channel, for ShAreaPower

    /// NDPBGI: per node, its index into lobe_sets, or -1 when it has no glossy surfels. Empty
    /// when the cloud has no glossy surfels, so diffuse scenes carry nothing.
    std::vector<int32_t> node_lobes;
    std::vector<LobeSet> lobe_sets;
    std::vector<VmfLobe> cluster_lobes;
    std::vector<std::array<Sh9, 3>> lobe_sh;  ///< per lobe set (SH of the lobes, area-weighted)
    /// Largest merge cost, as a fraction of concentration lost, under which a node keeps lobes.
    static constexpr float kLobeMergeTolerance = 0.3f;

    /// The glossy part of node k's radiance towards unit w (its lobes / area); 0 without lobes.
    /// spread2: the lobes' mean over directions of that angular variance (vmf_eval_spread).
    Color lobe_radiance(uint32_t k, const Vec3& w, float spread2 = 0.0f) const;

    const OctreeStats& stats() const { return stats_; }
    const OctreeOptions& options() const { return options_; }
    bool empty() const { return nodes.empty(); }

  private:
    void update_lobes(const PointCloud& cloud);
    OctreeOptions options_;
    OctreeStats stats_;
    bool include_emission_ = false;
};

}  // namespace pbgi
