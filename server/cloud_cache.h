#pragma once
/// The per-scene point-cloud cache: an LRU in memory under a byte budget, backed by versioned
/// checksummed files in the data folder, with single flight so two jobs of one scene bake once.
/// The key is the scene hash plus bake_key(settings) plus the file format version: camera,
/// resolution and gather settings never invalidate it.
#include <cstdint>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "render/bake.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "util.h"
#include "util/progress.h"

namespace pbgi::server {

/// Counters for /v1/cache and /metrics.
struct CacheStats {
    int64_t entries = 0, bytes = 0;
    int64_t hits = 0, misses = 0;  ///< a hit is memory, disk or a shared in-flight bake
    int64_t memory_hits = 0, disk_hits = 0, shared_hits = 0;
    int64_t bakes = 0, evictions = 0, corrupt_files = 0, disk_write_failures = 0;
    int64_t disk_entries = 0, disk_bytes = 0;
};

class CloudCache {
  public:
    /// Where a cloud came from.
    enum class Source { Memory, Disk, Shared, Baked };
    struct Result {
        std::shared_ptr<const BakedCloud> cloud;
        Source source = Source::Baked;
        double bake_ms = 0.0;  ///< baking here, or waiting for another job's bake
        double load_ms = 0.0;  ///< reading the disk file and rebuilding the octree
        bool hit() const { return source != Source::Baked; }
    };

    CloudCache(std::string dir, uint64_t max_bytes, uint64_t max_disk_bytes);

    /// The cache key of a scene's cloud for these settings (safe as a file name).
    static std::string key(const std::string& scene_id, const RenderSettings& settings);

    /// Returns the cloud for `key`, from memory, disk, another job's in-flight bake, or by baking
    /// it here (reporting phase "baking" to `progress`). Throws what the bake throws (Canceled,
    /// LimitExceeded).
    Result get_or_bake(const std::string& key, const PreparedScene& scene,
                       const RenderSettings& settings, Progress* progress);

    CacheStats stats();
    /// Drops every entry, in memory and on disk.
    void clear();
    /// Drops a scene's entries (the scene was deleted).
    void erase_scene(const std::string& scene_id);

  private:
    struct Entry {
        std::shared_ptr<const BakedCloud> cloud;
        size_t bytes = 0;
        std::list<std::string>::iterator lru;
    };
    std::string path_for(const std::string& key) const;
    std::shared_ptr<const BakedCloud> load_from_disk(const std::string& key);
    void save_to_disk(const std::string& key, const BakedCloud& baked, const RenderSettings& s);
    void insert_locked(const std::string& key, std::shared_ptr<const BakedCloud> cloud);
    void trim_disk();

    std::string dir_;
    uint64_t max_bytes_, max_disk_bytes_;
    std::mutex mutex_;
    std::map<std::string, Entry> entries_;
    std::list<std::string> lru_;  ///< front = most recent
    size_t bytes_ = 0;
    std::map<std::string, std::shared_future<std::shared_ptr<const BakedCloud>>> in_flight_;
    CacheStats counters_;
    std::mutex disk_mutex_;
};

}  // namespace pbgi::server
