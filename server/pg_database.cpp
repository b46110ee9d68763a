#include "pg_database.h"

#include <spdlog/spdlog.h>

#include <cctype>
#include <pqxx/pqxx>
#include <thread>

#include "util/error.h"

namespace pbgi::server {
namespace {

const char* kJobColumns =
    "id, seq, scene, state, priority, attempt, request, result, error, idem_key, created_ms, "
    "started_ms, finished_ms";

// Everything lives in the connection's default schema; a lock number of our own serializes the
// CREATEs of nodes starting together (CREATE ... IF NOT EXISTS races in the catalog otherwise).
constexpr int64_t kSchemaLock = 0x70626769;  // "pbgi"
const char* kSchema[] = {
    "CREATE TABLE IF NOT EXISTS scenes (id TEXT PRIMARY KEY, format TEXT NOT NULL,"
    " bytes BIGINT NOT NULL, info TEXT NOT NULL, created_ms BIGINT NOT NULL)",
    "CREATE SEQUENCE IF NOT EXISTS jobs_seq",
    "CREATE TABLE IF NOT EXISTS jobs (id TEXT PRIMARY KEY,"
    " seq BIGINT NOT NULL DEFAULT nextval('jobs_seq'), scene TEXT NOT NULL,"
    " state TEXT NOT NULL, priority INT NOT NULL, attempt INT NOT NULL, request TEXT NOT NULL,"
    " result TEXT NOT NULL, error TEXT, idem_key TEXT UNIQUE, created_ms BIGINT NOT NULL,"
    " started_ms BIGINT NOT NULL, finished_ms BIGINT NOT NULL, owner TEXT,"
    " lease_until TIMESTAMPTZ, cancel_requested BOOLEAN NOT NULL DEFAULT false)",
    "CREATE INDEX IF NOT EXISTS jobs_claim ON jobs (priority DESC, seq) WHERE state = 'queued'",
    "CREATE INDEX IF NOT EXISTS jobs_lease ON jobs (lease_until) WHERE state = 'running'",
    "CREATE INDEX IF NOT EXISTS jobs_scene ON jobs (scene, state)",
    // One row per finished run, accepted or refused by the fence: who ran what, for audits and
    // the cluster tests ("every job completes exactly once").
    "CREATE TABLE IF NOT EXISTS runs (job TEXT NOT NULL, attempt INT NOT NULL,"
    " node TEXT NOT NULL, state TEXT NOT NULL, accepted BOOLEAN NOT NULL,"
    " finished_ms BIGINT NOT NULL)",
    // Content-addressed outputs in the shared folder: which jobs use each file (a file goes with
    // the last of them).
    "CREATE TABLE IF NOT EXISTS outputs (file TEXT NOT NULL, job TEXT NOT NULL,"
    " PRIMARY KEY (file, job))",
    "CREATE INDEX IF NOT EXISTS outputs_job ON outputs (job)",
    // The cluster's cache metadata: which node baked each lit cloud, and how often.
    "CREATE TABLE IF NOT EXISTS clouds (key TEXT PRIMARY KEY, node TEXT NOT NULL,"
    " bytes BIGINT NOT NULL, bake_ms DOUBLE PRECISION NOT NULL, baked_ms BIGINT NOT NULL,"
    " bakes INT NOT NULL DEFAULT 1)",
};

Json parse_or(const std::string& text, Json fallback) {
    if (text.empty()) return fallback;
    Json j = Json::parse(text, nullptr, false);
    return j.is_discarded() ? fallback : j;
}

std::string text(const pqxx::field& f) { return f.is_null() ? std::string() : f.c_str(); }

JobRow read_job(const pqxx::row& r) {
    JobRow j;
    j.id = text(r[0]);
    j.seq = r[1].as<int64_t>();
    j.scene = text(r[2]);
    j.state = parse_job_state(text(r[3])).value_or(JobState::Failed);
    j.priority = r[4].as<int>();
    j.attempt = r[5].as<int>();
    j.request = parse_or(text(r[6]), Json::object());
    j.result = parse_or(text(r[7]), Json::object());
    j.error = parse_or(text(r[8]), Json());
    j.idempotency_key = text(r[9]);
    j.created_ms = r[10].as<int64_t>();
    j.started_ms = r[11].as<int64_t>();
    j.finished_ms = r[12].as<int64_t>();
    return j;
}

SceneRow read_scene(const pqxx::row& r) {
    SceneRow s;
    s.id = text(r[0]);
    s.format = text(r[1]);
    s.bytes = r[2].as<int64_t>();
    s.info = parse_or(text(r[3]), Json::object());
    s.created_ms = r[4].as<int64_t>();
    return s;
}

std::string error_text(const Json& e) { return e.is_null() ? std::string() : dump_json(e); }

std::string sql(const std::string& head, const char* tail = "") { return head + tail; }

// A lost or terminated connection (SQLSTATE classes 08 and 57: a restart, an admin shutdown)
// is retried after a reconnect; any other SQL error is a bug of ours.
bool connection_failure(const std::exception& e, const pqxx::connection* c) {
    if (dynamic_cast<const pqxx::broken_connection*>(&e)) return true;
    if (auto* s = dynamic_cast<const pqxx::sql_error*>(&e)) {
        const std::string state = s->sqlstate();
        if (state.rfind("08", 0) == 0 || state.rfind("57", 0) == 0) return true;
    }
    return c == nullptr || !c->is_open();
}

}  // namespace

struct PgDatabase::Connection {
    explicit Connection(const std::string& conninfo) : c(conninfo) {}
    pqxx::connection c;
};

PgDatabase::PgDatabase(std::string conninfo, std::string node)
    : conninfo_(std::move(conninfo)), node_(std::move(node)) {
    // A node may start before its database: it serves /livez, says why /readyz is 503, and
    // the readiness probe's pings reconnect with the usual backoff.
    std::lock_guard<std::mutex> lock(mutex_);
    try {
        connect_locked();
    } catch (const std::exception& e) {
        set_error(e.what());
        retry_at_ = std::chrono::steady_clock::now() + backoff_;
        backoff_ = std::chrono::milliseconds(500);
        spdlog::warn("database unreachable at start ({}); retrying with backoff", e.what());
    }
    listener_ = std::make_unique<PgListener>(conninfo_);
}

PgDatabase::~PgDatabase() = default;

namespace {

void create_schema(pqxx::connection& c) {
    pqxx::work w(c);
    w.exec_params("SELECT pg_advisory_xact_lock($1)", kSchemaLock);
    for (const char* s : kSchema) w.exec(s);
    w.commit();
}

}  // namespace

void PgDatabase::connect_locked() {
    conn_.reset();
    auto c = std::make_unique<Connection>(conninfo_);
    create_schema(c->c);
    conn_ = std::move(c);
    healthy_.store(true);
    backoff_ = std::chrono::milliseconds(250);
}

void PgDatabase::set_error(const std::string& what) {
    MutexLock lock(error_mutex_);
    last_error_ = what;
}

template <typename Fn>
auto PgDatabase::with_connection(Fn&& fn) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!conn_) {
        if (std::chrono::steady_clock::now() < retry_at_)
            throw pbgi::Error("database_unavailable", "database",
                              "the job database is unreachable; retry later");
        try {
            connect_locked();
            spdlog::info("database connection restored");
        } catch (const std::exception& e) {
            set_error(e.what());
            retry_at_ = std::chrono::steady_clock::now() + backoff_;
            backoff_ = std::min<std::chrono::milliseconds>(backoff_ * 2, std::chrono::seconds(5));
            throw pbgi::Error(
                "database_unavailable", "database",
                std::string("the job database is unreachable (") + e.what() + "); retry later");
        }
    }
    try {
        return fn(conn_->c);
    } catch (const pbgi::Error&) {
        throw;
    } catch (const std::exception& e) {
        if (!connection_failure(e, &conn_->c)) throw std::runtime_error(e.what());
        if (healthy_.exchange(false)) spdlog::warn("database connection lost: {}", e.what());
        set_error(e.what());
        conn_.reset();
        retry_at_ = std::chrono::steady_clock::now() + backoff_;
        throw pbgi::Error(
            "database_unavailable", "database",
            std::string("the job database connection was lost (") + e.what() + "); retry later");
    }
}

std::string PgDatabase::unavailable_reason() {
    if (healthy_.load()) return "";
    std::string why;
    {
        MutexLock lock(error_mutex_);
        why = last_error_;
    }
    // libpq's messages span lines ("...failed: Connection refused\n\tIs the server running"):
    // one line for the JSON answer.
    std::string flat;
    for (char ch : why)
        if (!std::isspace(static_cast<unsigned char>(ch)))
            flat += ch;
        else if (!flat.empty() && flat.back() != ' ')
            flat += ' ';
    while (!flat.empty() && flat.back() == ' ') flat.pop_back();
    why = flat;
    return "the job database is unreachable" + (why.empty() ? "" : " (" + why + ")") +
           "; reconnecting with backoff";
}

bool PgDatabase::ping() {
    try {
        with_connection([](pqxx::connection& c) {
            pqxx::nontransaction n(c);
            n.exec("SELECT 1");
        });
        return true;
    } catch (const std::exception&) {
        return false;
    }
}

void PgDatabase::put_scene(const SceneRow& row) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        w.exec_params(
            "INSERT INTO scenes (id, format, bytes, info, created_ms) VALUES ($1,$2,$3,$4,$5) "
            "ON CONFLICT (id) DO UPDATE SET format = EXCLUDED.format, bytes = EXCLUDED.bytes, "
            "info = EXCLUDED.info",
            row.id, row.format, row.bytes, dump_json(row.info), row.created_ms);
        w.commit();
    });
}

std::optional<SceneRow> PgDatabase::get_scene(const std::string& id) {
    return with_connection([&](pqxx::connection& c) -> std::optional<SceneRow> {
        pqxx::nontransaction n(c);
        auto r = n.exec_params(
            "SELECT id, format, bytes, info, created_ms FROM scenes WHERE id = $1", id);
        if (r.empty()) return std::nullopt;
        return read_scene(r[0]);
    });
}

std::vector<SceneRow> PgDatabase::list_scenes() {
    return with_connection([&](pqxx::connection& c) {
        pqxx::nontransaction n(c);
        std::vector<SceneRow> out;
        for (const auto& row : n.exec(
                 "SELECT id, format, bytes, info, created_ms FROM scenes ORDER BY created_ms, id"))
            out.push_back(read_scene(row));
        return out;
    });
}

void PgDatabase::delete_scene(const std::string& id) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        w.exec_params("DELETE FROM scenes WHERE id = $1", id);
        w.commit();
    });
}

JobRow PgDatabase::insert_job(JobRow row, bool* replayed) {
    return with_connection([&](pqxx::connection& c) {
        *replayed = false;
        pqxx::work w(c);
        // FOR SHARE: a concurrent delete_scene_if_unused (FOR UPDATE) waits for this insert,
        // then counts it.
        if (w.exec_params("SELECT 1 FROM scenes WHERE id = $1 FOR SHARE", row.scene).empty())
            throw pbgi::Error("not_found", "scene", "scene " + row.scene + " not found");
        auto r = w.exec_params(
            sql("INSERT INTO jobs (id, scene, state, priority, attempt, request, result, error, "
                "idem_key, created_ms, started_ms, finished_ms) VALUES ($1,$2,$3,$4,$5,$6,$7,"
                "NULLIF($8,''),NULLIF($9,''),$10,$11,$12) ON CONFLICT (idem_key) DO NOTHING "
                "RETURNING seq"),
            row.id, row.scene, std::string(state_name(row.state)), row.priority, row.attempt,
            dump_json(row.request), dump_json(row.result), error_text(row.error),
            row.idempotency_key, row.created_ms, row.started_ms, row.finished_ms);
        if (r.empty()) {
            // Another node took the key first (or it was used before): answer with its job.
            auto e = w.exec_params(
                std::string("SELECT ") + kJobColumns + " FROM jobs WHERE idem_key = $1",
                row.idempotency_key);
            w.commit();
            *replayed = true;
            return read_job(e[0]);
        }
        row.seq = r[0][0].as<int64_t>();
        w.exec("NOTIFY pbgi_work");  // delivered at commit
        w.commit();
        return row;
    });
}

std::optional<JobRow> PgDatabase::get_job(const std::string& id) {
    return with_connection([&](pqxx::connection& c) -> std::optional<JobRow> {
        pqxx::nontransaction n(c);
        auto r =
            n.exec_params(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = $1", id);
        if (r.empty()) return std::nullopt;
        return read_job(r[0]);
    });
}

std::optional<JobRow> PgDatabase::find_job_by_key(const std::string& key) {
    return with_connection([&](pqxx::connection& c) -> std::optional<JobRow> {
        pqxx::nontransaction n(c);
        auto r = n.exec_params(
            std::string("SELECT ") + kJobColumns + " FROM jobs WHERE idem_key = $1", key);
        if (r.empty()) return std::nullopt;
        return read_job(r[0]);
    });
}

std::vector<JobRow> PgDatabase::list_jobs(std::optional<JobState> state, int limit,
                                          int64_t before_seq) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::nontransaction n(c);
        auto r =
            n.exec_params(std::string("SELECT ") + kJobColumns +
                              " FROM jobs WHERE ($1::text = '' OR state = $1::text) AND "
                              "($2::bigint <= 0 OR seq < $2::bigint) ORDER BY seq DESC LIMIT $3",
                          std::string(state ? state_name(*state) : ""), before_seq, int64_t(limit));
        std::vector<JobRow> out;
        for (const auto& row : r) out.push_back(read_job(row));
        return out;
    });
}

std::vector<JobRow> PgDatabase::jobs_in_state(JobState state) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::nontransaction n(c);
        auto r = n.exec_params(std::string("SELECT ") + kJobColumns +
                                   " FROM jobs WHERE state = $1 ORDER BY priority DESC, seq ASC",
                               std::string(state_name(state)));
        std::vector<JobRow> out;
        for (const auto& row : r) out.push_back(read_job(row));
        return out;
    });
}

void PgDatabase::update_job(const JobRow& row) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        w.exec_params(
            "UPDATE jobs SET state = $1, priority = $2, attempt = $3, result = $4, "
            "error = NULLIF($5,''), started_ms = $6, finished_ms = $7 WHERE id = $8",
            std::string(state_name(row.state)), row.priority, row.attempt, dump_json(row.result),
            error_text(row.error), row.started_ms, row.finished_ms, row.id);
        w.commit();
    });
}

void PgDatabase::start_job(const JobRow& row) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        auto r = w.exec_params(
            "UPDATE jobs SET started_ms = $1, result = $2, error = NULL WHERE id = $3 AND "
            "attempt = $4 AND owner = $5 AND state = 'running'",
            row.started_ms, dump_json(row.result), row.id, row.attempt, node_);
        w.commit();
        if (r.affected_rows() != 1)
            throw std::runtime_error("job " + row.id + ": lease lost before its run started");
    });
}

bool PgDatabase::finish_job(const JobRow& row, int attempt) {
    const bool accepted = with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        // The fence: only the run that holds attempt `attempt`'s lease may write its end.
        auto r = w.exec_params(
            "UPDATE jobs SET state = $1, attempt = $2, result = $3, error = NULLIF($4,''), "
            "started_ms = $5, finished_ms = $6, owner = NULL, lease_until = NULL, "
            "cancel_requested = false WHERE id = $7 AND attempt = $8 AND owner = $9 AND "
            "state = 'running'",
            std::string(state_name(row.state)), row.attempt, dump_json(row.result),
            error_text(row.error), row.started_ms, row.finished_ms, row.id, attempt, node_);
        const bool ok = r.affected_rows() == 1;
        w.exec_params(
            "INSERT INTO runs (job, attempt, node, state, accepted, finished_ms) "
            "VALUES ($1, $2, $3, $4, $5, $6)",
            row.id, attempt, node_, std::string(state_name(row.state)), ok, now_ms());
        if (ok && row.state == JobState::Queued) w.exec("NOTIFY pbgi_work");
        // The run's end, to every node's event streams (their views then read the row).
        if (ok)
            w.exec_params(
                "SELECT pg_notify('pbgi_jobs', $1)",
                dump_json(Json{
                    {"id", row.id}, {"attempt", row.attempt}, {"state", state_name(row.state)}}));
        w.commit();
        return ok;
    });
    if (!accepted) {
        ++refused_;
        spdlog::warn("job {}: the result of attempt {} was refused (another node holds the job)",
                     row.id, attempt);
    }
    return accepted;
}

std::optional<JobRow> PgDatabase::claim(int64_t lease_ms) {
    return with_connection([&](pqxx::connection& c) -> std::optional<JobRow> {
        pqxx::work w(c);
        // SKIP LOCKED: nodes claiming at once each take a different row, never wait on another.
        auto r = w.exec_params(
            std::string("UPDATE jobs SET state = 'running', attempt = attempt + 1, owner = $1, "
                        "lease_until = now() + $2::bigint * interval '1 millisecond', "
                        "cancel_requested = false WHERE id = (SELECT id FROM jobs WHERE state = "
                        "'queued' ORDER BY priority DESC, seq LIMIT 1 FOR UPDATE SKIP LOCKED) "
                        "RETURNING ") +
                kJobColumns,
            node_, lease_ms);
        w.commit();
        if (r.empty()) return std::nullopt;
        return read_job(r[0]);
    });
}

LeaseState PgDatabase::renew(const std::string& id, int attempt, int64_t lease_ms,
                             const Json& live) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        auto r = w.exec_params(
            "UPDATE jobs SET lease_until = now() + $1::bigint * interval '1 millisecond', result = "
            "$2 "
            "WHERE id = $3 AND attempt = $4 AND owner = $5 AND state = 'running' "
            "RETURNING cancel_requested",
            lease_ms, dump_json(live), id, attempt, node_);
        w.commit();
        if (r.empty()) return LeaseState::Lost;
        return r[0][0].as<bool>() ? LeaseState::CancelRequested : LeaseState::Held;
    });
}

int PgDatabase::reap_expired(int max_attempts) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        const std::string error =
            dump_json(Json{{"code", "lease_expired"},
                           {"message", "the node running this job stopped renewing its lease " +
                                           std::to_string(max_attempts) + " times"}});
        auto r = w.exec_params(
            "UPDATE jobs SET state = CASE WHEN attempt >= $1 THEN 'failed' ELSE 'queued' END, "
            "error = CASE WHEN attempt >= $1 THEN $2 ELSE error END, "
            "finished_ms = CASE WHEN attempt >= $1 THEN $3::bigint ELSE 0 END, "
            "owner = NULL, lease_until = NULL WHERE id IN (SELECT id FROM jobs WHERE "
            "state = 'running' AND lease_until < now() FOR UPDATE SKIP LOCKED) "
            "RETURNING id, state, attempt",
            max_attempts, error, now_ms());
        if (!r.empty()) w.exec("NOTIFY pbgi_work");
        w.commit();
        for (const auto& row : r)
            spdlog::warn("job {}: lease expired in attempt {}; now {}", text(row[0]),
                         row[2].as<int>(), text(row[1]));
        return int(r.size());
    });
}

bool PgDatabase::request_cancel(const std::string& id) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        const std::string error =
            dump_json(Json{{"code", "canceled"}, {"message", "canceled by request"}});
        auto q = w.exec_params(
            "UPDATE jobs SET state = 'canceled', finished_ms = $1, error = $2 WHERE id = $3 AND "
            "state = 'queued'",
            now_ms(), error, id);
        bool found = q.affected_rows() == 1;
        if (!found)
            found = w.exec_params(
                         "UPDATE jobs SET cancel_requested = true WHERE id = $1 AND "
                         "state = 'running'",
                         id)
                        .affected_rows() == 1;
        w.commit();
        return found;
    });
}

bool PgDatabase::set_priority_if_queued(const std::string& id, int priority) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        auto r = w.exec_params("UPDATE jobs SET priority = $1 WHERE id = $2 AND state = 'queued'",
                               priority, id);
        w.commit();
        return r.affected_rows() == 1;
    });
}

void PgDatabase::publish_progress(const std::vector<std::string>& payloads) {
    if (payloads.empty()) return;
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        // A NOTIFY's transaction commits like any other: no need to wait for the WAL flush.
        w.exec("SET LOCAL synchronous_commit = off");
        for (const std::string& p : payloads) w.exec_params("SELECT pg_notify('pbgi_jobs', $1)", p);
        w.commit();
    });
}

namespace {

// An output file's transaction lock: the two-key advisory form (its own key space, apart from
// the bake locks' one-key form), the file name's first 8 hex digits as the second key.
constexpr int kOutputLockClass = 0x7062696f;  // "pbio"
int output_lock_key(const std::string& file) {
    return int(uint32_t(std::stoul(file.substr(0, 8), nullptr, 16)) & 0x7fffffff);
}

}  // namespace

void PgDatabase::hold_output(const std::string& file, const std::string& job) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        // Not waiting for the disk: the run's end, committed after, flushes this with it, and a
        // hold lost in a database crash before that belongs to a run that will be rerun.
        w.exec("SET LOCAL synchronous_commit = off");
        w.exec_params("SELECT pg_advisory_xact_lock($1, $2)", kOutputLockClass,
                      output_lock_key(file));
        w.exec_params("INSERT INTO outputs (file, job) VALUES ($1, $2) ON CONFLICT DO NOTHING",
                      file, job);
        w.commit();
    });
}

void PgDatabase::release_outputs(const std::string& job,
                                 const std::function<void(const std::string&)>& remove) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        std::vector<std::string> files;
        for (const auto& row :
             w.exec_params("DELETE FROM outputs WHERE job = $1 RETURNING file", job))
            files.push_back(text(row[0]));
        // Locks taken in one order (two pruning nodes never wait on each other in a cycle); a
        // hold of the same file waits for this commit, then finds the file gone and rewrites it.
        std::sort(files.begin(), files.end());
        for (const std::string& f : files) {
            w.exec_params("SELECT pg_advisory_xact_lock($1, $2)", kOutputLockClass,
                          output_lock_key(f));
            if (w.exec_params("SELECT 1 FROM outputs WHERE file = $1 LIMIT 1", f).empty())
                remove(f);
        }
        w.commit();
    });
}

void PgDatabase::record_bake(const std::string& key, int64_t bytes, double bake_ms) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        w.exec_params(
            "INSERT INTO clouds (key, node, bytes, bake_ms, baked_ms) VALUES ($1,$2,$3,$4,$5) "
            "ON CONFLICT (key) DO UPDATE SET bakes = clouds.bakes + 1, node = EXCLUDED.node, "
            "baked_ms = EXCLUDED.baked_ms",
            key, node_, bytes, bake_ms, now_ms());
        w.commit();
    });
}

std::map<std::string, int64_t> PgDatabase::count_jobs_by_state() {
    return with_connection([&](pqxx::connection& c) {
        std::map<std::string, int64_t> out = {
            {"queued", 0}, {"running", 0}, {"completed", 0}, {"failed", 0}, {"canceled", 0}};
        pqxx::nontransaction n(c);
        for (const auto& row : n.exec("SELECT state, COUNT(*) FROM jobs GROUP BY state"))
            out[text(row[0])] = row[1].as<int64_t>();
        return out;
    });
}

std::vector<std::string> PgDatabase::prunable_jobs(int64_t keep, int64_t before_ms) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::nontransaction n(c);
        std::vector<std::string> out;
        const char* finished = "state IN ('completed', 'failed', 'canceled')";
        if (keep > 0)
            for (const auto& row :
                 n.exec_params(std::string("SELECT id FROM jobs WHERE ") + finished +
                                   " ORDER BY finished_ms DESC, seq DESC OFFSET $1",
                               keep))
                out.push_back(text(row[0]));
        if (before_ms > 0)
            for (const auto& row : n.exec_params(
                     std::string("SELECT id FROM jobs WHERE ") + finished + " AND finished_ms < $1",
                     before_ms))
                out.push_back(text(row[0]));
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
        return out;
    });
}

void PgDatabase::delete_job(const std::string& id) {
    with_connection([&](pqxx::connection& c) {
        pqxx::work w(c);
        w.exec_params("DELETE FROM jobs WHERE id = $1", id);
        w.exec_params("DELETE FROM runs WHERE job = $1", id);  // pruned with its job
        w.commit();
    });
}

int64_t PgDatabase::delete_scene_if_unused(const std::string& id) {
    return with_connection([&](pqxx::connection& c) -> int64_t {
        pqxx::work w(c);
        if (w.exec_params("SELECT 1 FROM scenes WHERE id = $1 FOR UPDATE", id).empty()) return -1;
        const int64_t n = w.exec_params(
                               "SELECT COUNT(*) FROM jobs WHERE scene = $1 AND state IN "
                               "('queued', 'running')",
                               id)[0][0]
                              .as<int64_t>();
        if (n == 0) w.exec_params("DELETE FROM scenes WHERE id = $1", id);
        w.commit();
        return n;
    });
}

int64_t PgDatabase::active_jobs_for_scene(const std::string& scene) {
    return with_connection([&](pqxx::connection& c) {
        pqxx::nontransaction n(c);
        return n
            .exec_params(
                "SELECT COUNT(*) FROM jobs WHERE scene = $1 AND state IN "
                "('queued', 'running')",
                scene)[0][0]
            .as<int64_t>();
    });
}

namespace {

// One bake per cloud for the whole cluster: a session advisory lock on the cloud key, held on a
// connection of its own for the bake's length (so the main connection stays free) and released
// when it closes, a crashed node's included.
class PgBakeLock : public BakeLock {
  public:
    PgBakeLock(PgDatabase& db, std::string conninfo) : db_(db), conninfo_(std::move(conninfo)) {}
    void baked(const std::string& key, size_t bytes, double bake_ms) override {
        try {
            db_.record_bake(key, int64_t(bytes), bake_ms);
        } catch (const std::exception& e) {
            spdlog::warn("cannot record the bake of {}: {}", key, e.what());
        }
    }
    std::shared_ptr<void> acquire(const std::string& key, Progress* progress) override {
        // The key's first 60 bits (it is a SHA-256 prefix) as the lock number.
        const std::string hex = key.substr(key.find('-') + 1, 15);
        const int64_t number = int64_t(std::stoull(hex, nullptr, 16));
        try {
            auto c = std::make_shared<pqxx::connection>(conninfo_);
            for (;;) {
                pqxx::nontransaction n(*c);
                if (n.exec_params("SELECT pg_try_advisory_lock($1)", number)[0][0].as<bool>())
                    return c;
                // Another node bakes it: poll (cheap, one query per 100 ms), honouring cancel;
                // the cache reads its file once the lock is ours.
                check_canceled(progress);
                std::this_thread::sleep_for(std::chrono::milliseconds(100));
            }
        } catch (const Canceled&) {
            throw;
        } catch (const std::exception& e) {
            // Without the database the bake goes on unlocked: at worst two nodes bake one cloud.
            spdlog::warn("cannot take the cluster bake lock for {}: {}", key, e.what());
            return nullptr;
        }
    }

  private:
    PgDatabase& db_;
    std::string conninfo_;
};

}  // namespace

std::shared_ptr<BakeLock> PgDatabase::bake_lock() {
    return std::make_shared<PgBakeLock>(*this, conninfo_);
}

}  // namespace pbgi::server
