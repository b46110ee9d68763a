// The scheduler's cluster mode (issue 17): workers claim jobs from the shared PostgreSQL queue
// under leases instead of from this process's queue; the same run() renders them, and its
// start and end writes go through the database's fence (PgDatabase::start_job/finish_job).
#include <spdlog/spdlog.h>

#include <chrono>
#include <thread>

#include "api_error.h"
#include "pg_database.h"
#include "scheduler.h"
#include "util/timer.h"

namespace pbgi::server {

void Scheduler::set_shared_queue(PgDatabase* db, int64_t lease_ms) {
    shared_ = db;
    lease_ms_ = lease_ms;
}

void Scheduler::start_cluster() {
    // Nothing to recover here: a job this node ran when it died is another node's once its
    // lease runs out (the reaper in cluster_lease_loop, on every node).
    MutexLock stop_lock(stop_mutex_);
    MutexLock lock(mutex_);
    prune_jobs();
    stopping_ = false;
    for (int i = 0; i < std::max(1, config_.workers); ++i)
        workers_.emplace_back([this, i] { cluster_worker_loop(i); });
    lease_thread_ = std::thread([this] { cluster_lease_loop(); });
    if (config_.max_job_seconds > 0) watchdog_ = std::thread([this] { watchdog_loop(); });
}

void Scheduler::cluster_worker_loop(int index) {
    for (;;) {
        {
            MutexLock lock(mutex_);
            if (stopping_) return;
            if (std::chrono::steady_clock::now() < retry_at_) {
                work_cv_.wait_until(lock.native(), retry_at_);
                continue;
            }
        }
        std::optional<JobRow> claimed;
        Timer claim_time;
        try {
            claimed = shared_->claim(lease_ms_);
        } catch (const std::exception& e) {
            spdlog::debug("worker {}: cannot claim: {}", index, e.what());
            MutexLock lock(mutex_);
            storage_failed_locked();
            continue;
        }
        if (!claimed) {
            // Idle: a NOTIFY (a new or requeued job) wakes us at once; the timeout bounds how
            // long stop() waits and catches a notification lost in a reconnect.
            shared_->wait_for_work(500);
            continue;
        }
        spdlog::debug("worker {}: claimed job {} (attempt {}) in {:.1f} ms", index, claimed->id,
                      claimed->attempt, claim_time.ms());
        const int attempt = claimed->attempt;
        auto a = std::make_shared<Active>();
        a->row = *claimed;
        a->row.attempt -= 1;  // run() counts the attempt; the claim already wrote it
        a->running = true;
        if (config_.max_job_seconds > 0)
            a->deadline_ms = now_ms() + int64_t(config_.max_job_seconds) * 1000;
        {
            MutexLock lock(mutex_);
            active_[a->row.id] = a;
        }
        Outcome outcome = Outcome::StartNotRecorded;
        try {
            outcome = run(a);
        } catch (const std::exception& e) {
            spdlog::error("worker {}: job {}: {}", index, a->row.id, e.what());
        }
        // The end could not be written (the database is down): retry while the lease thread
        // keeps renewing (end_pending), until it is written or refused, or we stop (then the
        // lease runs out and another node reruns the job). Without the renewals a retry after
        // the lease ran out was refused and the finished job ran again (cluster.pg_restart).
        if (outcome == Outcome::EndNotRecorded) {
            MutexLock lock(mutex_);
            a->end_pending = true;
        }
        for (auto backoff = std::chrono::milliseconds(250); outcome == Outcome::EndNotRecorded;
             backoff = std::min<std::chrono::milliseconds>(backoff * 2, std::chrono::seconds(5))) {
            {
                MutexLock lock(mutex_);
                const auto until = std::chrono::steady_clock::now() + backoff;
                while (!stopping_ &&
                       work_cv_.wait_until(lock.native(), until) != std::cv_status::timeout) {
                }
                if (stopping_) break;
            }
            JobRow row;
            {
                MutexLock lock(mutex_);
                row = a->row;
            }
            try {
                shared_->finish_job(row, attempt);
                outcome = Outcome::Recorded;
                spdlog::info("job {} recorded as {} after the database came back", row.id,
                             state_name(row.state));
            } catch (const std::exception&) {
            }
        }
        {
            MutexLock lock(mutex_);
            active_.erase(a->row.id);
            if (outcome == Outcome::Recorded)
                storage_ok_locked();
            else
                storage_failed_locked();
        }
        done_cv_.notify_all();
    }
}

std::vector<std::string> Scheduler::progress_payloads_locked(int64_t now) {
    std::vector<std::string> out;
    for (auto& [id, a] : active_) {
        if (!a->running || is_finished(a->row.state)) continue;
        // The fields /events sends, as this node's own view computes them.
        const Json v = view_locked(a->row, a.get());
        const std::string p = dump_json(Json{{"id", id},
                                             {"attempt", a->row.attempt},
                                             {"state", "running"},
                                             {"phase", v["phase"]},
                                             {"progress", v["progress"]},
                                             {"cache", v["cache"]},
                                             {"node", shared_->node()}});
        // Unchanged progress is sent again each second, so the others' entries stay fresh
        // (PgListener::kStaleMs) through a long phase.
        if (p == a->published && now - a->published_ms < 1000) continue;
        a->published = p;
        a->published_ms = now;
        out.push_back(p);
    }
    return out;
}

void Scheduler::overlay_remote_progress(JobRow& row) {
    if (!shared_ || row.state != JobState::Running) return;
    auto live = shared_->remote_live(row.id, row.attempt);
    if (!live) return;
    row.result["live"] = {{"phase", (*live)["phase"].is_string() ? (*live)["phase"] : Json("")},
                          {"progress", (*live)["progress"]},
                          {"node", (*live)["node"]}};
    if (!(*live)["cache"].is_null()) row.result["cache"] = (*live)["cache"];
}

void Scheduler::cluster_lease_loop() {
    // Ticks 4 times a second for the progress NOTIFYs; renews the leases every third of one.
    const auto tick = std::chrono::milliseconds(std::min<int64_t>(250, lease_ms_ / 3));
    const auto period = std::chrono::milliseconds(std::max<int64_t>(100, lease_ms_ / 3));
    auto renew_at = std::chrono::steady_clock::now() + period;
    MutexLock lock(mutex_);
    while (!stopping_) {
        const auto until = std::chrono::steady_clock::now() + tick;
        while (!stopping_ &&
               watchdog_cv_.wait_until(lock.native(), until) != std::cv_status::timeout) {
        }
        if (stopping_) break;
        std::vector<std::string> payloads = progress_payloads_locked(now_ms());
        if (!payloads.empty()) {
            lock.unlock();
            try {
                shared_->publish_progress(payloads);
            } catch (const std::exception& e) {
                spdlog::debug("cannot send progress: {}", e.what());
            }
            lock.lock();
            if (stopping_) break;
        }
        if (std::chrono::steady_clock::now() < renew_at) continue;
        renew_at = std::chrono::steady_clock::now() + period;
        struct Lease {
            std::shared_ptr<Active> active;
            std::string id;
            int attempt;
            Json live;
        };
        std::vector<Lease> leases;
        for (auto& [id, a] : active_) {
            if (!a->end_pending && (!a->running || is_finished(a->row.state))) continue;
            Json live = Json::object();
            for (const auto& [k, v] : a->live.items()) live[k] = v;
            live["phases"] = a->progress.phases();
            // The job's overall progress, as its view here shows it (not the phase's fraction).
            const Json v = view_locked(a->row, a.get());
            live["live"] = {{"phase", a->progress.current_phase()},
                            {"progress", v["progress"]},
                            {"node", shared_->node()}};
            leases.push_back({a, id, a->row.attempt, std::move(live)});
        }
        lock.unlock();
        for (Lease& l : leases) {
            LeaseState state;
            try {
                state = shared_->renew(l.id, l.attempt, lease_ms_, l.live);
            } catch (const std::exception&) {
                continue;  // the database is down: keep rendering, renew when it is back
            }
            if (state == LeaseState::Held) continue;
            MutexLock relock(mutex_);
            if (state == LeaseState::Lost) {
                // Another node has the job now (we were paused or cut off past the lease): stop;
                // the fence refuses whatever this run would still write.
                spdlog::warn("job {}: lease of attempt {} lost; stopping this run", l.id,
                             l.attempt);
                l.active->shutdown = true;
            }
            l.active->progress.cancel();
        }
        try {
            shared_->reap_expired(config_.max_attempts);
        } catch (const std::exception& e) {
            spdlog::debug("cannot requeue expired leases: {}", e.what());
        }
        lock.lock();
    }
}

Json Scheduler::cluster_cancel(const std::string& id) {
    auto conflict_or_view = [&](const JobRow& row) {
        if (row.state == JobState::Completed || row.state == JobState::Failed)
            throw ApiError(409, "conflict", "job " + id + " already " + state_name(row.state),
                           "state");
        return view_of(row);
    };
    auto row = db_.get_job(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    if (is_finished(row->state)) return conflict_or_view(*row);
    shared_->request_cancel(id);
    // The node running it sees the request at its next renewal (a third of the lease).
    for (int i = 0; i < 30; ++i) {
        row = db_.get_job(id);
        if (!row || is_finished(row->state)) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    return conflict_or_view(*row);
}

Json Scheduler::cluster_set_priority(const std::string& id, int priority) {
    if (!shared_->set_priority_if_queued(id, priority)) {
        refuse_priority_change(id);
    }
    auto row = db_.get_job(id);
    if (!row) throw ApiError(404, "not_found", "job " + id + " not found", "id");
    return view_of(*row);
}

bool Scheduler::cluster_wait_terminal(const std::string& id, int timeout_ms) {
    // The job may run on any node: poll the database (10 times a second).
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
        if (stopping()) return true;
        try {
            auto row = db_.get_job(id);
            if (!row || is_finished(row->state)) return true;
        } catch (const std::exception&) {
        }
        if (std::chrono::steady_clock::now() >= until) return false;
        MutexLock lock(mutex_);
        done_cv_.wait_for(lock.native(), std::chrono::milliseconds(100));
    }
}

}  // namespace pbgi::server
