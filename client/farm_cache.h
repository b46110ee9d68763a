#pragma once
/// `pbgi render --cache-dir DIR`: the lit point cloud comes from DIR when another process (a farm
/// task, or pbgid with that folder as its cache) baked it, else it is baked here under DIR's lock
/// for the key and written for the next one, so shots of one scene run as separate farm tasks
/// bake Step I once. The files and keys are pbgid's (store/cloud_dir.h).
#include <memory>
#include <string>

#include "render/bake.h"
#include "render/prepared_scene.h"
#include "render/settings.h"
#include "util/progress.h"

namespace pbgi {

/// Where the cloud came from, for --stats.
struct FarmCloud {
    std::shared_ptr<const BakedCloud> cloud;
    std::string key;             ///< the cache key (the file's name)
    bool baked = false;          ///< this process baked it
    bool waited = false;         ///< another process held the lock first
    bool corrupt_found = false;  ///< a corrupt file was set aside and rebaked
    double lock_ms = 0.0, load_ms = 0.0, bake_ms = 0.0;
};

/// The cloud for `scene` and `settings` through the folder `dir` (created when missing).
/// Throws what the bake throws, OutputError when the folder cannot be used.
FarmCloud farm_cloud(const std::string& dir, const PreparedScene& scene,
                     const RenderSettings& settings, Progress* progress);

}  // namespace pbgi
