#pragma once
/// The on-disk form of a baked point cloud (the cache's disk level). Core has no serializer and
/// Octree's options and stats are private, so the file holds the Morton-ordered PointCloud plus
/// the octree options; loading rebuilds the octree with Octree::build, which on an already sorted
/// cloud is the identity permutation and gives the same tree bit for bit.
///
/// Layout (little-endian):
///   magic "PBGICLD\0" | u32 version | u32 reserved | u64 payload bytes | u64 FNV-1a 64 of payload
///   payload: str key | u8 include_emission | i32 leaf_size | u8 cluster_sh | f32 sh_tolerance |
///            u64 n | positions | normals | areas | albedo | emission | reflected | triangle |
///            edge1 | edge2 | i32 max_lobes | u64 glossy count g | u64 lobe count l | glossy (g x
///            u32) | lobe_offset ((g + 1) x u32, none when g = 0) | lobes (l x VmfLobe) | u8
///            one_back | (when 1: reflected | u64 lobe count | lobe_offset | lobes, as above) |
///            u32 timing count, (str, f64)... | u32 count count, (str, f64)...
/// where str = u32 length + bytes.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "octree/octree.h"
#include "render/bake.h"

namespace pbgi::server {

/// Bumped whenever the layout or the meaning of a cached cloud changes; part of the cache key.
constexpr uint32_t kCloudFormatVersion = 3;

/// What the decoder needs to rebuild the octree exactly as the bake left it.
struct CloudFileMeta {
    std::string key;  ///< the full cache key, checked on load
    bool include_emission = false;
    OctreeOptions octree;
};

/// Encodes a baked cloud.
std::vector<uint8_t> encode_cloud(const BakedCloud& baked, const CloudFileMeta& meta);

/// Thrown when a file is not a valid cloud (bad magic, version, checksum, sizes, key).
class CorruptCloudFile : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// Decodes and rebuilds the octree; `expected_key` must match the file's key. Throws
/// CorruptCloudFile.
std::shared_ptr<const BakedCloud> decode_cloud(const uint8_t* data, size_t size,
                                               const std::string& expected_key);

}  // namespace pbgi::server
