#pragma once
/// Uploaded scenes: files named by the SHA-256 of their bytes in `<data>/scenes`, their records in
/// the database, and a small LRU of PreparedScenes (BVH + lights) so a scene's second job starts
/// rendering at once.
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

namespace pbgi::server {

class SceneStore {
  public:
    SceneStore(std::string dir, Database& db, LoadLimits limits, size_t prepared_slots);

    /// Validates and stores an upload (`format` "glb" or "gltf"); returns its record and whether
    /// it was new. Throws InvalidScene (422), ApiError (400 for a broken GLB container).
    SceneRow store(const std::string& body, const std::string& format, bool* created);

    /// The prepared scene for a stored id (loaded and built once, then shared).
    std::shared_ptr<const PreparedScene> prepared(const std::string& id);

    /// Removes the file and record; the caller checks no job still needs it.
    void remove(const std::string& id);

    /// The summary JSON the API returns for a loaded scene.
    static Json describe(const std::string& id, const Scene& scene, int64_t bytes,
                         const std::string& format);

  private:
    std::string path_for(const std::string& id, const std::string& format) const;

    std::string dir_;
    Database& db_;
    LoadLimits limits_;
    size_t slots_;
    std::mutex mutex_;
    std::list<std::pair<std::string, std::shared_ptr<const PreparedScene>>> lru_;
    std::map<std::string, std::shared_future<std::shared_ptr<const PreparedScene>>> loading_;
    std::mutex store_mutex_;
};

/// Checks a GLB's 12-byte header and chunk table and the nesting depth of its JSON (or of a .gltf
/// body) before the loader sees it. Throws ApiError 400 `invalid_glb` / `invalid_json`.
void precheck_scene_body(const std::string& body, const std::string& format, int max_json_depth);

}  // namespace pbgi::server
