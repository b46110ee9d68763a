#pragma once
/// Uploaded scenes: files named by the SHA-256 of their bytes in `<data>/scenes`, their records in
/// the database, and an LRU of PreparedScenes (BVH + lights) so a scene's second job starts
/// rendering at once. Both are bounded in bytes: the prepared LRU by an estimate of what a
/// PreparedScene holds (--prepared-bytes), the stored files by --scene-store-bytes (an upload
/// evicts the least recently used scenes no queued or running job needs, else gets 507).
#include <cstdint>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "database.h"
#include "render/prepared_scene.h"
#include "scene/gltf_loader.h"
#include "thread_safety.h"

namespace pbgi::server {

/// A prepared scene and what the point-cloud cache keys it by.
struct PreparedEntry {
    std::shared_ptr<const PreparedScene> scene;
    std::string geometry_digest;  ///< SHA-256 hex of write_geometry_bytes
    std::string lighting_digest;  ///< SHA-256 hex of write_lighting_bytes
    size_t bytes = 0;             ///< estimate_prepared_bytes
};

/// Bytes a PreparedScene holds, estimated: the scene's arrays and textures, plus Embree's copy of
/// the vertices (16 B each) and indices (12 B per triangle) and its high-quality BVH, which runs
/// about 100 B per triangle (we count 128), plus the emitter table.
size_t estimate_prepared_bytes(const Scene& scene);

class SceneStore {
  public:
    SceneStore(std::string dir, Database& db, LoadLimits limits, size_t prepared_slots);

    /// Byte budgets: prepared scenes kept in memory, and stored scene files (0 = unbounded).
    void set_budgets(uint64_t prepared_bytes, uint64_t store_bytes);

    /// Validates and stores an upload (`format` "glb" or "gltf"); returns its record and whether
    /// it was new. Throws InvalidScene (422), ApiError (400 for a broken GLB container, 507 when
    /// it does not fit under --scene-store-bytes after evicting unused scenes).
    SceneRow store(const std::string& body, const std::string& format, bool* created);

    /// The prepared scene for a stored id (loaded, built and digested once, then shared).
    std::shared_ptr<const PreparedEntry> prepared(const std::string& id);

    /// Bytes (estimated) and number of the prepared scenes kept, and bytes of the stored files.
    uint64_t prepared_bytes();
    size_t prepared_count();
    uint64_t stored_bytes();
    /// Scenes evicted to make room for uploads since the start.
    int64_t evictions();

    /// Removes the record and file unless a queued or running job uses the scene (checked in
    /// the same transaction as the delete). Returns 0 when removed, the number of such jobs
    /// when not, -1 when there is no such scene.
    int64_t remove_if_unused(const std::string& id);

    /// The summary JSON the API returns for a loaded scene.
    static Json describe(const std::string& id, const Scene& scene, int64_t bytes,
                         const std::string& format);

  private:
    std::string path_for(const std::string& id, const std::string& format) const;
    void make_room(const std::string& id, uint64_t bytes) PBGI_REQUIRES(store_mutex_);
    void touch(const std::string& id);
    /// Drops a scene's files and prepared entry (its record is already gone).
    void drop_files(const std::string& id);

    std::string dir_;
    Database& db_;
    LoadLimits limits_;
    size_t slots_;
    uint64_t prepared_budget_ = 2ull << 30, store_budget_ = 0;
    // Lock order: store_mutex_ before mutex_ (and before the database's).
    Mutex store_mutex_ PBGI_ACQUIRED_BEFORE(mutex_);  ///< one store or delete of files at a time
    Mutex mutex_;                                     ///< the prepared scenes and use times
    std::list<std::pair<std::string, std::shared_ptr<const PreparedEntry>>> lru_
        PBGI_GUARDED_BY(mutex_);
    size_t lru_bytes_ PBGI_GUARDED_BY(mutex_) = 0;
    std::map<std::string, std::shared_future<std::shared_ptr<const PreparedEntry>>> loading_
        PBGI_GUARDED_BY(mutex_);
    /// This process's uses; else created_ms.
    std::map<std::string, int64_t> last_used_ms_ PBGI_GUARDED_BY(mutex_);
    int64_t evictions_ PBGI_GUARDED_BY(mutex_) = 0;
};

/// Checks a GLB's 12-byte header and chunk table and the nesting depth of its JSON (or of a .gltf
/// body) before the loader sees it. Throws ApiError 400 `invalid_glb` / `invalid_json`.
void precheck_scene_body(const std::string& body, const std::string& format, int max_json_depth);

}  // namespace pbgi::server
