// pbgid: the pbgi render daemon. POST a scene, get an image back; every further shot of that scene
// reuses its baked point cloud. See api/openapi.yaml.
#include <fcntl.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "http_api.h"
#include "log_context.h"
#include "metrics.h"
#include "pg_cluster.h"
#include "pg_database.h"
#include "scene_store.h"
#include "scheduler.h"

namespace {

namespace fs = std::filesystem;
using namespace pbgi::server;

// Temporary files of writes a crash interrupted are never read; remove them.
void remove_temporaries(const std::string& dir) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.path().filename().string().find(".tmp.") != std::string::npos)
            fs::remove(e.path(), ec);
}

}  // namespace

int main(int argc, char** argv) {
    Config config;
    int exit_code = 0;
    if (!parse_config(argc, argv, config, exit_code)) return exit_code;
    setup_logging(config.log_format, config.log_level);
    for (const std::string& w : config.warnings) spdlog::warn("{}", w);
    // The data folder holds the scenes, the images and the database of other people's jobs:
    // everything we create is ours alone (folders 0700, files 0600), whatever umask we got.
    ::umask(077);

    // Signals are taken by one thread with sigwait; every other thread inherits the block.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    ::signal(SIGPIPE, SIG_IGN);

    try {
        fs::create_directories(config.data_dir);
        for (const char* sub : {"/scenes", "/outputs", "/cache"})
            fs::create_directories(config.store_dir() + sub);
        // A shared folder's temporaries may be other nodes' writes in progress: left alone.
        if (config.shared_dir.empty())
            for (const char* sub : {"/scenes", "/outputs", "/cache"})
                remove_temporaries(config.data_dir + sub);
    } catch (const std::exception& e) {
        spdlog::critical("cannot prepare data folder {}: {}", config.data_dir, e.what());
        return 1;
    }
    // One daemon per data folder: a second would run the same jobs twice.
    const std::string lock_path = config.data_dir + "/pbgid.lock";
    int lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
    if (lock_fd < 0 || ::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
        spdlog::critical("data folder {} is in use by another pbgid", config.data_dir);
        return 1;
    }

    try {
        // --queue: the cluster's PostgreSQL (issue 17); else SQLite in the data folder.
        std::unique_ptr<Database> db_owner;
        PgDatabase* pg = nullptr;
        if (!config.queue.empty()) {
            auto p = std::make_unique<PgDatabase>(config.queue, cluster_node_name(config));
            pg = p.get();
            db_owner = std::move(p);
            spdlog::info("cluster node {}: jobs in PostgreSQL, lease {} s", pg->node(),
                         config.lease_seconds);
        } else {
            const std::string db_path = config.data_dir + "/pbgid.sqlite";
            db_owner = std::make_unique<SqliteDatabase>(db_path);
            // A database created by an older pbgid under a laxer umask is tightened too.
            for (const char* suffix : {"", "-wal", "-shm"}) {
                std::error_code ec;
                if (fs::exists(db_path + suffix, ec))
                    fs::permissions(db_path + suffix,
                                    fs::perms::owner_read | fs::perms::owner_write, ec);
            }
        }
        Database& db = *db_owner;
        Metrics metrics;
        CloudCache cache(config.store_dir() + "/cache", config.cache_bytes,
                         config.cache_disk_bytes);
        // One bake per cloud among the processes sharing the folder: an advisory lock in the
        // cluster's database, else a lock file beside the cloud file.
        if (pg)
            cache.set_bake_lock(pg->bake_lock());
        else if (!config.shared_dir.empty())
            cache.set_bake_lock(std::make_shared<FileBakeLock>(config.store_dir() + "/cache"));
        pbgi::LoadLimits limits;
        limits.max_file_bytes = config.max_upload_bytes;
        SceneStore scenes(config.store_dir() + "/scenes", db, limits,
                          size_t(config.prepared_scenes));
        scenes.set_budgets(config.prepared_bytes, config.scene_store_bytes);
        Scheduler scheduler(config, db, scenes, cache, metrics);
        if (pg) scheduler.set_shared_queue(pg, int64_t(config.lease_seconds) * 1000);
        HttpApi api(config, db, scenes, cache, scheduler, metrics);

        const int port = api.bind();
        if (port < 0) {
            spdlog::critical("cannot listen on {}", config.listen);
            return 1;
        }
        if (!config.port_file.empty()) {
            const std::string tmp = config.port_file + ".tmp";
            std::ofstream(tmp) << port << "\n";
            fs::rename(tmp, config.port_file);
        }
        scheduler.start();
        api.set_ready(!pg || pg->healthy());
        // In a cluster, ready follows the database: not ready while it is unreachable.
        ReadinessProbe probe(pg, [&](bool ready) { api.set_ready(ready); });
        spdlog::info("pbgid {} listening on {}:{} (data {}, {} workers x {} threads{})",
                     PBGI_VERSION, config.host, port, config.data_dir, config.workers,
                     config.threads, config.token.empty() ? "" : ", token required");

        std::thread signal_thread([&] {
            int sig = 0;
            sigwait(&signals, &sig);
            spdlog::info("signal {}: stopping", sig);
            probe.stop();
            api.set_ready(false);
            // Workers first: an interrupted render goes back to queued, and requests waiting on
            // a job (POST /v1/render, event streams) end, so the HTTP pool can drain.
            scheduler.stop();
            api.stop();
        });
        signal_thread.detach();

        const bool ok = api.serve();
        probe.stop();
        api.set_ready(false);
        scheduler.stop();
        spdlog::info("pbgid stopped");
        return ok ? 0 : 1;
    } catch (const std::exception& e) {
        spdlog::critical("pbgid: {}", e.what());
        return 1;
    }
}
