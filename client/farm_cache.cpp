#include "farm_cache.h"

#include <cstdio>

#include "cloud_dir.h"
#include "file_lock.h"
#include "util/timer.h"

namespace pbgi {

FarmCloud farm_cloud(const std::string& dir, const PreparedScene& scene,
                     const RenderSettings& settings, Progress* progress) {
    FarmCloud out;
    std::string geometry, lighting;
    server::scene_digests(scene.scene(), &geometry, &lighting);
    out.key = server::cloud_keys(geometry, lighting, settings).lit;
    // No size cap beyond what fits in memory: the folder is the user's, not a daemon's budget.
    const server::CloudDir files(dir, ~0ull);
    Timer t;
    // The lock first, then the file: a process that finds the lock held waits for the bake and
    // then reads its file instead of baking the same cloud again.
    server::FileLock lock(dir + "/" + out.key + ".lock", progress);
    out.waited = lock.waited();
    out.lock_ms = t.ms();
    t = Timer();
    std::string why;
    out.cloud = files.load(out.key, &out.corrupt_found, &why);
    out.load_ms = t.ms();
    if (out.corrupt_found)
        std::fprintf(stderr, "warning: cloud file %s is corrupt (%s); set aside, rebaking\n",
                     files.path_for(out.key).c_str(), why.c_str());
    if (out.cloud) return out;
    if (progress) progress->phase("baking");
    t = Timer();
    out.cloud = bake_point_cloud(scene, settings, progress);
    out.bake_ms = t.ms();
    out.baked = true;
    files.save(out.key, *out.cloud, settings);
    return out;
}

}  // namespace pbgi
