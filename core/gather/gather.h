#pragma once
/// Step II of PBGI (Christensen 2008, sec. 5): the indirect irradiance at a receiver from a cut of
/// the clustered cloud, rasterised into a microbuffer so near surfaces hide far ones.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "material/bsdf.h"
#include "microbuffer/microbuffer.h"
#include "octree/octree.h"
#include "pointcloud/point_cloud.h"

namespace pbgi {

/// The gather's accuracy knobs.
struct GatherOptions {
    float max_solid_angle = 0.03f;  ///< splat a cluster when area / d^2 is below this
    int microbuffer_res = 8;
};

/// Counters summed over gathers, for the stats report.
struct GatherStats {
    int64_t gathers = 0;
    int64_t nodes_visited = 0;
    int64_t clusters_splatted = 0;
    int64_t surfels_splatted = 0;
    int64_t near_field_exact = 0;
    void add(const GatherStats& o) {
        gathers += o.gathers;
        nodes_visited += o.nodes_visited;
        clusters_splatted += o.clusters_splatted;
        surfels_splatted += o.surfels_splatted;
        near_field_exact += o.near_field_exact;
    }
};

/// One receiver of a batched gather: a point and the unit normal of its hemisphere.
struct GatherReceiver {
    Vec3 position;
    Vec3 normal;
};

/// Gathers irradiance; holds per-thread scratch (microbuffer, stack), so use one per thread.
class Gatherer {
  public:
    Gatherer(const Octree& octree, const PointCloud& cloud, const GatherOptions& options);

    /// Rasterises the cloud's cut seen from p, over the hemisphere of unit normal n, into the
    /// microbuffer (which the two queries below then integrate).
    void rasterize(const Vec3& p, const Vec3& n, GatherStats* stats = nullptr);
    /// Irradiance at p from the cloud, over the hemisphere of unit normal n.
    Color irradiance(const Vec3& p, const Vec3& n, GatherStats* stats = nullptr);
    /// Irradiance at each of `count` receivers into out[0, count): the batched entry point, where
    /// neighbouring receivers (a chunk of Morton-ordered surfels, a tile's anchors) can share the
    /// upper cut of the octree and a SIMD or GPU backend plugs in. Today's one CPU backend
    /// gathers them one by one, so each result equals irradiance() of that receiver exactly.
    /// With `schlick`, also each gather's Schlick moment into schlick[0, count).
    void irradiance(const GatherReceiver* receivers, size_t count, Color* out,
                    GatherStats* stats = nullptr, Color* schlick = nullptr);
    /// The last irradiance() gather's Schlick moment (Microbuffer::schlick_moment).
    Color schlick_moment() const {
        return octree_.empty() ? Color(0.0f) : buffer_.schlick_moment();
    }
    /// Radiance reflected towards unit world direction wo by a glossy receiver with `bsdf`: the
    /// microbuffer's per-pixel radiance convolved with f(wo, w) cos over each pixel (gather/
    /// reflect.cpp). `diffuse_only` keeps only the BRDF's diffuse part (smooth receivers trace
    /// their specular part instead).
    Color reflected(const Vec3& p, const Vec3& n, const Vec3& wo, const Bsdf& bsdf,
                    GatherStats* stats = nullptr, bool diffuse_only = false);
    /// The convolution of the current microbuffer alone; wo in the receiver's local frame.
    Color convolve(const Vec3& wo_local, const Bsdf& bsdf, bool diffuse_only) const;

    /// The microbuffer of the last gather (tests, debugging).
    const Microbuffer& microbuffer() const { return buffer_; }

    /// Surfels nearer than this many radii, or subtending more than kExactDiskSolidAngle, are
    /// rasterised exactly (Christensen's near-field case), as their sub-triangle footprints,
    /// which tile the surface where disks leave gaps.
    static constexpr float kExactDiskDistance = 2.0f;
    static constexpr float kExactDiskSolidAngle = 0.05f;
    /// Curved (SH) clusters are splatted only below this fraction of max_solid_angle: order-2 SH
    /// of projected area errs by a few percent, so they are cut finer than planar ones.
    static constexpr float kCurvedCutScale = 0.25f;
    /// The same for clusters whose normals span more than a hemisphere.
    static constexpr float kOpposedCutScale = 1.0f / 16.0f;

  private:
    struct Splat {
        float distance;
        uint32_t index;  ///< node or surfel
        uint8_t kind;    ///< 0 planar cluster, 1 surfel disk, 2 surfel exact, 3 curved cluster
        float solid_angle;
        Vec3 dir;  ///< unit, local frame
        Color radiance;
        Vec3 normal;   ///< unit, local frame (clusters and surfel squares)
        float radius;  ///< element size (clusters and surfel squares)
    };
    const Octree& octree_;
    const PointCloud& cloud_;
    GatherOptions options_;
    Microbuffer buffer_;
    std::vector<uint32_t> stack_;
    std::vector<Splat> splats_;
    std::vector<uint32_t> keys_;  ///< per splat: its distance's bits (sort key)
    std::vector<uint32_t> order_, order_tmp_;
};

}  // namespace pbgi
