// Health, version, the spec, metrics and the cache: the routes that operate the daemon.
#include <sstream>

#include "cloud_file.h"
#include "http_response.h"
#include "openapi_asset.h"
#include "routes.h"

#ifndef PBGI_VERSION
#define PBGI_VERSION "0.0.0"
#endif

namespace pbgi::server {
namespace {

// Prometheus text for GET /metrics.
std::string metrics_text(ApiContext& c) {
    std::ostringstream o;
    o << "# HELP pbgid_jobs Jobs by state.\n# TYPE pbgid_jobs gauge\n";
    for (const auto& [state, n] : c.db.count_jobs_by_state())
        o << "pbgid_jobs{state=\"" << state << "\"} " << n << "\n";
    o << "# HELP pbgid_queue_length Jobs waiting for a worker.\n"
         "# TYPE pbgid_queue_length gauge\npbgid_queue_length "
      << c.scheduler.queue_length() << "\n";
    o << "# HELP pbgid_running_jobs Jobs rendering now.\n"
         "# TYPE pbgid_running_jobs gauge\npbgid_running_jobs "
      << c.scheduler.running() << "\n";
    const CacheStats s = c.cache.stats();
    auto counter = [&](const char* name, const char* help, int64_t v) {
        o << "# HELP " << name << " " << help << "\n# TYPE " << name << " counter\n"
          << name << " " << v << "\n";
    };
    auto gauge = [&](const char* name, const char* help, int64_t v) {
        o << "# HELP " << name << " " << help << "\n# TYPE " << name << " gauge\n"
          << name << " " << v << "\n";
    };
    counter("pbgid_cache_hits_total", "Point-cloud cache hits (memory, disk, shared).", s.hits);
    counter("pbgid_cache_misses_total", "Point-cloud cache misses.", s.misses);
    counter("pbgid_cache_bakes_total", "Point clouds baked.", s.bakes);
    counter("pbgid_cache_disk_hits_total", "Point clouds read back from disk.", s.disk_hits);
    counter("pbgid_cache_corrupt_files_total", "Cache files set aside as corrupt.",
            s.corrupt_files);
    counter("pbgid_cache_geometry_hits_total",
            "Lit-cloud misses that reused a cached surfel geometry.", s.geometry_hits);
    counter("pbgid_cache_geometry_misses_total", "Surfel geometries baked.", s.geometry_misses);
    gauge("pbgid_cache_geometry_bytes", "Bytes of surfel geometries held in memory.",
          s.geometry_bytes);
    gauge("pbgid_cache_bytes", "Bytes of point clouds held in memory.", s.bytes);
    gauge("pbgid_cache_entries", "Point clouds held in memory.", s.entries);
    gauge("pbgid_cache_disk_bytes", "Bytes of point-cloud files on disk.", s.disk_bytes);
    gauge("pbgid_prepared_scenes", "Loaded scenes with their BVH kept in memory.",
          int64_t(c.scenes.prepared_count()));
    gauge("pbgid_prepared_bytes", "Estimated bytes of the prepared scenes kept.",
          int64_t(c.scenes.prepared_bytes()));
    gauge("pbgid_scene_store_bytes", "Bytes of stored scene files.",
          int64_t(c.scenes.stored_bytes()));
    counter("pbgid_scene_evictions_total",
            "Scenes evicted to fit uploads under --scene-store-bytes.", c.scenes.evictions());
    gauge("pbgid_uptime_seconds", "Seconds since the daemon started.",
          (now_ms() - c.started_ms) / 1000);
    if (c.transport_metrics) o << c.transport_metrics();
    o << c.metrics.render_text();
    return o.str();
}

// The body of GET and DELETE /v1/cache.
Json cache_json(ApiContext& c) {
    const CacheStats s = c.cache.stats();
    return Json{{"entries", s.entries},
                {"bytes", s.bytes},
                {"hits", s.hits},
                {"misses", s.misses},
                {"memory_hits", s.memory_hits},
                {"disk_hits", s.disk_hits},
                {"shared_hits", s.shared_hits},
                {"bakes", s.bakes},
                {"evictions", s.evictions},
                {"corrupt_files", s.corrupt_files},
                {"disk_write_failures", s.disk_write_failures},
                {"disk_entries", s.disk_entries},
                {"disk_bytes", s.disk_bytes},
                {"max_bytes", c.config.cache_bytes},
                {"max_disk_bytes", c.config.cache_disk_bytes},
                {"geometry",
                 {{"entries", s.geometry_entries},
                  {"bytes", s.geometry_bytes},
                  {"hits", s.geometry_hits},
                  {"misses", s.geometry_misses},
                  {"evictions", s.geometry_evictions},
                  {"saved_ms", s.geometry_saved_ms},
                  {"persisted", false}}},
                {"total_bytes", s.bytes + s.geometry_bytes}};
}

}  // namespace

void add_ops_routes(RouteTable& t, ApiContext& c) {
    t.add("GET", "/livez", "/livez", [](const Request&, Response& res) {
        send_json(res, 200, {{"status", "alive"}});
    });
    t.add("GET", "/readyz", "/readyz", [&c](const Request&, Response& res) {
        if (!c.ready.load()) {
            const std::string why = c.db.unavailable_reason();
            throw ApiError(503, "not_ready", why.empty() ? "starting or stopping" : why, "", 2);
        }
        send_json(res, 200, {{"status", "ready"}});
    });
    t.add("GET", "/v1/version", "/v1/version", [](const Request&, Response& res) {
        send_json(res, 200,
                  {{"name", "pbgid"},
                   {"version", PBGI_VERSION},
                   {"api", "v1"},
                   {"cache_format", kCloudFormatVersion},
                   {"httplib", CPPHTTPLIB_VERSION}});
    });
    // The spec compiled in; its SHA-256 is its ETag.
    t.add("GET", R"(/v1/openapi\.yaml)", "/v1/openapi.yaml", [](const Request& req, Response& res) {
        static const std::string spec(reinterpret_cast<const char*>(openapi_assets().at(0).data),
                                      openapi_assets().at(0).size);
        static const std::string etag = "\"" + sha256_hex(spec.data(), spec.size()) + "\"";
        res.set_header("Cache-Control", "no-cache");
        if (not_modified(req, res, etag)) return;
        res.status = 200;
        res.set_content(spec, "application/yaml");
    });
    t.add("GET", "/metrics", "/metrics", [&c](const Request&, Response& res) {
        res.status = 200;
        res.set_content(metrics_text(c), "text/plain; version=0.0.4; charset=utf-8");
    });
    t.add("GET", "/v1/cache", "/v1/cache",
          [&c](const Request&, Response& res) { send_json(res, 200, cache_json(c)); });
    t.add("DELETE", "/v1/cache", "/v1/cache", [&c](const Request&, Response& res) {
        c.cache.clear();
        send_json(res, 200, cache_json(c));
    });
}

}  // namespace pbgi::server
