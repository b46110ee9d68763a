#include "scene_store.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "api_error.h"
#include "scene/gltf_container.h"
#include "scene/scene_digest.h"
#include "util/error.h"
#include "util/timer.h"

namespace pbgi::server {
namespace fs = std::filesystem;

namespace {

// True when the stored file holds exactly the uploaded bytes (an upload of a known scene repairs
// a file that was damaged on disk instead of trusting it).
bool stored_intact(const std::string& path, const std::string& body) {
    std::error_code ec;
    if (fs::file_size(path, ec) != body.size() || ec) return false;
    try {
        const std::vector<uint8_t> bytes = read_file(path);
        return std::memcmp(bytes.data(), body.data(), body.size()) == 0;
    } catch (const std::exception&) {
        return false;
    }
}

Json vec_json(const Vec3& v) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return nullptr;
    return Json::array({v.x, v.y, v.z});
}

}  // namespace

void precheck_scene_body(const std::string& body, const std::string& format, int max_json_depth) {
    const bool magic = has_glb_magic(reinterpret_cast<const uint8_t*>(body.data()), body.size());
    if (format == "gltf") {
        if (magic)
            throw ApiError(415, "unsupported_media_type",
                           "body is a GLB; send it as model/gltf-binary", "Content-Type");
        if (json_depth(body, max_json_depth) > max_json_depth)
            throw ApiError(400, "invalid_json",
                           "JSON nested deeper than " + std::to_string(max_json_depth) + " levels");
        return;
    }
    // The loader's own container checks (scene/gltf_container.h), so both refuse alike.
    GlbLayout glb;
    try {
        glb = check_glb(reinterpret_cast<const uint8_t*>(body.data()), body.size());
    } catch (const InvalidScene& e) {
        throw ApiError(400, "invalid_glb", e.message(), e.where());
    }
    if (glb.length != body.size())
        throw ApiError(400, "invalid_glb",
                       "header length " + std::to_string(glb.length) + " but the body has " +
                           std::to_string(body.size()) + " bytes",
                       "header.length");
    std::string_view json(body.data() + glb.json_offset, glb.json_length);
    if (json_depth(json, max_json_depth) > max_json_depth)
        throw ApiError(400, "invalid_json",
                       "JSON nested deeper than " + std::to_string(max_json_depth) + " levels",
                       "chunks[0]");
}

size_t estimate_prepared_bytes(const Scene& scene) {
    size_t bytes = scene.positions.size() * (2 * sizeof(Vec3) + sizeof(Vec2)) +
                   scene.triangles.size() * (sizeof(glm::uvec3) + sizeof(uint32_t));
    for (const Texture& t : scene.textures) bytes += t.texels.size() * sizeof(Vec4);
    // Embree: vertex buffer (float3 padded to 16 B), index buffer, BVH; emitter table.
    bytes += scene.positions.size() * 16 + scene.triangles.size() * (12 + 128);
    bytes += size_t(scene.stats.emissive_triangles) * 64;
    return bytes;
}

SceneStore::SceneStore(std::string dir, Database& db, LoadLimits limits, size_t prepared_slots)
    : dir_(std::move(dir)), db_(db), limits_(limits), slots_(std::max<size_t>(1, prepared_slots)) {
    fs::create_directories(dir_);
}

void SceneStore::set_budgets(uint64_t prepared_bytes, uint64_t store_bytes) {
    MutexLock lock(mutex_);
    prepared_budget_ = prepared_bytes;
    store_budget_ = store_bytes;
}

void SceneStore::touch(const std::string& id) {
    MutexLock lock(mutex_);
    last_used_ms_[id] = now_ms();
}

uint64_t SceneStore::prepared_bytes() {
    MutexLock lock(mutex_);
    return lru_bytes_;
}

size_t SceneStore::prepared_count() {
    MutexLock lock(mutex_);
    return lru_.size();
}

uint64_t SceneStore::stored_bytes() {
    uint64_t total = 0;
    for (const SceneRow& r : db_.list_scenes()) total += uint64_t(r.bytes);
    return total;
}

int64_t SceneStore::evictions() {
    MutexLock lock(mutex_);
    return evictions_;
}

// Called under store_mutex_, so two uploads never evict for each other at once.
void SceneStore::make_room(const std::string& id, uint64_t bytes) {
    if (store_budget_ == 0) return;
    std::vector<SceneRow> rows = db_.list_scenes();
    uint64_t total = 0;
    for (const SceneRow& r : rows) total += uint64_t(r.bytes);
    if (total + bytes <= store_budget_) return;
    auto last_use = [&](const SceneRow& r) {
        MutexLock lock(mutex_);
        auto it = last_used_ms_.find(r.id);
        return it != last_used_ms_.end() ? it->second : r.created_ms;
    };
    std::vector<std::pair<int64_t, SceneRow>> order;
    for (const SceneRow& r : rows)
        if (r.id != id) order.emplace_back(last_use(r), r);
    std::sort(order.begin(), order.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [used, r] : order) {
        if (total + bytes <= store_budget_) break;
        // A scene a queued or running job needs is never evicted; the check and the delete are
        // one transaction, so a job submitted meanwhile either keeps the scene or gets 404.
        if (db_.delete_scene_if_unused(r.id) != 0) continue;
        spdlog::info("scene store over --scene-store-bytes: evicted scene {} ({} bytes)", r.id,
                     r.bytes);
        drop_files(r.id);
        total -= uint64_t(r.bytes);
        MutexLock lock(mutex_);
        ++evictions_;
    }
    if (total + bytes > store_budget_)
        throw ApiError(507, "insufficient_storage",
                       "the scene store holds " + std::to_string(total) +
                           " bytes of scenes that queued or running jobs need; this upload of " +
                           std::to_string(bytes) + " bytes does not fit under the limit of " +
                           std::to_string(store_budget_) + " bytes (--scene-store-bytes)",
                       "body");
}

std::string SceneStore::path_for(const std::string& id, const std::string& format) const {
    return dir_ + "/" + id + (format == "glb" ? ".glb" : ".gltf");
}

Json SceneStore::describe(const std::string& id, const Scene& scene, int64_t bytes,
                          const std::string& format) {
    Json bounds = nullptr;
    if (!scene.bounds.empty())
        bounds = {{"min", vec_json(scene.bounds.lo)}, {"max", vec_json(scene.bounds.hi)}};
    return Json{{"id", id},
                {"format", format},
                {"bytes", bytes},
                {"triangles", scene.stats.triangles},
                {"dropped_degenerate", scene.stats.dropped_degenerate},
                {"lights", scene.lights.size()},
                {"emitters", scene.stats.emissive_triangles},
                {"cameras", scene.cameras.size()},
                {"materials", scene.materials.size()},
                {"bounds", bounds},
                {"warnings", scene.warnings}};
}

SceneRow SceneStore::store(const std::string& body, const std::string& format, bool* created) {
    const std::string id = sha256_hex(body);
    *created = false;
    if (auto row = db_.get_scene(id)) {
        if (stored_intact(path_for(id, row->format), body)) {
            touch(id);
            return *row;
        }
    }
    Scene scene =
        load_gltf_memory(reinterpret_cast<const uint8_t*>(body.data()), body.size(), limits_);
    SceneRow row;
    row.id = id;
    row.format = format;
    row.bytes = int64_t(body.size());
    row.info = describe(id, scene, row.bytes, format);
    row.created_ms = now_ms();
    // Two uploads of the same bytes at once write the same file; serialize so each sees a
    // complete one.
    MutexLock lock(store_mutex_);
    if (auto existing = db_.get_scene(id)) {
        if (stored_intact(path_for(id, existing->format), body)) return *existing;
    }
    make_room(id, body.size());
    touch(id);
    write_file_atomic(path_for(id, format), body.data(), body.size());
    db_.put_scene(row);
    *created = true;
    return row;
}

std::shared_ptr<const PreparedEntry> SceneStore::prepared(const std::string& id) {
    std::promise<std::shared_ptr<const PreparedEntry>> promise;
    std::shared_future<std::shared_ptr<const PreparedEntry>> wait;
    {
        MutexLock lock(mutex_);
        last_used_ms_[id] = now_ms();
        for (auto it = lru_.begin(); it != lru_.end(); ++it) {
            if (it->first == id) {
                lru_.splice(lru_.begin(), lru_, it);
                return lru_.front().second;
            }
        }
        auto f = loading_.find(id);
        if (f != loading_.end())
            wait = f->second;
        else
            loading_[id] = promise.get_future().share();
    }
    if (wait.valid()) return wait.get();
    try {
        auto row = db_.get_scene(id);
        if (!row) throw ApiError(404, "not_found", "scene " + id + " not found", "scene");
        const std::string path = path_for(id, row->format);
        std::vector<uint8_t> bytes = read_file(path);
        if (sha256_hex(bytes.data(), bytes.size()) != id) {
            // The id is the upload's SHA-256: these bytes are not what was uploaded (a disk or
            // a hand changed them). Set the file aside, so the next upload stores it afresh.
            std::error_code ec;
            fs::rename(path, path + ".corrupt", ec);
            spdlog::error("scene {}: the stored file no longer hashes to its id; set aside as {}",
                          id, path + ".corrupt");
            throw pbgi::Error("scene_corrupt", "scene",
                              "the stored file of scene " + id +
                                  " no longer matches its SHA-256; upload the scene again");
        }
        Timer t;
        Scene scene = load_gltf_memory(bytes.data(), bytes.size(), limits_);
        auto entry = std::make_shared<PreparedEntry>();
        entry->bytes = estimate_prepared_bytes(scene);
        entry->scene = std::make_shared<const PreparedScene>(std::move(scene));
        Sha256 geometry, lighting;
        write_geometry_bytes(entry->scene->scene(),
                             [&](const void* p, size_t n) { geometry.update(p, n); });
        write_lighting_bytes(entry->scene->scene(),
                             [&](const void* p, size_t n) { lighting.update(p, n); });
        entry->geometry_digest = geometry.hex();
        entry->lighting_digest = lighting.hex();
        std::shared_ptr<const PreparedEntry> prepared = entry;
        spdlog::debug("scene {} prepared in {:.1f} ms (about {} bytes)", id, t.ms(), entry->bytes);
        MutexLock lock(mutex_);
        lru_.emplace_front(id, prepared);
        lru_bytes_ += prepared->bytes;
        // Keep the newest even when it alone is over budget: its jobs are running anyway.
        while (lru_.size() > 1 && (lru_.size() > slots_ || lru_bytes_ > prepared_budget_)) {
            lru_bytes_ -= lru_.back().second->bytes;
            lru_.pop_back();
        }
        loading_.erase(id);
        promise.set_value(prepared);
        return prepared;
    } catch (...) {
        MutexLock lock(mutex_);
        loading_.erase(id);
        promise.set_exception(std::current_exception());
        throw;
    }
}

int64_t SceneStore::remove_if_unused(const std::string& id) {
    // Under store_mutex_, so an upload of the same bytes cannot write its file between our
    // record delete and our file delete (a record without a file).
    MutexLock store_lock(store_mutex_);
    const int64_t n = db_.delete_scene_if_unused(id);
    if (n == 0) drop_files(id);
    return n;
}

void SceneStore::drop_files(const std::string& id) {
    {
        MutexLock lock(mutex_);
        for (auto it = lru_.begin(); it != lru_.end();) {
            if (it->first == id) {
                lru_bytes_ -= it->second->bytes;
                it = lru_.erase(it);
            } else {
                ++it;
            }
        }
        last_used_ms_.erase(id);
    }
    std::error_code ec;
    for (const char* format : {"glb", "gltf"}) {
        fs::remove(path_for(id, format), ec);
        fs::remove(path_for(id, format) + ".corrupt", ec);
    }
}

}  // namespace pbgi::server
