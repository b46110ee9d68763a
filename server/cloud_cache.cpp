#include "cloud_cache.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <vector>

#include "cloud_file.h"
#include "util/timer.h"

namespace pbgi::server {
namespace fs = std::filesystem;

namespace {
constexpr const char* kExt = CloudDir::kExt;
}

CloudCache::CloudCache(std::string dir, uint64_t max_bytes, uint64_t max_disk_bytes)
    : dir_(dir),
      files_(std::move(dir), max_disk_bytes),
      max_bytes_(max_bytes),
      max_disk_bytes_(max_disk_bytes) {}

CloudKeys CloudCache::keys(const std::string& geometry_digest, const std::string& lighting_digest,
                           const RenderSettings& settings) {
    return cloud_keys(geometry_digest, lighting_digest, settings);
}

std::shared_ptr<const BakedCloud> CloudCache::load_from_disk(const std::string& key) {
    bool corrupt = false;
    std::string why;
    auto cloud = files_.load(key, &corrupt, &why);
    if (corrupt) {
        spdlog::warn("cache file {} is corrupt ({}); set aside as .corrupt, rebaking",
                     files_.path_for(key), why);
        MutexLock lock(mutex_);
        ++counters_.corrupt_files;
    } else if (!cloud && !why.empty()) {
        spdlog::warn("cannot read cache file {}: {}; rebaking", files_.path_for(key), why);
    }
    return cloud;
}

void CloudCache::save_to_disk(const std::string& key, const BakedCloud& baked,
                              const RenderSettings& s) {
    try {
        MutexLock lock(disk_mutex_);
        files_.save(key, baked, s);
        trim_disk();
    } catch (const std::exception& e) {
        // The render goes on from memory; only the restart reuse is lost.
        spdlog::warn("cannot write cache file for {}: {}", key, e.what());
        MutexLock lock(mutex_);
        ++counters_.disk_write_failures;
    }
}

void CloudCache::trim_disk() {
    struct File {
        fs::path path;
        uint64_t bytes;
        fs::file_time_type mtime;
    };
    std::vector<File> files;
    uint64_t total = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
        if (!e.is_regular_file(ec) || e.path().extension() != kExt) continue;
        File f{e.path(), uint64_t(e.file_size(ec)), e.last_write_time(ec)};
        total += f.bytes;
        files.push_back(f);
    }
    std::sort(files.begin(), files.end(),
              [](const File& a, const File& b) { return a.mtime < b.mtime; });
    for (size_t i = 0; i < files.size() && total > max_disk_bytes_; ++i) {
        fs::remove(files[i].path, ec);
        total -= files[i].bytes;
    }
}

void CloudCache::insert_locked(const std::string& key, Entry entry) {
    const bool geometry = entry.geometry != nullptr;
    entry.bytes = geometry ? entry.geometry->bytes() : entry.cloud->bytes();
    if (entries_.count(key)) return;
    if (entry.bytes > max_bytes_) return;  // too big to keep: the job still uses it
    lru_.push_front(key);
    entry.lru = lru_.begin();
    (geometry ? geometry_bytes_ : bytes_) += entry.bytes;
    entries_[key] = std::move(entry);
    while (bytes_ + geometry_bytes_ > max_bytes_ && !lru_.empty()) {
        const std::string victim = lru_.back();
        ++(entries_[victim].geometry ? counters_.geometry_evictions : counters_.evictions);
        erase_locked(victim);
    }
}

void CloudCache::erase_locked(const std::string& key) {
    auto it = entries_.find(key);
    if (it == entries_.end()) return;
    (it->second.geometry ? geometry_bytes_ : bytes_) -= it->second.bytes;
    lru_.erase(it->second.lru);
    entries_.erase(it);
}

CloudCache::GeometryResult CloudCache::get_or_bake_geometry(const std::string& key,
                                                            const PreparedScene& scene,
                                                            const RenderSettings& settings,
                                                            Progress* progress) {
    for (;;) {
        std::shared_future<std::shared_ptr<const CloudGeometry>> shared;
        std::promise<std::shared_ptr<const CloudGeometry>> promise;
        {
            MutexLock lock(mutex_);
            auto it = entries_.find(key);
            if (it != entries_.end()) {
                lru_.splice(lru_.begin(), lru_, it->second.lru);
                ++counters_.geometry_hits;
                counters_.geometry_saved_ms += it->second.bake_ms;
                return GeometryResult{it->second.geometry, Source::Memory, 0.0, it->second.bake_ms};
            }
            auto f = geometry_in_flight_.find(key);
            if (f != geometry_in_flight_.end())
                shared = f->second;
            else
                geometry_in_flight_[key] = promise.get_future().share();
        }
        if (shared.valid()) {
            Timer wait;
            while (shared.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready)
                check_canceled(progress);
            try {
                auto geometry = shared.get();
                MutexLock lock(mutex_);
                ++counters_.geometry_hits;
                return GeometryResult{geometry, Source::Shared, wait.ms(), 0.0};
            } catch (const Canceled&) {
                check_canceled(progress);
                continue;  // the baking job was canceled, not us: bake it ourselves
            }
        }
        Timer t;
        try {
            auto geometry = bake_geometry(scene, settings, progress);
            const double ms = t.ms();
            MutexLock lock(mutex_);
            ++counters_.geometry_misses;
            Entry e;
            e.geometry = geometry;
            e.bake_ms = ms;
            insert_locked(key, std::move(e));
            geometry_in_flight_.erase(key);
            promise.set_value(geometry);
            return GeometryResult{geometry, Source::Baked, ms, 0.0};
        } catch (...) {
            MutexLock lock(mutex_);
            geometry_in_flight_.erase(key);
            promise.set_exception(std::current_exception());
            throw;
        }
    }
}

CloudCache::Result CloudCache::get_or_bake(const CloudKeys& keys, const std::string& scene_id,
                                           const PreparedScene& scene,
                                           const RenderSettings& settings, Progress* progress) {
    const std::string& key = keys.lit;
    {
        MutexLock lock(mutex_);
        scene_keys_[scene_id].insert({keys.geometry, keys.lit});
    }
    for (;;) {
        std::shared_future<std::shared_ptr<const BakedCloud>> shared;
        std::promise<std::shared_ptr<const BakedCloud>> promise;
        {
            MutexLock lock(mutex_);
            auto it = entries_.find(key);
            if (it != entries_.end()) {
                lru_.splice(lru_.begin(), lru_, it->second.lru);
                ++counters_.hits;
                ++counters_.memory_hits;
                Result r;
                r.cloud = it->second.cloud;
                r.source = Source::Memory;
                return r;
            }
            auto f = in_flight_.find(key);
            if (f != in_flight_.end()) {
                shared = f->second;
            } else {
                in_flight_[key] = promise.get_future().share();
            }
        }

        if (shared.valid()) {
            // Another job is baking this cloud: wait for it, still honouring our own cancel.
            Timer wait;
            while (shared.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready)
                check_canceled(progress);
            try {
                auto cloud = shared.get();
                MutexLock lock(mutex_);
                ++counters_.hits;
                ++counters_.shared_hits;
                Result r;
                r.cloud = cloud;
                r.source = Source::Shared;
                r.bake_ms = wait.ms();
                return r;
            } catch (const Canceled&) {
                check_canceled(progress);
                continue;  // the baking job was canceled, not us: bake it ourselves
            }
        }

        // We own the bake for this key.
        auto finish = [&](std::shared_ptr<const BakedCloud> cloud, std::exception_ptr error) {
            MutexLock lock(mutex_);
            if (cloud) {
                Entry e;
                e.cloud = cloud;
                insert_locked(key, std::move(e));
            }
            in_flight_.erase(key);
            if (error)
                promise.set_exception(error);
            else
                promise.set_value(cloud);
        };
        try {
            Timer t;
            // A cloud read from the cache folder: counted as a disk hit and handed to waiters.
            auto disk_hit = [&](std::shared_ptr<const BakedCloud> cloud) {
                Result r;
                r.cloud = cloud;
                r.source = Source::Disk;
                r.load_ms = t.ms();
                {
                    MutexLock lock(mutex_);
                    ++counters_.hits;
                    ++counters_.disk_hits;
                }
                finish(cloud, nullptr);
                return r;
            };
            if (auto cloud = load_from_disk(key)) return disk_hit(cloud);
            // Another process sharing the folder may be baking it: wait for its lock, then
            // read what it wrote (issue 17: one bake per cloud for the whole cluster).
            std::shared_ptr<void> held;
            if (bake_lock_) {
                held = bake_lock_->acquire(key, progress);
                if (auto cloud = load_from_disk(key)) return disk_hit(cloud);
            }
            if (progress) progress->phase("baking");
            t = Timer();
            Result r;
            GeometryResult g = get_or_bake_geometry(keys.geometry, scene, settings, progress);
            r.geometry = g.source;
            r.geometry_ms = g.ms;
            r.saved_ms = g.saved_ms;
            Timer lighting;
            auto cloud = light_point_cloud(scene, *g.geometry, settings, progress);
            r.lighting_ms = lighting.ms();
            r.cloud = cloud;
            r.bake_ms = t.ms();
            {
                MutexLock lock(mutex_);
                ++counters_.misses;
                ++counters_.bakes;
            }
            // On disk before the in-flight entry goes: under memory pressure the cloud can be
            // evicted as soon as it is inserted, and a getter in between would bake it again.
            save_to_disk(key, *cloud, settings);
            if (bake_lock_) bake_lock_->baked(key, cloud->bytes(), r.bake_ms);
            finish(cloud, nullptr);
            return r;
        } catch (...) {
            finish(nullptr, std::current_exception());
            throw;
        }
    }
}

CacheStats CloudCache::stats() {
    CacheStats s;
    {
        MutexLock lock(mutex_);
        s = counters_;
        for (const auto& [k, e] : entries_) ++(e.geometry ? s.geometry_entries : s.entries);
        s.bytes = int64_t(bytes_);
        s.geometry_bytes = int64_t(geometry_bytes_);
    }
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
        if (!e.is_regular_file(ec) || e.path().extension() != kExt) continue;
        ++s.disk_entries;
        s.disk_bytes += int64_t(e.file_size(ec));
    }
    return s;
}

void CloudCache::clear() {
    {
        MutexLock lock(mutex_);
        entries_.clear();
        lru_.clear();
        bytes_ = geometry_bytes_ = 0;
        scene_keys_.clear();
    }
    MutexLock lock(disk_mutex_);
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
        const std::string name = e.path().filename().string();
        if (name.find(kExt) != std::string::npos) fs::remove(e.path(), ec);
    }
}

void CloudCache::erase_scene(const std::string& scene_id) {
    std::set<std::string> drop;
    {
        MutexLock lock(mutex_);
        auto it = scene_keys_.find(scene_id);
        if (it == scene_keys_.end()) return;
        drop = it->second;
        scene_keys_.erase(it);
        for (const auto& [other, keys] : scene_keys_)
            for (const std::string& k : keys) drop.erase(k);
        for (const std::string& k : drop) erase_locked(k);
    }
    MutexLock lock(disk_mutex_);
    std::error_code ec;
    for (const std::string& k : drop) fs::remove(files_.path_for(k), ec);
}

}  // namespace pbgi::server
