#include "pg_cluster.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>

#include "pg_database.h"

namespace pbgi::server {

std::string cluster_node_name(const Config& config) {
    if (!config.node.empty()) return config.node;
    char host[256] = {};
    if (::gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "node");
    return std::string(host) + "-" + std::to_string(::getpid());
}

ReadinessProbe::ReadinessProbe(PgDatabase* db, std::function<void(bool)> set_ready)
    : db_(db), set_ready_(std::move(set_ready)) {
    if (!db_) return;
    thread_ = std::thread([this] {
        std::unique_lock<std::mutex> lock(mutex_);
        bool was = true;
        while (!stopping_) {
            lock.unlock();
            const bool up = db_->ping();
            lock.lock();
            if (stopping_) break;
            set_ready_(up);
            if (up != was)
                spdlog::warn("database {}: {}", up ? "reachable again" : "unreachable",
                             up ? "ready" : "not ready");
            was = up;
            cv_.wait_for(lock, std::chrono::milliseconds(500));
        }
    });
}

void ReadinessProbe::stop() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stopping_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
}

ReadinessProbe::~ReadinessProbe() { stop(); }

}  // namespace pbgi::server
