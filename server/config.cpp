#include "config.h"

#include <sys/stat.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "host_check.h"
#include "util.h"

namespace pbgi::server {
namespace {

bool split_listen(const std::string& listen, std::string& host, int& port) {
    std::string p;
    if (!listen.empty() && listen[0] == '[') {
        auto close = listen.find(']');
        if (close == std::string::npos || close + 1 >= listen.size() || listen[close + 1] != ':')
            return false;
        host = listen.substr(1, close - 1);
        p = listen.substr(close + 2);
    } else {
        auto colon = listen.rfind(':');
        if (colon == std::string::npos || colon == 0) return false;
        host = listen.substr(0, colon);
        p = listen.substr(colon + 1);
    }
    if (p.empty() || p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos)
        return false;
    port = std::stoi(p);
    return port <= 65535;
}

// "1000" keeps that many finished jobs; "90s", "30m", "12h", "7d" keep them that long; "0" all.
bool parse_retention(const std::string& text, int64_t& count, int64_t& age_ms) {
    count = age_ms = 0;
    if (text.empty() || text.size() > 12) return false;
    std::string digits = text;
    int64_t unit_ms = 0;
    switch (text.back()) {
        case 's':
            unit_ms = 1000;
            break;
        case 'm':
            unit_ms = 60 * 1000;
            break;
        case 'h':
            unit_ms = 3600 * 1000;
            break;
        case 'd':
            unit_ms = 86400 * 1000;
            break;
        default:
            break;
    }
    if (unit_ms) digits.pop_back();
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) return false;
    const int64_t n = std::stoll(digits);
    if (unit_ms)
        age_ms = n * unit_ms;
    else
        count = n;
    return true;
}

}  // namespace

bool is_loopback_host(const std::string& host) {
    return host == "localhost" || is_loopback_address(host);
}

bool parse_config(int argc, char** argv, Config& c, int& exit_code) {
    CLI::App app{"pbgid: the pbgi render daemon (HTTP API, job queue, point-cloud cache)"};
    app.set_version_flag("--version", PBGI_VERSION);
    std::string cache_bytes = "2G", cache_disk_bytes = "8G", max_upload = "256M", min_free = "64M";
    std::string prepared_bytes = "2G", scene_store_bytes = "16G", job_retention = "10000";
    std::string max_job_work = "10G", max_job_memory = "8G";
    app.add_option("--listen", c.listen, "host:port to listen on (port 0: any free port)")
        ->envname("PBGID_LISTEN")
        ->capture_default_str();
    app.add_option("--data-dir", c.data_dir, "folder for the job database, scenes, outputs, cache")
        ->envname("PBGID_DATA_DIR")
        ->capture_default_str();
    app.add_option("--workers", c.workers, "renders at once")
        ->envname("PBGID_WORKERS")
        ->check(CLI::Range(1, 256))
        ->capture_default_str();
    app.add_option("--threads", c.threads, "threads per render (0 = all cores)")
        ->envname("PBGID_THREADS")
        ->check(CLI::Range(0, 4096))
        ->capture_default_str();
    app.add_option("--http-threads", c.http_threads, "HTTP handler threads")
        ->envname("PBGID_HTTP_THREADS")
        ->check(CLI::Range(4, 1024))
        ->capture_default_str();
    app.add_option("--http-transport", c.http_transport,
                   "asio: one event loop holds every connection, handler threads run requests; "
                   "httplib: cpp-httplib's thread per connection (the old transport)")
        ->envname("PBGID_HTTP_TRANSPORT")
        ->check(CLI::IsMember({"asio", "httplib"}))
        ->capture_default_str();
    app.add_option("--head-timeout", c.head_timeout_s,
                   "seconds a request head may take from its first byte; slower ones get 408 "
                   "(asio transport; the body gets as long again plus its size at 16 KiB/s)")
        ->envname("PBGID_HEAD_TIMEOUT")
        ->check(CLI::Range(1, 3600))
        ->capture_default_str();
    app.add_option("--keep-alive", c.keep_alive_s,
                   "seconds an idle connection is kept between two requests (asio transport)")
        ->envname("PBGID_KEEP_ALIVE")
        ->check(CLI::Range(1, 3600))
        ->capture_default_str();
    app.add_option("--max-connections", c.max_connections,
                   "connections open at once; more are answered 503 and closed (asio transport)")
        ->envname("PBGID_MAX_CONNECTIONS")
        ->check(CLI::Range(16, 1000000))
        ->capture_default_str();
    app.add_option("--max-connections-per-client", c.max_connections_per_client,
                   "connections one client address may hold open; more are answered 429 and "
                   "closed (asio transport)")
        ->envname("PBGID_MAX_CONNECTIONS_PER_CLIENT")
        ->check(CLI::Range(1, 1000000))
        ->capture_default_str();
    app.add_option("--cache-bytes", cache_bytes, "in-memory point-cloud cache (K/M/G suffixes)")
        ->envname("PBGID_CACHE_BYTES")
        ->capture_default_str();
    app.add_option("--cache-disk-bytes", cache_disk_bytes, "point-cloud files kept on disk")
        ->envname("PBGID_CACHE_DISK_BYTES")
        ->capture_default_str();
    app.add_option("--prepared-bytes", prepared_bytes,
                   "loaded scenes with their BVH kept in memory (estimated from triangle count)")
        ->envname("PBGID_PREPARED_BYTES")
        ->capture_default_str();
    app.add_option("--scene-store-bytes", scene_store_bytes,
                   "stored scene files; an upload evicts unused least-recently-used scenes, "
                   "else gets 507 (0 = unbounded)")
        ->envname("PBGID_SCENE_STORE_BYTES")
        ->capture_default_str();
    app.add_option(
           "--job-retention", job_retention,
           "finished jobs kept, as a count (1000) or an age (90s, 30m, 12h, 7d); older ones "
           "are deleted with their outputs (0 = keep all)")
        ->envname("PBGID_JOB_RETENTION")
        ->capture_default_str();
    app.add_option("--max-upload-bytes", max_upload, "largest scene upload")
        ->envname("PBGID_MAX_UPLOAD_BYTES")
        ->capture_default_str();
    app.add_option("--min-free-disk", min_free,
                   "free space the data folder keeps; below it uploads and jobs get 503")
        ->envname("PBGID_MIN_FREE_DISK")
        ->capture_default_str();
    app.add_option("--max-queue", c.max_queue, "queued jobs before submissions get 429")
        ->envname("PBGID_MAX_QUEUE")
        ->check(CLI::Range(1, 1000000))
        ->capture_default_str();
    app.add_option("--max-attempts", c.max_attempts,
                   "runs a job gets when the daemon dies under it before it ends failed")
        ->envname("PBGID_MAX_ATTEMPTS")
        ->check(CLI::Range(1, 100))
        ->capture_default_str();
    app.add_option("--max-dimension", c.max_dimension, "largest image width or height")
        ->envname("PBGID_MAX_DIMENSION")
        ->check(CLI::Range(1, 65536))
        ->capture_default_str();
    app.add_option("--max-samples", c.max_samples, "largest width x height x spp")
        ->envname("PBGID_MAX_SAMPLES")
        ->check(CLI::Range(int64_t(1), int64_t(1) << 40))
        ->capture_default_str();
    app.add_option("--max-job-work", max_job_work,
                   "largest estimated work of one job, bake plus gather (about one ray or one "
                   "microbuffer texel per unit; K/M/G/T = 1e3..1e12); over it a job gets 422 "
                   "naming the setting to lower (0 = any)")
        ->envname("PBGID_MAX_JOB_WORK")
        ->capture_default_str();
    app.add_option("--max-job-memory", max_job_memory,
                   "largest estimated memory of one job (scene, point cloud, image); over it a "
                   "job gets 422 naming the setting to lower (0 = any)")
        ->envname("PBGID_MAX_JOB_MEMORY")
        ->capture_default_str();
    app.add_option("--max-job-seconds", c.max_job_seconds,
                   "wall-clock limit of one run; a job over it fails job_timeout (0 = none)")
        ->envname("PBGID_MAX_JOB_SECONDS")
        ->check(CLI::Range(0, 31 * 86400))
        ->capture_default_str();
    app.add_option("--max-event-streams", c.max_event_streams,
                   "event streams open at once; more get 429 (0: 4096 with the asio transport, "
                   "64 with httplib, where each holds a thread)")
        ->envname("PBGID_MAX_EVENT_STREAMS")
        ->check(CLI::Range(0, 100000))
        ->capture_default_str();
    app.add_option("--max-streams-per-client", c.max_streams_per_client,
                   "event streams one client address may hold open; more get 429")
        ->envname("PBGID_MAX_STREAMS_PER_CLIENT")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    app.add_option("--sync-timeout", c.sync_timeout_s,
                   "seconds POST /v1/render waits before answering 202 with the job")
        ->envname("PBGID_SYNC_TIMEOUT")
        ->check(CLI::Range(1, 86400))
        ->capture_default_str();
    app.add_option("--token-file", c.token_file,
                   "file holding the bearer token; required to listen on a non-loopback address")
        ->envname("PBGID_TOKEN_FILE");
    app.add_option("--allow-host", c.allow_hosts,
                   "Host header value accepted besides the listen address ('*' = any)")
        ->envname("PBGID_ALLOW_HOST");
    app.add_option("--log-format", c.log_format, "text or json")
        ->envname("PBGID_LOG_FORMAT")
        ->check(CLI::IsMember({"text", "json"}))
        ->capture_default_str();
    app.add_option("--log-level", c.log_level, "trace, debug, info, warn, error")
        ->envname("PBGID_LOG_LEVEL")
        ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
        ->capture_default_str();
    app.add_option("--port-file", c.port_file, "write the bound port to this file once listening");
    // Issue 17: a cluster of nodes (docs/cluster.md).
    app.add_option("--queue", c.queue,
                   "postgresql://... : jobs, scenes and cloud records in this PostgreSQL "
                   "database, shared with other nodes (default: SQLite in the data folder)")
        ->envname("PBGID_QUEUE");
    app.add_option("--shared-dir", c.shared_dir,
                   "scenes, baked clouds and outputs in this (shared) folder instead of the data "
                   "folder")
        ->envname("PBGID_SHARED_DIR");
    app.add_option("--lease-seconds", c.lease_seconds,
                   "with --queue: a run's lease, renewed every third of it; a node silent this "
                   "long loses its jobs to the others")
        ->envname("PBGID_LEASE_SECONDS")
        ->check(CLI::Range(1, 3600))
        ->capture_default_str();
    app.add_option("--node", c.node, "with --queue: this node's name in leases (default host-pid)")
        ->envname("PBGID_NODE");
    app.footer(
        "Limits (fixed): path 256 bytes, target 2048 bytes, 64 headers, job JSON 64 KiB and 64 "
        "levels deep, glTF JSON 128 levels deep, uploads below 16 KiB/s are cut after 10 s.");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        exit_code = app.exit(e);
        return false;
    }
    auto fail = [&](const std::string& msg) {
        std::cerr << "pbgid: " << msg << "\n";
        exit_code = 2;
        return false;
    };
    // Each size names its flag when it is refused (a negative one would wrap to 2^64-1).
    const std::pair<const char*, std::pair<std::string*, uint64_t*>> sizes[] = {
        {"--cache-bytes", {&cache_bytes, &c.cache_bytes}},
        {"--cache-disk-bytes", {&cache_disk_bytes, &c.cache_disk_bytes}},
        {"--max-upload-bytes", {&max_upload, &c.max_upload_bytes}},
        {"--min-free-disk", {&min_free, &c.min_free_disk}},
        {"--prepared-bytes", {&prepared_bytes, &c.prepared_bytes}},
        {"--scene-store-bytes", {&scene_store_bytes, &c.scene_store_bytes}},
        {"--max-job-memory", {&max_job_memory, &c.max_job_memory}}};
    for (const auto& [flag, io] : sizes) {
        try {
            *io.second = parse_bytes(*io.first);
        } catch (const std::exception& e) {
            return fail(std::string(flag) +
                        " takes a size in bytes with an optional K/M/G/T "
                        "suffix, not '" +
                        *io.first + "' (" + e.what() + ")");
        }
    }
    try {
        c.max_job_work = parse_count(max_job_work);
    } catch (const std::exception& e) {
        return fail(
            "--max-job-work takes a count with an optional K/M/G/T suffix (1e3..1e12), "
            "not '" +
            max_job_work + "' (" + e.what() + ")");
    }
    if (!parse_retention(job_retention, c.job_retention_count, c.job_retention_ms))
        return fail("--job-retention takes a count (1000) or an age (90s, 30m, 12h, 7d), not '" +
                    job_retention + "'");
    if (c.max_upload_bytes == 0 || c.max_upload_bytes > (4ull << 30) - 1)
        return fail("--max-upload-bytes must be in 1..4G (GLB sizes are 32-bit)");
    if (!split_listen(c.listen, c.host, c.port))
        return fail("--listen takes host:port, e.g. 127.0.0.1:8642 or [::1]:8642");
    if (c.max_event_streams == 0) c.max_event_streams = c.http_transport == "asio" ? 4096 : 64;
    if (c.threads == 0) c.threads = int(std::max(1u, std::thread::hardware_concurrency()));
    if (!c.token_file.empty()) {
        std::ifstream f(c.token_file);
        if (!f) return fail("cannot read --token-file " + c.token_file);
        std::stringstream ss;
        ss << f.rdbuf();
        c.token = ss.str();
        while (!c.token.empty() && std::isspace(static_cast<unsigned char>(c.token.back())))
            c.token.pop_back();
        if (c.token.size() < 16) return fail("the token in --token-file must be 16+ characters");
        struct stat st {};
        if (::stat(c.token_file.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
            char mode[8];
            std::snprintf(mode, sizeof mode, "%03o", unsigned(st.st_mode & 0777));
            c.warnings.push_back("the token file " + c.token_file +
                                 " is readable by group or "
                                 "others (mode " +
                                 mode + "); chmod 600 it");
        }
        for (char ch : c.token)
            if (ch <= 0x20 || ch >= 0x7f) return fail("the token must be printable ASCII");
    }
    if (!is_loopback_host(c.host) && c.token.empty())
        return fail("listening on " + c.host + " (not loopback) requires --token-file");
    return true;
}

}  // namespace pbgi::server
