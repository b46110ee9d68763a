#include "cloud_dir.h"

#include <fcntl.h>
#include <sys/stat.h>

#include <filesystem>
#include <vector>

#include "scene/scene_digest.h"
#include "util.h"

namespace pbgi::server {
namespace fs = std::filesystem;

CloudKeys cloud_keys(const std::string& geometry_digest, const std::string& lighting_digest,
                     const RenderSettings& settings) {
    const std::string version =
        ";format=" + std::to_string(kCloudFormatVersion) + ";pbgi=" PBGI_VERSION;
    CloudKeys k;
    const std::string geometry =
        "geometry=" + geometry_digest + ";" + geometry_bake_key(settings) + version;
    k.geometry = "geo-" + sha256_hex(geometry).substr(0, 40);
    k.lit = "pc-" + sha256_hex(geometry + ";lighting=" + lighting_digest + ";" +
                               lighting_bake_key(settings))
                        .substr(0, 40);
    return k;
}

void scene_digests(const Scene& scene, std::string* geometry_digest, std::string* lighting_digest) {
    Sha256 geometry, lighting;
    write_geometry_bytes(scene, [&](const void* p, size_t n) { geometry.update(p, n); });
    write_lighting_bytes(scene, [&](const void* p, size_t n) { lighting.update(p, n); });
    *geometry_digest = geometry.hex();
    *lighting_digest = lighting.hex();
}

CloudFileMeta cloud_meta(const std::string& key, const RenderSettings& s) {
    CloudFileMeta meta;
    meta.key = key;
    meta.include_emission = s.area_lights == AreaLightMode::Surfels;
    meta.octree.leaf_size = s.leaf_size;
    meta.octree.cluster_sh = s.cluster_sh;
    meta.octree.sh_tolerance = float(s.sh_tolerance);
    meta.octree.max_lobes = s.vmf_lobes;
    return meta;
}

CloudDir::CloudDir(std::string dir, uint64_t max_file_bytes)
    : dir_(std::move(dir)), max_file_bytes_(max_file_bytes) {
    fs::create_directories(dir_);
}

std::string CloudDir::path_for(const std::string& key) const { return dir_ + "/" + key + kExt; }

std::shared_ptr<const BakedCloud> CloudDir::load(const std::string& key, bool* corrupt,
                                                 std::string* why) const {
    *corrupt = false;
    const std::string path = path_for(key);
    std::error_code ec;
    if (!fs::is_regular_file(fs::symlink_status(path, ec))) {
        // A symlink or other oddity under our name is never followed; set it aside.
        if (fs::exists(fs::symlink_status(path, ec))) {
            fs::rename(path, path + ".corrupt", ec);
            *corrupt = true;
            if (why) *why = "not a regular file";
        }
        return nullptr;
    }
    try {
        // Issue 7: an oversized file must not be read into memory whole.
        const uintmax_t size = fs::file_size(path, ec);
        if (!ec && size > max_file_bytes_)
            throw CorruptCloudFile(std::to_string(size) + " bytes, over --cache-disk-bytes");
        std::vector<uint8_t> bytes = read_file(path);
        auto cloud = decode_cloud(bytes.data(), bytes.size(), key);
        ::utimensat(AT_FDCWD, path.c_str(), nullptr, 0);  // disk LRU by mtime
        return cloud;
    } catch (const CorruptCloudFile& e) {
        fs::rename(path, path + ".corrupt", ec);
        *corrupt = true;
        if (why) *why = e.what();
    } catch (const std::exception& e) {
        if (why) *why = e.what();
    }
    return nullptr;
}

void CloudDir::save(const std::string& key, const BakedCloud& baked,
                    const RenderSettings& settings) const {
    std::vector<uint8_t> bytes = encode_cloud(baked, cloud_meta(key, settings));
    write_file_atomic(path_for(key), bytes.data(), bytes.size());
}

}  // namespace pbgi::server
