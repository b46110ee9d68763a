#pragma once
/// The point-cloud cache, in two levels. The geometry level holds CloudGeometry (surfel placement
/// and octree shape), keyed by the scene's geometry digest plus geometry_bake_key(settings); the
/// lit level holds BakedCloud, keyed by the geometry key plus the lighting digest plus
/// lighting_bake_key(settings). A scene uploaded again with other lights or emission misses the
/// lit level, hits the geometry level and only re-lights it. Both levels share one LRU in memory
/// under a byte budget (--cache-bytes); only the lit level is also kept as versioned,
/// checksummed files in the data folder (a geometry is cheap next to lighting and not worth the
/// disk). Each level is single flight: two jobs needing one entry compute it once. Camera,
/// resolution and gather-only settings never invalidate either.
#include <cstdint>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "cloud_dir.h"
#include "file_lock.h"
#include "render/bake.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "util.h"
#include "util/progress.h"

namespace pbgi::server {

/// Counters for /v1/cache and /metrics. The unprefixed ones are the lit level.
struct CacheStats {
    int64_t entries = 0, bytes = 0;
    int64_t hits = 0, misses = 0;  ///< a hit is memory, disk or a shared in-flight bake
    int64_t memory_hits = 0, disk_hits = 0, shared_hits = 0;
    int64_t bakes = 0, evictions = 0, corrupt_files = 0, disk_write_failures = 0;
    int64_t disk_entries = 0, disk_bytes = 0;
    int64_t geometry_entries = 0, geometry_bytes = 0;
    int64_t geometry_hits = 0, geometry_misses = 0;  ///< looked up on lit misses only
    int64_t geometry_evictions = 0;
    double geometry_saved_ms = 0.0;  ///< geometry bake time the hits did not spend again
};

class CloudCache {
  public:
    /// Where a cloud (or its geometry) came from.
    enum class Source { Memory, Disk, Shared, Baked, NotNeeded };
    struct Result {
        std::shared_ptr<const BakedCloud> cloud;
        Source source = Source::Baked;
        Source geometry = Source::NotNeeded;  ///< NotNeeded when the lit cloud was found
        double bake_ms = 0.0;      ///< baking here (both stages), or waiting for another bake
        double geometry_ms = 0.0;  ///< of bake_ms: the geometry stage (or waiting for it)
        double lighting_ms = 0.0;  ///< of bake_ms: the lighting stage
        double saved_ms = 0.0;     ///< the geometry bake a geometry hit did not repeat
        double load_ms = 0.0;      ///< reading the disk file and rebuilding the octree
        bool hit() const { return source != Source::Baked; }
    };

    CloudCache(std::string dir, uint64_t max_bytes, uint64_t max_disk_bytes);

    /// Takes `lock` before each bake, and looks at the disk again once it holds it, so
    /// processes sharing the folder bake a cloud once (issue 17). Set before the first job.
    void set_bake_lock(std::shared_ptr<BakeLock> lock) { bake_lock_ = std::move(lock); }

    /// The cache keys for a scene with these digests (SHA-256 hex of write_geometry_bytes and
    /// write_lighting_bytes) and settings; safe as file names.
    static CloudKeys keys(const std::string& geometry_digest, const std::string& lighting_digest,
                          const RenderSettings& settings);

    /// Returns the cloud for `keys.lit`, from memory, disk, another job's in-flight bake, or by
    /// baking it here (reporting phase "baking" to `progress`), reusing the geometry level when it
    /// holds `keys.geometry`. `scene_id` records which scene used the entries (erase_scene).
    /// Throws what the bake throws (Canceled, LimitExceeded).
    Result get_or_bake(const CloudKeys& keys, const std::string& scene_id,
                       const PreparedScene& scene, const RenderSettings& settings,
                       Progress* progress);

    CacheStats stats();
    /// Drops every entry of both levels, in memory and on disk.
    void clear();
    /// Drops the entries only this scene used in this process (the scene was deleted). Entries
    /// are content-addressed, so one another scene shares stays; older files age out by LRU.
    void erase_scene(const std::string& scene_id);

  private:
    struct Entry {
        std::shared_ptr<const BakedCloud> cloud;        ///< lit level
        std::shared_ptr<const CloudGeometry> geometry;  ///< geometry level
        double bake_ms = 0.0;
        size_t bytes = 0;
        std::list<std::string>::iterator lru;
    };
    struct GeometryResult {
        std::shared_ptr<const CloudGeometry> geometry;
        Source source = Source::Baked;
        double ms = 0.0, saved_ms = 0.0;
    };
    GeometryResult get_or_bake_geometry(const std::string& key, const PreparedScene& scene,
                                        const RenderSettings& settings, Progress* progress);
    std::shared_ptr<const BakedCloud> load_from_disk(const std::string& key);
    void save_to_disk(const std::string& key, const BakedCloud& baked, const RenderSettings& s);
    void insert_locked(const std::string& key, Entry entry);
    void erase_locked(const std::string& key);
    void trim_disk();

    std::string dir_;
    CloudDir files_;
    std::shared_ptr<BakeLock> bake_lock_;
    uint64_t max_bytes_, max_disk_bytes_;
    std::mutex mutex_;
    std::map<std::string, Entry> entries_;  ///< both levels; the key's prefix tells which
    std::list<std::string> lru_;            ///< front = most recent
    size_t bytes_ = 0, geometry_bytes_ = 0;
    std::map<std::string, std::shared_future<std::shared_ptr<const BakedCloud>>> in_flight_;
    std::map<std::string, std::shared_future<std::shared_ptr<const CloudGeometry>>>
        geometry_in_flight_;
    std::map<std::string, std::set<std::string>> scene_keys_;  ///< scene id -> keys it used
    CacheStats counters_;
    std::mutex disk_mutex_;
};

}  // namespace pbgi::server
