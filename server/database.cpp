#include "database.h"

#include <sqlite3.h>

#include <algorithm>
#include <stdexcept>

#include "util/error.h"

namespace pbgi::server {
namespace {

constexpr int kSchemaVersion = 1;

// A full disk is a condition the daemon waits out (503 insufficient_storage to clients, jobs kept
// in memory until they can be recorded); any other database error is internal.
[[noreturn]] void throw_sqlite(sqlite3* db, int rc, const char* what) {
    const std::string msg = std::string("sqlite ") + what + ": " + sqlite3_errmsg(db);
    if ((rc & 0xff) == SQLITE_FULL)
        throw pbgi::Error("insufficient_storage", "database",
                          "the data folder is full (" + msg + "); retry later");
    throw std::runtime_error(msg);
}

// A prepared statement that finalizes itself.
class Stmt {
  public:
    Stmt(sqlite3* db, const char* sql) : db_(db) {
        if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
            throw std::runtime_error(std::string("sqlite prepare: ") + sqlite3_errmsg(db));
    }
    ~Stmt() { sqlite3_finalize(s_); }
    Stmt& bind(int i, const std::string& v) {
        sqlite3_bind_text(s_, i, v.data(), int(v.size()), SQLITE_TRANSIENT);
        return *this;
    }
    Stmt& bind(int i, int64_t v) {
        sqlite3_bind_int64(s_, i, v);
        return *this;
    }
    Stmt& bind_null(int i) {
        sqlite3_bind_null(s_, i);
        return *this;
    }
    /// Steps once: true while a row is available.
    bool step() {
        int rc = sqlite3_step(s_);
        if (rc == SQLITE_ROW) return true;
        if (rc == SQLITE_DONE) return false;
        throw_sqlite(db_, rc, "step");
    }
    std::string text(int col) const {
        const unsigned char* p = sqlite3_column_text(s_, col);
        return p ? std::string(reinterpret_cast<const char*>(p),
                               size_t(sqlite3_column_bytes(s_, col)))
                 : std::string();
    }
    int64_t integer(int col) const { return sqlite3_column_int64(s_, col); }

  private:
    sqlite3* db_;
    sqlite3_stmt* s_ = nullptr;
};

Json parse_or(const std::string& text, Json fallback) {
    if (text.empty()) return fallback;
    Json j = Json::parse(text, nullptr, false);
    return j.is_discarded() ? fallback : j;
}

const char* kJobColumns =
    "id, seq, scene, state, priority, attempt, request, result, error, idem_key, created_ms, "
    "started_ms, finished_ms";

JobRow read_job(const Stmt& s) {
    JobRow r;
    r.id = s.text(0);
    r.seq = s.integer(1);
    r.scene = s.text(2);
    // Only this code writes the column; a name it does not know is a job that must not run.
    r.state = parse_job_state(s.text(3)).value_or(JobState::Failed);
    r.priority = int(s.integer(4));
    r.attempt = int(s.integer(5));
    r.request = parse_or(s.text(6), Json::object());
    r.result = parse_or(s.text(7), Json::object());
    r.error = parse_or(s.text(8), Json());
    r.idempotency_key = s.text(9);
    r.created_ms = s.integer(10);
    r.started_ms = s.integer(11);
    r.finished_ms = s.integer(12);
    return r;
}

SceneRow read_scene(const Stmt& s) {
    SceneRow r;
    r.id = s.text(0);
    r.format = s.text(1);
    r.bytes = s.integer(2);
    r.info = parse_or(s.text(3), Json::object());
    r.created_ms = s.integer(4);
    return r;
}

}  // namespace

SqliteDatabase::SqliteDatabase(const std::string& path) {
    if (sqlite3_open_v2(path.c_str(), &db_,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                        nullptr) != SQLITE_OK) {
        std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
        sqlite3_close(db_);
        throw std::runtime_error("cannot open " + path + ": " + msg);
    }
    sqlite3_busy_timeout(db_, 5000);
    exec("PRAGMA journal_mode=WAL");
    // FULL: a 202 is only sent once the job's row is on disk, even across a power cut.
    exec("PRAGMA synchronous=FULL");
    exec(
        "CREATE TABLE IF NOT EXISTS scenes ("
        " id TEXT PRIMARY KEY, format TEXT NOT NULL, bytes INTEGER NOT NULL, info TEXT NOT NULL,"
        " created_ms INTEGER NOT NULL)");
    exec(
        "CREATE TABLE IF NOT EXISTS jobs ("
        " id TEXT PRIMARY KEY, seq INTEGER NOT NULL, scene TEXT NOT NULL, state TEXT NOT NULL,"
        " priority INTEGER NOT NULL, attempt INTEGER NOT NULL, request TEXT NOT NULL,"
        " result TEXT NOT NULL, error TEXT, idem_key TEXT, created_ms INTEGER NOT NULL,"
        " started_ms INTEGER NOT NULL, finished_ms INTEGER NOT NULL)");
    exec(
        "CREATE UNIQUE INDEX IF NOT EXISTS jobs_idem ON jobs(idem_key) WHERE idem_key IS NOT NULL");
    exec("CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, priority, seq)");
    exec("CREATE INDEX IF NOT EXISTS jobs_scene ON jobs(scene, state)");
    Stmt v(db_, "PRAGMA user_version");
    int64_t version = v.step() ? v.integer(0) : 0;
    if (version == 0)
        exec(("PRAGMA user_version=" + std::to_string(kSchemaVersion)).c_str());
    else if (version != kSchemaVersion)
        throw std::runtime_error(path + " has schema version " + std::to_string(version) +
                                 "; this pbgid knows " + std::to_string(kSchemaVersion));
}

SqliteDatabase::~SqliteDatabase() { sqlite3_close(db_); }

void SqliteDatabase::exec(const char* sql) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
    if (rc != SQLITE_OK) {
        sqlite3_free(err);
        throw_sqlite(db_, rc, sql);
    }
}

void SqliteDatabase::put_scene(const SceneRow& row) {
    MutexLock lock(mutex_);
    Stmt s(
        db_,
        "INSERT OR REPLACE INTO scenes (id, format, bytes, info, created_ms) VALUES (?,?,?,?,?)");
    s.bind(1, row.id).bind(2, row.format).bind(3, row.bytes).bind(4, dump_json(row.info));
    s.bind(5, row.created_ms).step();
}

std::optional<SceneRow> SqliteDatabase::get_scene(const std::string& id) {
    MutexLock lock(mutex_);
    Stmt s(db_, "SELECT id, format, bytes, info, created_ms FROM scenes WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_scene(s);
}

std::vector<SceneRow> SqliteDatabase::list_scenes() {
    MutexLock lock(mutex_);
    Stmt s(db_, "SELECT id, format, bytes, info, created_ms FROM scenes ORDER BY created_ms, id");
    std::vector<SceneRow> out;
    while (s.step()) out.push_back(read_scene(s));
    return out;
}

void SqliteDatabase::delete_scene(const std::string& id) {
    MutexLock lock(mutex_);
    Stmt s(db_, "DELETE FROM scenes WHERE id = ?");
    s.bind(1, id).step();
}

JobRow SqliteDatabase::insert_job(JobRow row, bool* replayed) {
    MutexLock lock(mutex_);
    *replayed = false;
    exec("BEGIN IMMEDIATE");
    try {
        if (!row.idempotency_key.empty()) {
            Stmt q(
                db_,
                (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE idem_key = ?").c_str());
            q.bind(1, row.idempotency_key);
            if (q.step()) {
                JobRow existing = read_job(q);
                exec("COMMIT");
                *replayed = true;
                return existing;
            }
        }
        // Checked in the insert's transaction: a scene delete (delete_scene_if_unused) either
        // commits first, and this job is refused, or sees this job and refuses the delete.
        Stmt scene(db_, "SELECT 1 FROM scenes WHERE id = ?");
        scene.bind(1, row.scene);
        if (!scene.step())
            throw pbgi::Error("not_found", "scene", "scene " + row.scene + " not found");
        Stmt m(db_, "SELECT COALESCE(MAX(seq), 0) + 1 FROM jobs");
        m.step();
        row.seq = m.integer(0);
        Stmt s(db_, (std::string("INSERT INTO jobs (") + kJobColumns +
                     ") VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)")
                        .c_str());
        s.bind(1, row.id).bind(2, row.seq).bind(3, row.scene).bind(4, state_name(row.state));
        s.bind(5, int64_t(row.priority)).bind(6, int64_t(row.attempt));
        s.bind(7, dump_json(row.request)).bind(8, dump_json(row.result));
        if (row.error.is_null())
            s.bind_null(9);
        else
            s.bind(9, dump_json(row.error));
        if (row.idempotency_key.empty())
            s.bind_null(10);
        else
            s.bind(10, row.idempotency_key);
        s.bind(11, row.created_ms).bind(12, row.started_ms).bind(13, row.finished_ms);
        s.step();
        exec("COMMIT");
    } catch (...) {
        sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
        throw;
    }
    return row;
}

std::optional<JobRow> SqliteDatabase::get_job(const std::string& id) {
    MutexLock lock(mutex_);
    Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?").c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_job(s);
}

std::optional<JobRow> SqliteDatabase::find_job_by_key(const std::string& key) {
    MutexLock lock(mutex_);
    Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE idem_key = ?").c_str());
    s.bind(1, key);
    if (!s.step()) return std::nullopt;
    return read_job(s);
}

std::vector<JobRow> SqliteDatabase::list_jobs(std::optional<JobState> state, int limit,
                                              int64_t before_seq) {
    MutexLock lock(mutex_);
    // seq is the primary order and unique: a page ends at a seq, the next starts below it (a
    // keyset cursor, stable while jobs are added or deleted).
    std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs WHERE 1" +
                      (state ? " AND state = ?" : "") + (before_seq > 0 ? " AND seq < ?" : "") +
                      " ORDER BY seq DESC LIMIT ?";
    Stmt s(db_, sql.c_str());
    int i = 1;
    if (state) s.bind(i++, state_name(*state));
    if (before_seq > 0) s.bind(i++, before_seq);
    s.bind(i, int64_t(limit));
    std::vector<JobRow> out;
    while (s.step()) out.push_back(read_job(s));
    return out;
}

std::vector<JobRow> SqliteDatabase::jobs_in_state(JobState state) {
    MutexLock lock(mutex_);
    Stmt s(db_, (std::string("SELECT ") + kJobColumns +
                 " FROM jobs WHERE state = ? ORDER BY priority DESC, seq ASC")
                    .c_str());
    s.bind(1, state_name(state));
    std::vector<JobRow> out;
    while (s.step()) out.push_back(read_job(s));
    return out;
}

void SqliteDatabase::update_job(const JobRow& row) {
    MutexLock lock(mutex_);
    Stmt s(db_,
           "UPDATE jobs SET state = ?, priority = ?, attempt = ?, result = ?, error = ?, "
           "started_ms = ?, finished_ms = ? WHERE id = ?");
    s.bind(1, state_name(row.state)).bind(2, int64_t(row.priority)).bind(3, int64_t(row.attempt));
    s.bind(4, dump_json(row.result));
    if (row.error.is_null())
        s.bind_null(5);
    else
        s.bind(5, dump_json(row.error));
    s.bind(6, row.started_ms).bind(7, row.finished_ms).bind(8, row.id);
    s.step();
}

std::map<std::string, int64_t> SqliteDatabase::count_jobs_by_state() {
    MutexLock lock(mutex_);
    std::map<std::string, int64_t> out = {
        {"queued", 0}, {"running", 0}, {"completed", 0}, {"failed", 0}, {"canceled", 0}};
    Stmt s(db_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
    while (s.step()) out[s.text(0)] = s.integer(1);
    return out;
}

std::vector<std::string> SqliteDatabase::prunable_jobs(int64_t keep, int64_t before_ms) {
    MutexLock lock(mutex_);
    std::vector<std::string> out;
    const char* finished = "state IN ('completed', 'failed', 'canceled')";
    if (keep > 0) {
        Stmt s(db_, (std::string("SELECT id FROM jobs WHERE ") + finished +
                     " ORDER BY finished_ms DESC, seq DESC LIMIT -1 OFFSET ?")
                        .c_str());
        s.bind(1, keep);
        while (s.step()) out.push_back(s.text(0));
    }
    if (before_ms > 0) {
        Stmt s(db_, (std::string("SELECT id FROM jobs WHERE ") + finished + " AND finished_ms < ?")
                        .c_str());
        s.bind(1, before_ms);
        while (s.step()) out.push_back(s.text(0));
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

void SqliteDatabase::delete_job(const std::string& id) {
    MutexLock lock(mutex_);
    Stmt s(db_, "DELETE FROM jobs WHERE id = ?");
    s.bind(1, id).step();
}

int64_t SqliteDatabase::delete_scene_if_unused(const std::string& id) {
    MutexLock lock(mutex_);
    exec("BEGIN IMMEDIATE");
    try {
        Stmt exists(db_, "SELECT 1 FROM scenes WHERE id = ?");
        exists.bind(1, id);
        if (!exists.step()) {
            exec("COMMIT");
            return -1;
        }
        Stmt active(db_,
                    "SELECT COUNT(*) FROM jobs WHERE scene = ? AND state IN ('queued', 'running')");
        active.bind(1, id).step();
        const int64_t n = active.integer(0);
        if (n == 0) {
            Stmt s(db_, "DELETE FROM scenes WHERE id = ?");
            s.bind(1, id).step();
        }
        exec("COMMIT");
        return n;
    } catch (...) {
        sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
        throw;
    }
}

int64_t SqliteDatabase::active_jobs_for_scene(const std::string& scene) {
    MutexLock lock(mutex_);
    Stmt s(db_, "SELECT COUNT(*) FROM jobs WHERE scene = ? AND state IN ('queued', 'running')");
    s.bind(1, scene);
    s.step();
    return s.integer(0);
}

}  // namespace pbgi::server
