#include "pg_listener.h"

#include <spdlog/spdlog.h>

#include <pqxx/pqxx>

namespace pbgi::server {
namespace {

struct Receiver : pqxx::notification_receiver {
    Receiver(pqxx::connection_base& c, const std::string& channel,
             std::function<void(const std::string&)> fn)
        : pqxx::notification_receiver(c, channel), fn_(std::move(fn)) {}
    void operator()(const std::string& payload, int) override { fn_(payload); }
    std::function<void(const std::string&)> fn_;
};

}  // namespace

PgListener::PgListener(std::string conninfo) : conninfo_(std::move(conninfo)) {
    thread_ = std::thread([this] { loop(); });
}

PgListener::~PgListener() {
    {
        MutexLock lock(mutex_);
        stopping_ = true;
    }
    work_cv_.notify_all();
    thread_.join();
}

void PgListener::loop() {
    auto backoff = std::chrono::milliseconds(250);
    for (;;) {
        {
            MutexLock lock(mutex_);
            if (stopping_) return;
        }
        try {
            pqxx::connection c(conninfo_);
            Receiver work(c, "pbgi_work", [this](const std::string&) {
                {
                    MutexLock lock(mutex_);
                    ++work_seq_;
                }
                work_cv_.notify_all();
            });
            Receiver jobs(c, "pbgi_jobs", [this](const std::string& p) { on_job(p); });
            backoff = std::chrono::milliseconds(250);
            {
                // Whatever was sent while we were away is lost: let the workers look once.
                MutexLock lock(mutex_);
                ++work_seq_;
            }
            work_cv_.notify_all();
            auto swept = std::chrono::steady_clock::now();
            for (;;) {
                {
                    MutexLock lock(mutex_);
                    if (stopping_) return;
                    // Drop the entries of jobs nobody reported on lately (bounded memory).
                    const auto now = std::chrono::steady_clock::now();
                    if (now - swept > std::chrono::seconds(1)) {
                        swept = now;
                        for (auto it = jobs_.begin(); it != jobs_.end();)
                            it = now - it->second.at > std::chrono::milliseconds(kStaleMs)
                                     ? jobs_.erase(it)
                                     : std::next(it);
                    }
                }
                // Short waits: bounds how long the destructor waits.
                c.await_notification(0, 200000);
            }
        } catch (const std::exception& e) {
            spdlog::debug("listen connection: {}", e.what());
        }
        MutexLock lock(mutex_);
        const auto until = std::chrono::steady_clock::now() + backoff;
        while (!stopping_ && work_cv_.wait_until(lock.native(), until) != std::cv_status::timeout) {
        }
        backoff = std::min<std::chrono::milliseconds>(backoff * 2, std::chrono::seconds(5));
    }
}

void PgListener::on_job(const std::string& payload) {
    // {id, attempt, state, [phase, progress, cache, node]}: progress while it runs, the state
    // alone when the run ended (the view then reads the row).
    Json j = Json::parse(payload, nullptr, false);
    if (!j.is_object() || !j.contains("id") || !j["id"].is_string()) return;
    ++received_;
    const std::string id = j["id"];
    MutexLock lock(mutex_);
    if (j.value("state", "") != "running") {
        jobs_.erase(id);
        return;
    }
    Entry& e = jobs_[id];
    e.attempt = j.value("attempt", 0);
    e.live = {{"phase", j.value("phase", Json())},
              {"progress", j.value("progress", 0.0)},
              {"cache", j.value("cache", Json())},
              {"node", j.value("node", "")}};
    e.at = std::chrono::steady_clock::now();
}

bool PgListener::wait_for_work(int timeout_ms) {
    MutexLock lock(mutex_);
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    // A NOTIFY since the last look counts too (it may have come while the worker claimed).
    while (!stopping_ && work_seq_ == seen_seq_ &&
           work_cv_.wait_until(lock.native(), until) != std::cv_status::timeout) {
    }
    const bool woke = work_seq_ != seen_seq_;
    seen_seq_ = work_seq_;
    return woke;
}

std::optional<Json> PgListener::live(const std::string& id, int attempt) {
    MutexLock lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end() || it->second.attempt != attempt) return std::nullopt;
    if (std::chrono::steady_clock::now() - it->second.at > std::chrono::milliseconds(kStaleMs))
        return std::nullopt;
    return it->second.live;
}

}  // namespace pbgi::server
