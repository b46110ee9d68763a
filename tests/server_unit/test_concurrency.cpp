// Concurrency tests of pbgid's job queue and point-cloud cache, run as plain tests and under
// ThreadSanitizer (.ci/run, tsan preset). They hammer the real Scheduler (with its SQLite
// database and scene store) and the real CloudCache from many threads and check the invariants
// the API promises: ids are unique, every accepted job ends, a cancel or priority change never
// loses or duplicates a job, a cloud is baked once however many jobs ask for it, and eviction
// under a tiny budget keeps the byte count within it.
#include <spdlog/spdlog.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "api_error.h"
#include "cloud_cache.h"
#include "config.h"
#include "database.h"
#include "http_pool.h"
#include "job_request.h"
#include "metrics.h"
#include "render/prepared_scene.h"
#include "scene_store.h"
#include "scheduler.h"
#include "support/scenes.h"
#include "util/parallel.h"

namespace fs = std::filesystem;
using namespace pbgi;
using namespace pbgi::server;

namespace {

// The scheduler logs every job at info; the tests print only their own figures.
const bool quiet_logs = [] {
    spdlog::set_level(spdlog::level::warn);
    return true;
}();

/// How much work each test does: PBGI_STRESS (default 1) multiplies the counts.
int scale() {
    const char* s = std::getenv("PBGI_STRESS");
    return s ? std::max(1, std::atoi(s)) : 1;
}

/// Catch2 v2's assertions are not thread-safe: threads record what went wrong here and the
/// test thread checks it after joining them.
class Failures {
  public:
    void add(const std::string& what) {
        std::lock_guard<std::mutex> lock(mutex_);
        list_.push_back(what);
    }
    std::string text() {
        std::lock_guard<std::mutex> lock(mutex_);
        std::string out;
        for (const std::string& s : list_) out += s + "\n";
        return out;
    }
    bool empty() {
        std::lock_guard<std::mutex> lock(mutex_);
        return list_.empty();
    }

  private:
    std::mutex mutex_;
    std::vector<std::string> list_;
};

/// A fresh temporary folder, removed at the end of the test.
struct TempDir {
    fs::path path;
    TempDir() {
        std::random_device rd;
        path = fs::temp_directory_path() / ("pbgid-unit-" + std::to_string(rd()));
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

/// Releases every waiting thread at once, so they really start together.
class StartLine {
  public:
    explicit StartLine(int n) : waiting_(n) {}
    void arrive_and_wait() {
        waiting_.fetch_sub(1);
        while (waiting_.load() > 0) std::this_thread::yield();
    }

  private:
    std::atomic<int> waiting_;
};

std::string read_text(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream o;
    o << f.rdbuf();
    return o.str();
}

/// The daemon's parts over a temporary data folder, as main() wires them.
struct Daemon {
    TempDir dir;
    Config config;
    std::unique_ptr<Database> db;
    Metrics metrics;
    std::unique_ptr<CloudCache> cache;
    std::unique_ptr<SceneStore> scenes;
    std::unique_ptr<Scheduler> scheduler;
    std::string scene_id;
    int cameras = 0;

    explicit Daemon(int workers) {
        config.data_dir = dir.path.string();
        config.workers = workers;
        config.threads = 1;
        config.max_queue = 100000;
        for (const char* sub : {"/scenes", "/outputs", "/cache"})
            fs::create_directories(config.data_dir + sub);
        db = std::make_unique<SqliteDatabase>(config.data_dir + "/pbgid.sqlite");
        cache = std::make_unique<CloudCache>(config.data_dir + "/cache", 1ull << 30, 1ull << 30);
        scenes = std::make_unique<SceneStore>(config.data_dir + "/scenes", *db, LoadLimits{}, 4);
        scheduler = std::make_unique<Scheduler>(config, *db, *scenes, *cache, metrics);
        bool created = false;
        SceneRow row =
            scenes->store(read_text(PBGI_SOURCE_DIR "/examples/cornell.gltf"), "gltf", &created);
        scene_id = row.id;
        cameras = row.info.value("cameras", 0);
    }

    /// A tiny direct-light job (no point cloud), so hundreds run in seconds even under TSan.
    Json tiny_request(int priority) const {
        Json body = {{"scene", scene_id},
                     {"width", 4},
                     {"height", 4},
                     {"priority", priority},
                     {"outputs", Json::array({"png"})},
                     {"settings", {{"bounces", 0}, {"direct_samples", 1}}}};
        return normalize_job_request(body, cameras, RequestLimits{});
    }
};

}  // namespace

TEST_CASE("scheduler: many submitters, cancels and priority changes while workers run",
          "[concurrency]") {
    Daemon d(3);
    d.scheduler->start();
    // One job first, alone: core is not instrumented in the CI TSan build, so the guard of its
    // lazily built tables (settings, samplers) is invisible and their first use would look racy.
    {
        bool replayed = false;
        const std::string first =
            d.scheduler->submit(d.scene_id, d.tiny_request(50), "", &replayed).id;
        REQUIRE(d.scheduler->wait_terminal(first, 60000));
        REQUIRE(d.db->get_job(first)->state == "completed");
    }
    const int submitters = 6, per = 20 * scale();
    const int total = submitters * per;
    std::mutex ids_mutex;
    std::vector<std::string> ids;
    std::atomic<bool> done_submitting{false};
    std::atomic<int> cancels_ok{0}, cancels_refused{0}, priority_ok{0}, priority_refused{0};
    std::set<std::string> canceled, asked;
    Failures failures;
    StartLine start(submitters + 2);

    std::vector<std::thread> threads;
    for (int t = 0; t < submitters; ++t) {
        threads.emplace_back([&, t] {
            start.arrive_and_wait();
            std::mt19937 rng{unsigned(t)};
            for (int i = 0; i < per; ++i) {
                bool replayed = false;
                JobRow row = d.scheduler->submit(d.scene_id, d.tiny_request(int(rng() % 101)), "",
                                                 &replayed);
                if (replayed) failures.add("a submission without a key was replayed");
                std::lock_guard<std::mutex> lock(ids_mutex);
                ids.push_back(row.id);
            }
        });
    }
    // One thread cancels random jobs, one changes priorities, while the workers run.
    auto pick = [&](std::mt19937& rng) {
        std::lock_guard<std::mutex> lock(ids_mutex);
        return ids.empty() ? std::string() : ids[rng() % ids.size()];
    };
    threads.emplace_back([&] {
        start.arrive_and_wait();
        std::mt19937 rng(100);
        while (!done_submitting.load()) {
            const std::string id = pick(rng);
            if (id.empty()) continue;
            {
                std::lock_guard<std::mutex> lock(ids_mutex);
                asked.insert(id);
            }
            try {
                Json v = d.scheduler->cancel(id);
                if (v["state"] == "canceled") {
                    ++cancels_ok;
                    std::lock_guard<std::mutex> lock(ids_mutex);
                    canceled.insert(id);
                }
            } catch (const ApiError& e) {
                if (e.status != 409) failures.add("cancel: " + std::to_string(e.status));
                ++cancels_refused;  // already completed
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
    });
    threads.emplace_back([&] {
        start.arrive_and_wait();
        std::mt19937 rng(200);
        while (!done_submitting.load()) {
            const std::string id = pick(rng);
            if (id.empty()) continue;
            try {
                Json v = d.scheduler->set_priority(id, int(rng() % 101));
                if (v["state"] != "queued") failures.add("priority changed on a " + v.dump());
                ++priority_ok;
            } catch (const ApiError& e) {
                if (e.status != 409) failures.add("priority: " + std::to_string(e.status));
                ++priority_refused;  // no longer queued
            }
            (void)d.scheduler->queue_length();
            (void)d.scheduler->view(id);
        }
    });
    for (int t = 0; t < submitters; ++t) threads[size_t(t)].join();
    // Let the cancel and priority threads race the workers a little longer.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    done_submitting.store(true);
    for (size_t t = size_t(submitters); t < threads.size(); ++t) threads[t].join();

    INFO(failures.text());
    REQUIRE(failures.empty());
    // Every job finishes.
    for (const std::string& id : ids) REQUIRE(d.scheduler->wait_terminal(id, 120000));
    d.scheduler->stop();

    const std::set<std::string> unique(ids.begin(), ids.end());
    REQUIRE(int(ids.size()) == total);
    REQUIRE(int(unique.size()) == total);  // no duplicate ids
    int completed = 0, was_canceled = 0;
    for (const std::string& id : ids) {
        auto row = d.db->get_job(id);
        REQUIRE(row);
        INFO("job " << id << " " << row->state << " " << row->error.dump());
        REQUIRE((row->state == "completed" || row->state == "canceled"));
        completed += row->state == "completed";
        was_canceled += row->state == "canceled";
        if (row->state == "completed") {
            REQUIRE(row->attempt == 1);
            REQUIRE(fs::exists(d.config.data_dir + "/outputs/" + id + ".png"));
        }
        if (row->state == "canceled") REQUIRE(asked.count(id) == 1);  // only when asked
        if (canceled.count(id)) REQUIRE(row->state == "canceled");    // an answered cancel holds
    }
    REQUIRE(completed + was_canceled == total);
    REQUIRE(d.db->list_jobs("", 100000).size() == size_t(total) + 1);
    REQUIRE(d.scheduler->queue_length() == 0);
    REQUIRE(d.scheduler->running() == 0);
    std::cout << "scheduler: " << total << " jobs from " << submitters
              << " threads on 3 workers: " << completed << " completed, " << was_canceled
              << " canceled (" << cancels_refused << " cancels refused), " << priority_ok
              << " priority changes (" << priority_refused << " refused)\n";
}

TEST_CASE("scheduler: the queue order follows priority, then submission", "[concurrency]") {
    Daemon d(1);
    // Submitted before start: the single worker then takes them strictly in order.
    std::vector<std::pair<int, std::string>> jobs;
    for (int i = 0; i < 12; ++i) {
        bool replayed = false;
        const int p = (i * 37) % 5 * 20;
        jobs.emplace_back(p, d.scheduler->submit(d.scene_id, d.tiny_request(p), "", &replayed).id);
    }
    // Raise the last one to the top from another thread before the worker starts.
    std::thread([&] { d.scheduler->set_priority(jobs.back().second, 100); }).join();
    jobs.back().first = 100;
    d.scheduler->start();
    for (const auto& j : jobs) REQUIRE(d.scheduler->wait_terminal(j.second, 60000));
    d.scheduler->stop();
    for (const auto& j : jobs) REQUIRE(d.db->get_job(j.second)->state == "completed");
    // Run order = priority descending, then submission order.
    std::stable_sort(jobs.begin(), jobs.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    for (size_t i = 0; i + 1 < jobs.size(); ++i) {
        auto a = d.db->get_job(jobs[i].second), b = d.db->get_job(jobs[i + 1].second);
        REQUIRE(a->started_ms <= b->started_ms);
    }
}

namespace {

RenderSettings bake_settings(int64_t surfels, int seed_bounces = 1) {
    RenderSettings s;
    s.surfel_count = surfels;
    s.bounces = seed_bounces;
    return s;
}

}  // namespace

TEST_CASE("cloud cache: many concurrent getters bake each cloud exactly once", "[concurrency]") {
    TempDir dir;
    CloudCache cache(dir.path.string(), 1ull << 30, 1ull << 30);
    PreparedScene scene(test::furnace_box(0.5f, 1.0f));
    const int getters = 12, keys = 3 * scale();
    Failures failures;
    for (int k = 0; k < keys; ++k) {
        const RenderSettings s = bake_settings(400 + 100 * k);
        const CloudKeys key = CloudCache::keys(std::string(64, 'a'), std::string(64, 'a'), s);
        std::vector<CloudCache::Result> results(getters);
        StartLine start(getters);
        std::vector<std::thread> threads;
        for (int t = 0; t < getters; ++t)
            threads.emplace_back([&, t] {
                ThreadLimit one(1);
                start.arrive_and_wait();
                try {
                    results[size_t(t)] = cache.get_or_bake(key, "scene", scene, s, nullptr);
                } catch (const std::exception& e) {
                    failures.add(e.what());
                }
            });
        for (auto& t : threads) t.join();
        INFO(failures.text());
        REQUIRE(failures.empty());
        int baked = 0;
        for (const auto& r : results) {
            REQUIRE(r.cloud);
            REQUIRE(r.cloud.get() == results[0].cloud.get());  // one cloud, shared
            baked += r.source == CloudCache::Source::Baked;
        }
        REQUIRE(baked == 1);
    }
    const CacheStats st = cache.stats();
    REQUIRE(st.bakes == keys);
    REQUIRE(st.misses == keys);
    REQUIRE(st.hits == int64_t(keys) * (getters - 1));
    REQUIRE(st.entries == keys);
    REQUIRE(st.disk_entries == keys);
    REQUIRE(st.corrupt_files == 0);
}

TEST_CASE("cloud cache: a canceled baker hands the bake to a waiting getter", "[concurrency]") {
    TempDir dir;
    CloudCache cache(dir.path.string(), 1ull << 30, 1ull << 30);
    PreparedScene scene(test::furnace_box(0.5f, 1.0f));
    const RenderSettings s = bake_settings(3000, 2);
    const CloudKeys key = CloudCache::keys(std::string(64, 'b'), std::string(64, 'b'), s);
    Progress canceled_first;
    std::atomic<bool> first_threw{false}, waiter_got{false};
    StartLine start(2);
    std::thread baker([&] {
        ThreadLimit one(1);
        start.arrive_and_wait();
        try {
            cache.get_or_bake(key, "scene", scene, s, &canceled_first);
        } catch (const Canceled&) {
            first_threw = true;
        }
    });
    std::thread waiter([&] {
        ThreadLimit one(1);
        start.arrive_and_wait();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        canceled_first.cancel();
        auto r = cache.get_or_bake(key, "scene", scene, s, nullptr);
        waiter_got = bool(r.cloud);
    });
    baker.join();
    waiter.join();
    REQUIRE(waiter_got);
    const CacheStats st = cache.stats();
    // Either the first bake finished before the cancel landed, or it was canceled and the
    // waiter baked: never two finished bakes, never none.
    REQUIRE(st.bakes == 1);
    REQUIRE(st.entries == 1);
    if (first_threw) REQUIRE(st.misses == 1);
}

TEST_CASE("cloud cache: eviction under memory pressure with concurrent getters", "[concurrency]") {
    TempDir dir;
    PreparedScene scene(test::furnace_box(0.5f, 1.0f));
    // Find one cloud's size to set a budget of about two clouds.
    size_t one = 0;
    {
        TempDir probe;
        CloudCache c(probe.path.string(), 1ull << 30, 0);
        ThreadLimit t1(1);
        one = c.get_or_bake(
                   CloudCache::keys(std::string(64, 'p'), std::string(64, 'p'), bake_settings(400)),
                   "probe", scene, bake_settings(400), nullptr)
                  .cloud->bytes();
    }
    const uint64_t budget = uint64_t(one) * 5 / 2;
    CloudCache cache(dir.path.string(), budget, 1ull << 30);
    const int keys = 6, threads_n = 8, ops = 12 * scale();
    std::vector<RenderSettings> settings;
    std::vector<CloudKeys> names;
    for (int k = 0; k < keys; ++k) {
        settings.push_back(bake_settings(400 + k));  // nearly the same size, distinct keys
        names.push_back(
            CloudCache::keys(std::string(64, 'c'), std::string(64, 'c'), settings.back()));
    }
    std::vector<std::vector<size_t>> surfels(keys);
    std::mutex surfels_mutex;
    std::atomic<bool> stop_stats{false};
    std::atomic<int64_t> worst_bytes{0};
    Failures failures;
    StartLine start(threads_n + 1);
    std::vector<std::thread> threads;
    for (int t = 0; t < threads_n; ++t)
        threads.emplace_back([&, t] {
            ThreadLimit one_thread(1);
            std::mt19937 rng{unsigned(t)};
            start.arrive_and_wait();
            for (int i = 0; i < ops; ++i) {
                const int k = int(rng() % keys);
                auto r = cache.get_or_bake(names[size_t(k)], "scene", scene, settings[size_t(k)],
                                           nullptr);
                if (!r.cloud) failures.add("no cloud");
                if (!r.cloud) continue;
                std::lock_guard<std::mutex> lock(surfels_mutex);
                surfels[size_t(k)].push_back(r.cloud->cloud.size());
            }
        });
    threads.emplace_back([&] {
        start.arrive_and_wait();
        while (!stop_stats.load()) {
            const CacheStats st = cache.stats();
            int64_t w = worst_bytes.load();
            while (st.bytes > w && !worst_bytes.compare_exchange_weak(w, st.bytes)) {
            }
            std::this_thread::yield();
        }
    });
    for (int t = 0; t < threads_n; ++t) threads[size_t(t)].join();
    stop_stats = true;
    threads.back().join();
    INFO(failures.text());
    REQUIRE(failures.empty());
    const CacheStats st = cache.stats();
    REQUIRE(worst_bytes.load() <= int64_t(budget));
    REQUIRE(st.bytes <= int64_t(budget));
    REQUIRE(st.entries <= 2);
    REQUIRE(st.evictions > 0);
    REQUIRE(st.hits + st.misses == int64_t(threads_n) * ops);
    REQUIRE(st.bakes == keys);  // evicted clouds come back from disk, never rebaked
    REQUIRE(st.corrupt_files == 0);
    for (int k = 0; k < keys; ++k)
        for (size_t n : surfels[size_t(k)]) REQUIRE(n == surfels[size_t(k)].front());
    std::cout << "cache: " << threads_n * ops << " gets over " << keys << " keys, budget " << budget
              << " bytes: " << st.bakes << " bakes, " << st.disk_hits << " disk hits, "
              << st.shared_hits << " shared, " << st.evictions << " evictions\n";
}

TEST_CASE("http pool: grows for held connections and runs every task once", "[concurrency]") {
    const int tasks = 300 * scale();
    std::atomic<int> ran{0};
    std::vector<std::atomic<int>> seen(static_cast<size_t>(tasks));
    {
        ElasticTaskQueue pool(4, 64, std::chrono::milliseconds(50));
        // 40 tasks that block until released: the pool must grow past 4 to run the rest.
        std::atomic<bool> release{false};
        for (int i = 0; i < 40; ++i)
            pool.enqueue([&] {
                while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
            });
        std::vector<std::thread> producers;
        for (int p = 0; p < 4; ++p)
            producers.emplace_back([&, p] {
                for (int i = p; i < tasks; i += 4)
                    pool.enqueue([&, i] {
                        seen[size_t(i)].fetch_add(1);
                        ran.fetch_add(1);
                    });
            });
        for (auto& t : producers) t.join();
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        while (ran.load() < tasks && std::chrono::steady_clock::now() < deadline)
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        REQUIRE(ran.load() == tasks);  // ran while 40 threads were held
        REQUIRE(pool.peak() > 40);
        REQUIRE(pool.peak() <= 64);
        release = true;
        // Idle threads above the minimum exit again.
        const auto idle_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
        while (pool.threads() > 4 && std::chrono::steady_clock::now() < idle_deadline)
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        REQUIRE(pool.threads() == 4);
        pool.enqueue([&] { ran.fetch_add(1); });
        pool.shutdown();
        REQUIRE(ran.load() == tasks + 1);  // shutdown runs what was queued
    }
    for (const auto& s : seen) REQUIRE(s.load() == 1);
}
