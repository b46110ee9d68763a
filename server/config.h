#pragma once
/// pbgid's options: one plain struct with defaults, filled from flags and PBGID_* variables.
#include <cstdint>
#include <string>
#include <vector>

namespace pbgi::server {

struct Config {
    std::string listen = "127.0.0.1:8642";  ///< host:port; port 0 picks a free one
    std::string host = "127.0.0.1";         ///< parsed from listen
    int port = 8642;                        ///< parsed from listen
    std::string data_dir = "pbgid-data";
    int workers = 1;  ///< renders at once
    int threads = 0;  ///< threads per render; 0 = all cores
    int http_threads = 16;
    std::string http_transport = "asio";  ///< asio (event loop) | httplib (a thread per connection)
    int head_timeout_s = 10;              ///< a request head must arrive within this
    int keep_alive_s = 5;                 ///< an idle connection between requests is closed
    int max_connections = 10000;          ///< open at once (asio transport)
    int max_connections_per_client = 256;    ///< of those, from one client address
    uint64_t cache_bytes = 2ull << 30;       ///< in-memory point-cloud cache
    uint64_t cache_disk_bytes = 8ull << 30;  ///< point-cloud files in the data folder
    uint64_t max_upload_bytes = 256ull << 20;
    uint64_t min_free_disk = 64ull << 20;   ///< below this, uploads and jobs get 503 (disk full)
    uint64_t max_json_bytes = 64ull << 10;  ///< job and patch bodies
    int max_json_depth = 64;                ///< job bodies
    int max_gltf_json_depth = 128;          ///< glTF JSON
    int max_queue = 1000;                   ///< queued (not running) jobs
    int max_attempts = 3;                   ///< runs a job gets before it ends failed
    int max_dimension = 8192;
    int64_t max_samples = 16ll << 20;  ///< width x height x spp
    double max_job_work = 1e10;        ///< estimated work units of one job (job_budget.h); 0 = any
    uint64_t max_job_memory = 8ull << 30;  ///< estimated peak bytes of one job; 0 = any
    int max_job_seconds = 14400;           ///< wall-clock limit of one run; 0 = none
    int max_event_streams = 0;  ///< /events streams open at once; 0: 4096 (asio), 64 (httplib)
    int max_streams_per_client = 16;  ///< of those, from one client address
    int max_path_bytes = 256;
    int max_target_bytes = 2048;  ///< path plus query string
    int max_headers = 64;
    int sync_timeout_s = 600;              ///< POST /v1/render waits this long, then answers 202
    int prepared_scenes = 4;               ///< PreparedScenes (BVH) kept in memory, at most
    uint64_t prepared_bytes = 2ull << 30;  ///< and under this estimate of their bytes
    uint64_t scene_store_bytes = 16ull << 30;  ///< stored scene files; 0 = unbounded
    int64_t job_retention_count = 10000;       ///< finished jobs kept; 0 = any number
    int64_t job_retention_ms = 0;              ///< finished jobs kept this long; 0 = forever
    double min_upload_rate = 16384;  ///< bytes/s below which an upload is cut off (after 10 s)
    std::string token_file;
    std::string token;                     ///< read from token_file
    std::vector<std::string> allow_hosts;  ///< Host values accepted besides the listen address
    std::string log_format = "text";       ///< text | json
    std::string log_level = "info";
    std::string port_file;   ///< where to write the bound port (for tests and supervisors)
    std::string queue;       ///< postgresql://... : the cluster's database (pg_database.h)
    std::string shared_dir;  ///< scenes, clouds and outputs live here when set
    int lease_seconds = 10;  ///< with queue: a run's lease
    std::string node;        ///< with queue: this node's name; default host-pid
    /// Where scenes, cloud files and outputs live: the shared folder, else the data folder.
    const std::string& store_dir() const { return shared_dir.empty() ? data_dir : shared_dir; }
    std::vector<std::string> warnings;  ///< found while parsing, logged once logging is set up
};

/// Parses argv and the environment. Returns false and sets `exit_code` when the process should
/// exit (help, bad flags).
bool parse_config(int argc, char** argv, Config& config, int& exit_code);

/// True for "localhost" and the IP literals of loopback (is_loopback_address): a name that
/// merely starts with 127. can resolve anywhere.
bool is_loopback_host(const std::string& host);

}  // namespace pbgi::server
