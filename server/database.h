#pragma once
/// Durable state: jobs and scene records, so a job that got a 202 survives a crash or `kill -9`.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "job_state.h"
#include "thread_safety.h"
#include "util.h"

struct sqlite3;

namespace pbgi::server {

/// An uploaded scene: its hash, the stored file's format and what the loader found.
struct SceneRow {
    std::string id;      ///< SHA-256 hex of the uploaded bytes
    std::string format;  ///< "glb" or "gltf"
    int64_t bytes = 0;
    Json info;  ///< the POST /v1/scenes answer body
    int64_t created_ms = 0;
};

/// One job as stored.
struct JobRow {
    std::string id;
    int64_t seq = 0;  ///< submission order (FIFO among equal priorities)
    std::string scene;
    JobState state = JobState::Queued;
    int priority = 50;
    int attempt = 0;
    Json request;  ///< normalized request (camera, width, height, settings, outputs)
    Json result = Json::object();  ///< cache, timings_ms, stats, phases
    Json error;                    ///< null or {code, message, where}
    std::string idempotency_key;
    int64_t created_ms = 0, started_ms = 0, finished_ms = 0;
};

/// Durable state behind one interface: SQLite in the data folder (the default, SqliteDatabase)
/// or PostgreSQL shared by a cluster of nodes (PgDatabase, `--queue postgresql://...`).
class Database {
  public:
    virtual ~Database() = default;

    virtual void put_scene(const SceneRow& row) = 0;
    virtual std::optional<SceneRow> get_scene(const std::string& id) = 0;
    virtual std::vector<SceneRow> list_scenes() = 0;
    virtual void delete_scene(const std::string& id) = 0;

    /// Inserts a job and assigns its seq, in one transaction with the check that its scene is
    /// stored (else throws pbgi::Error not_found). When the idempotency key is already taken,
    /// inserts nothing and returns the existing job with `*replayed = true`.
    virtual JobRow insert_job(JobRow row, bool* replayed) = 0;
    virtual std::optional<JobRow> get_job(const std::string& id) = 0;
    virtual std::optional<JobRow> find_job_by_key(const std::string& idempotency_key) = 0;
    /// Jobs, newest first; `state` nullopt = all; `before_seq` > 0: only jobs older than it.
    virtual std::vector<JobRow> list_jobs(std::optional<JobState> state, int limit,
                                          int64_t before_seq = 0) = 0;
    /// Jobs in `state`, in run order (priority desc, seq asc).
    virtual std::vector<JobRow> jobs_in_state(JobState state) = 0;
    virtual void update_job(const JobRow& row) = 0;
    /// Records that a run of `row` (its attempt already counted) starts. A shared queue checks
    /// that this node still holds the run's lease and throws when not.
    virtual void start_job(const JobRow& row) { update_job(row); }
    /// Records how the run of attempt `attempt` ended. A shared queue writes it only while this
    /// node holds that attempt's lease (the fence: a node back from a long pause cannot
    /// overwrite another's run) and returns false when refused.
    virtual bool finish_job(const JobRow& row, int attempt) {
        (void)attempt;
        update_job(row);
        return true;
    }
    virtual std::map<std::string, int64_t> count_jobs_by_state() = 0;
    /// Finished jobs (completed, failed, canceled) beyond the newest `keep` by finish time
    /// (keep 0: none by count), plus those finished before `before_ms` (0: none by age).
    virtual std::vector<std::string> prunable_jobs(int64_t keep, int64_t before_ms) = 0;
    /// Deletes a job's row.
    virtual void delete_job(const std::string& id) = 0;
    /// Deletes a scene's record unless a queued or running job uses it, in one transaction (so a
    /// concurrent insert_job cannot slip between the check and the delete). Returns 0 when
    /// deleted, the number of such jobs when not, -1 when there is no such scene.
    virtual int64_t delete_scene_if_unused(const std::string& id) = 0;
    /// Queued or running jobs of a scene.
    virtual int64_t active_jobs_for_scene(const std::string& scene) = 0;
    /// Content-addressed outputs (a cluster's shared folder, output_files.h): records that job
    /// `job` uses the output file `file`. Serialized with release_outputs per file, so a file
    /// is never deleted after a hold committed; the caller writes the file (if missing) after.
    virtual void hold_output(const std::string& file, const std::string& job) {
        (void)file;
        (void)job;
    }
    /// Drops job `job`'s holds and calls `remove(file)` for each file no job holds any more,
    /// under that file's lock. The single-node database has none.
    virtual void release_outputs(const std::string& job,
                                 const std::function<void(const std::string&)>& remove) {
        (void)job;
        (void)remove;
    }
    /// Why the database cannot be used now (for /readyz), empty while it can.
    virtual std::string unavailable_reason() { return ""; }
};

/// The SQLite database in the data folder: WAL, synchronous=FULL, one connection behind a mutex;
/// every call is one statement or one transaction.
class SqliteDatabase final : public Database {
  public:
    explicit SqliteDatabase(const std::string& path);
    ~SqliteDatabase() override;
    SqliteDatabase(const SqliteDatabase&) = delete;
    SqliteDatabase& operator=(const SqliteDatabase&) = delete;

    void put_scene(const SceneRow& row) override;
    std::optional<SceneRow> get_scene(const std::string& id) override;
    std::vector<SceneRow> list_scenes() override;
    void delete_scene(const std::string& id) override;
    JobRow insert_job(JobRow row, bool* replayed) override;
    std::optional<JobRow> get_job(const std::string& id) override;
    std::optional<JobRow> find_job_by_key(const std::string& idempotency_key) override;
    std::vector<JobRow> list_jobs(std::optional<JobState> state, int limit,
                                  int64_t before_seq = 0) override;
    std::vector<JobRow> jobs_in_state(JobState state) override;
    void update_job(const JobRow& row) override;
    std::map<std::string, int64_t> count_jobs_by_state() override;
    std::vector<std::string> prunable_jobs(int64_t keep, int64_t before_ms) override;
    void delete_job(const std::string& id) override;
    int64_t delete_scene_if_unused(const std::string& id) override;
    int64_t active_jobs_for_scene(const std::string& scene) override;

  private:
    void exec(const char* sql) PBGI_REQUIRES(mutex_);
    Mutex mutex_;  ///< one statement or transaction at a time on the one connection
    sqlite3* db_ PBGI_GUARDED_BY(mutex_) = nullptr;
};

}  // namespace pbgi::server
