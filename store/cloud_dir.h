#pragma once
/// A folder of lit-cloud files, `<key>.pbpc` (cloud_file.h's format), content-addressed by the
/// cache key: pbgid's disk cache level, a `--shared-dir` that several nodes mount, and the folder
/// of `pbgi render --cache-dir`. The key is a hash of everything the bake reads, so any process
/// that computes the same key may use the file another wrote. Writes go through a temporary file
/// and an atomic rename; the file's checksum and key are checked on every read.
#include <cstdint>
#include <memory>
#include <string>

#include "cloud_file.h"
#include "render/bake.h"
#include "render/settings.h"

namespace pbgi::server {

/// The two keys of one bake.
struct CloudKeys {
    std::string geometry;  ///< "geo-" + 40 hex
    std::string lit;       ///< "pc-" + 40 hex; also the cache file's name
};

/// The cache keys for a scene with these digests (SHA-256 hex of write_geometry_bytes and
/// write_lighting_bytes) and settings; safe as file names. Includes the file format version and
/// the pbgi version, so a newer build never reads an older build's cloud.
CloudKeys cloud_keys(const std::string& geometry_digest, const std::string& lighting_digest,
                     const RenderSettings& settings);

/// The geometry and lighting digests of a scene, as pbgid's scene store computes them.
void scene_digests(const Scene& scene, std::string* geometry_digest, std::string* lighting_digest);

/// What a cloud file records besides the cloud, for these settings.
CloudFileMeta cloud_meta(const std::string& key, const RenderSettings& settings);

/// Reads and writes the cloud files of one folder.
class CloudDir {
  public:
    /// `max_file_bytes`: a bigger file is corrupt (never read whole into memory).
    CloudDir(std::string dir, uint64_t max_file_bytes);

    static constexpr const char* kExt = ".pbpc";
    const std::string& dir() const { return dir_; }
    std::string path_for(const std::string& key) const;

    /// The cloud stored under `key`, or nullptr when there is none. A corrupt file (or a link
    /// or other oddity under the name) is renamed to `.corrupt` and `*corrupt` set; an
    /// unreadable one is logged as a miss. Touches the file's mtime (LRU by mtime).
    std::shared_ptr<const BakedCloud> load(const std::string& key, bool* corrupt,
                                           std::string* why = nullptr) const;
    /// Writes `baked` under `key` (temporary file, fsync, rename). Throws OutputError or
    /// pbgi::Error insufficient_storage.
    void save(const std::string& key, const BakedCloud& baked,
              const RenderSettings& settings) const;

  private:
    std::string dir_;
    uint64_t max_file_bytes_;
};

}  // namespace pbgi::server
