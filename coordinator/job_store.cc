#include "coordinator/job_store.h"

#include <sqlite3.h>

#include <utility>

namespace lodge::coordinator {
namespace {

constexpr int kSchemaVersion = 2;
constexpr int kBusyTimeoutMs = 5000;

constexpr char kSchema[] = R"sql(
CREATE TABLE IF NOT EXISTS jobs(
  id TEXT PRIMARY KEY, song TEXT NOT NULL, state INTEGER NOT NULL, spec BLOB NOT NULL,
  plan BLOB, num_windows INTEGER NOT NULL DEFAULT 0, error_code INTEGER NOT NULL DEFAULT 0,
  error_message TEXT NOT NULL DEFAULT '', created_unix REAL NOT NULL,
  finished_unix REAL NOT NULL DEFAULT 0, output_path TEXT NOT NULL DEFAULT '',
  plan_attempts INTEGER NOT NULL DEFAULT 0, started_unix REAL NOT NULL DEFAULT 0);
CREATE TABLE IF NOT EXISTS windows(
  job_id TEXT NOT NULL, idx INTEGER NOT NULL, task BLOB NOT NULL, done INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY(job_id, idx));
CREATE TABLE IF NOT EXISTS attempts(
  job_id TEXT NOT NULL, idx INTEGER NOT NULL, attempt INTEGER NOT NULL, worker TEXT NOT NULL,
  started_unix REAL NOT NULL, finished_unix REAL NOT NULL DEFAULT 0,
  outcome TEXT NOT NULL DEFAULT 'running', reason TEXT NOT NULL DEFAULT '',
  compute_seconds REAL NOT NULL DEFAULT 0, PRIMARY KEY(job_id, idx, attempt));
CREATE TABLE IF NOT EXISTS results(
  job_id TEXT NOT NULL, idx INTEGER NOT NULL, motion BLOB NOT NULL, PRIMARY KEY(job_id, idx));
CREATE TABLE IF NOT EXISTS global_windows(
  job_id TEXT NOT NULL, idx INTEGER NOT NULL, task BLOB NOT NULL, done INTEGER NOT NULL DEFAULT 0,
  motion BLOB, PRIMARY KEY(job_id, idx));
)sql";

// Tables of retention and the numerics pin, created after kSchema (job_store.h).
constexpr char kNumericsSchema[] = R"sql(
CREATE TABLE IF NOT EXISTS job_numerics(
  job_id TEXT NOT NULL, numerics TEXT NOT NULL, PRIMARY KEY(job_id, numerics));
)sql";
constexpr int64_t kAutoVacuumIncremental = 2;  // PRAGMA auto_vacuum value (sqlite.org/pragma)

// RAII prepared statement with positional binding helpers. Stmt(db, sql) prepares and
// finalizes its own; Stmt(cached) borrows one of JobStore::Prepared() and resets it (and its
// bindings) when done, so the hot statements are compiled once per store.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) { rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr); }
  explicit Stmt(sqlite3_stmt* cached)
      : stmt_(cached), rc_(cached ? SQLITE_OK : SQLITE_ERROR), owned_(false) {}
  ~Stmt() {
    if (owned_) {
      sqlite3_finalize(stmt_);
    } else if (stmt_ != nullptr) {
      sqlite3_reset(stmt_);
      sqlite3_clear_bindings(stmt_);
    }
  }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  bool ok() const { return rc_ == SQLITE_OK; }
  Stmt& Bind(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& BindBlob(int i, const std::string& s) {
    sqlite3_bind_blob(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& Bind(int i, int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Stmt& Bind(int i, int v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Stmt& Bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  int Step() { return sqlite3_step(stmt_); }
  std::string Text(int c) const {
    const auto* p = sqlite3_column_blob(stmt_, c);
    return p ? std::string(static_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, c)))
             : std::string();
  }
  int64_t Int(int c) const { return sqlite3_column_int64(stmt_, c); }
  double Real(int c) const { return sqlite3_column_double(stmt_, c); }

 private:
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_ERROR;
  bool owned_ = true;
};

JobRow ReadJob(const Stmt& s) {
  JobRow j;
  j.id = s.Text(0);
  j.song = s.Text(1);
  j.state = static_cast<StoredJobState>(s.Int(2));
  j.spec = s.Text(3);
  j.plan = s.Text(4);
  j.num_windows = static_cast<int>(s.Int(5));
  j.error_code = static_cast<int>(s.Int(6));
  j.error_message = s.Text(7);
  j.created_unix = s.Real(8);
  j.finished_unix = s.Real(9);
  j.output_path = s.Text(10);
  j.plan_attempts = static_cast<int>(s.Int(11));
  j.started_unix = s.Real(12);
  j.windows_done = static_cast<int>(s.Int(13));
  j.retries = static_cast<int>(s.Int(14));
  return j;
}

constexpr char kJobColumns[] =
    "id, song, state, spec, plan, num_windows, error_code, error_message, created_unix, "
    "finished_unix, output_path, plan_attempts, started_unix, "
    "(SELECT COUNT(*) FROM windows w WHERE w.job_id = jobs.id AND w.done = 1), "
    "(SELECT COUNT(*) - COUNT(DISTINCT a.idx) FROM attempts a WHERE a.job_id = jobs.id)";

}  // namespace

bool IsTerminal(StoredJobState s) {
  return s == StoredJobState::kSucceeded || s == StoredJobState::kFailed ||
         s == StoredJobState::kCancelled;
}

StatusOr<std::unique_ptr<JobStore>> JobStore::Open(const std::string& path) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(
      path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close(db);
    return UnavailableError("job store " + path + ": " + msg);
  }
  std::unique_ptr<JobStore> store(new JobStore(db, path));
  sqlite3_busy_timeout(db, kBusyTimeoutMs);
  int64_t version = 0;
  {
    // Read-only questions first: a foreign database is refused untouched (no WAL switch, no
    // tables created).
    Stmt tables(db,
                "SELECT group_concat(name, ', '), count(*) FROM sqlite_master WHERE type='table'");
    if (!tables.ok() || tables.Step() != SQLITE_ROW) return store->Error("read the schema");
    Stmt v(db, "PRAGMA user_version");
    if (!v.ok() || v.Step() != SQLITE_ROW) return store->Error("read schema version");
    Stmt jobs(db, "SELECT count(*) FROM sqlite_master WHERE type='table' AND name='jobs'");
    if (!jobs.ok() || jobs.Step() != SQLITE_ROW) return store->Error("read the schema");
    if (tables.Int(1) > 0 && (v.Int(0) == 0 || jobs.Int(0) == 0)) {
      return FailedPreconditionError("--store " + path +
                                     " is an SQLite database but not a lodge job store "
                                     "(tables: " +
                                     tables.Text(0) + "); it was not modified");
    }
  }
  // Before the first table exists (a new store); an older store is converted below.
  LODGE_RETURN_IF_ERROR(store->Exec("PRAGMA auto_vacuum=INCREMENTAL"));
  LODGE_RETURN_IF_ERROR(store->Exec("PRAGMA journal_mode=WAL"));
  LODGE_RETURN_IF_ERROR(store->Exec("PRAGMA synchronous=FULL"));
  {
    Stmt s(db, "PRAGMA user_version");
    if (!s.ok() || s.Step() != SQLITE_ROW) return store->Error("read schema version");
    version = s.Int(0);
    if (version != 0 && version != 1 && version != kSchemaVersion) {
      return FailedPreconditionError("job store " + path + " has schema version " +
                                     std::to_string(version) + ", this build reads " +
                                     std::to_string(kSchemaVersion));
    }
  }
  LODGE_RETURN_IF_ERROR(store->Exec(kSchema));
  if (version == 1) {
    LODGE_RETURN_IF_ERROR(
        store->Exec("ALTER TABLE jobs ADD COLUMN plan_attempts INTEGER NOT NULL DEFAULT 0"));
  }
  {
    // jobs.started_unix, added to version 2 (older builds name their columns: they ignore it).
    Stmt has(db, "SELECT count(*) FROM pragma_table_info('jobs') WHERE name='started_unix'");
    if (!has.ok() || has.Step() != SQLITE_ROW) return store->Error("read the jobs columns");
    if (has.Int(0) == 0) {
      LODGE_RETURN_IF_ERROR(
          store->Exec("ALTER TABLE jobs ADD COLUMN started_unix REAL NOT NULL DEFAULT 0"));
    }
  }
  LODGE_RETURN_IF_ERROR(store->Exec(kNumericsSchema));
  LODGE_RETURN_IF_ERROR(store->Exec("PRAGMA user_version=2"));
  LODGE_RETURN_IF_ERROR(store->EnsureIncrementalVacuum());
  return store;
}

JobStore::~JobStore() {
  for (auto& [sql, stmt] : prepared_) sqlite3_finalize(stmt);
  sqlite3_close(db_);
}

sqlite3_stmt* JobStore::Prepared(const char* sql) {
  auto it = prepared_.find(sql);
  if (it != prepared_.end()) return it->second;
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db_, sql, -1, &stmt, nullptr) != SQLITE_OK) {
    sqlite3_finalize(stmt);
    return nullptr;  // Stmt(nullptr).ok() is false; Error() names the statement
  }
  prepared_.emplace(sql, stmt);
  return stmt;
}

JobStore::Transaction::Transaction(JobStore* store) : store_(store) {
  // Inside a batch (or any open transaction) a savepoint: its rollback undoes this write only.
  nested_ = !sqlite3_get_autocommit(store_->db_);
  status_ = store_->Exec(nested_ ? "SAVEPOINT lodge_write" : "BEGIN IMMEDIATE");
}

Status JobStore::Transaction::Commit() {
  LODGE_RETURN_IF_ERROR(status_);
  done_ = true;
  Status st = store_->Exec(nested_ ? "RELEASE lodge_write" : "COMMIT");
  if (!st.ok()) store_->RollbackIfOpen(nested_);
  return st;
}

JobStore::Transaction::~Transaction() {
  if (done_ || !status_.ok()) return;
  store_->RollbackIfOpen(nested_);
}

void JobStore::RollbackIfOpen(bool nested) {
  if (sqlite3_get_autocommit(db_)) return;  // SQLite rolled back already
  if (nested) {
    (void)Exec("ROLLBACK TO lodge_write");
    (void)Exec("RELEASE lodge_write");
  } else {
    (void)Exec("ROLLBACK");
  }
}

JobStore::Batch::Batch(JobStore* store) : store_(store) {
  if (!sqlite3_get_autocommit(store_->db_)) return;  // already in one: the outer one commits
  open_ = store_->Exec("BEGIN IMMEDIATE").ok();      // if not, the writes commit one by one
}

Status JobStore::Batch::Commit() {
  if (!open_) return OkStatus();
  open_ = false;
  Status st = store_->Exec("COMMIT");
  if (!st.ok()) store_->RollbackIfOpen(/*nested=*/false);
  return st;
}

JobStore::Batch::~Batch() { (void)Commit(); }

Status JobStore::Error(const std::string& what) const {
  const int code = sqlite3_errcode(db_);
  const std::string msg = "job store " + path_ + ": " + what + ": " + sqlite3_errmsg(db_);
  if (code == SQLITE_FULL) return ResourceExhaustedError(msg);
  if (code == SQLITE_CORRUPT || code == SQLITE_NOTADB) return DataLossError(msg);
  return InternalError(msg);
}

Status JobStore::Exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "?";
    sqlite3_free(err);
    return Error(std::string(sql).substr(0, 40) + "...: " + msg);
  }
  return OkStatus();
}

Status JobStore::CreateJob(const JobRow& job) {
  Stmt s(Prepared("INSERT INTO jobs(id, song, state, spec, created_unix) VALUES(?,?,?,?,?)"));
  s.Bind(1, job.id)
      .Bind(2, job.song)
      .Bind(3, static_cast<int>(job.state))
      .BindBlob(4, job.spec)
      .Bind(5, job.created_unix);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("insert job " + job.id);
  return OkStatus();
}

Status JobStore::SavePlan(const std::string& job_id, const std::string& plan,
                          const std::vector<std::string>& tasks) {
  Transaction txn(this);
  LODGE_RETURN_IF_ERROR(txn.status());
  auto fail = [&](const std::string& what) { return Error(what); };  // txn rolls back
  {
    Stmt s(Prepared("UPDATE jobs SET plan=?, num_windows=?, state=? WHERE id=?"));
    s.BindBlob(1, plan)
        .Bind(2, static_cast<int>(tasks.size()))
        .Bind(3, static_cast<int>(StoredJobState::kRunning))
        .Bind(4, job_id);
    if (!s.ok() || s.Step() != SQLITE_DONE) return fail("save plan of " + job_id);
  }
  for (size_t i = 0; i < tasks.size(); ++i) {
    Stmt s(Prepared("INSERT OR REPLACE INTO windows(job_id, idx, task, done) VALUES(?,?,?,0)"));
    s.Bind(1, job_id).Bind(2, static_cast<int>(i)).BindBlob(3, tasks[i]);
    if (!s.ok() || s.Step() != SQLITE_DONE) return fail("save window of " + job_id);
  }
  return txn.Commit();
}

Status JobStore::SetJobState(const std::string& job_id, StoredJobState state, int error_code,
                             const std::string& error_message, double finished_unix,
                             const std::string& output_path) {
  Stmt s(
      Prepared("UPDATE jobs SET state=?, error_code=?, error_message=?, finished_unix=?, "
               "output_path=? WHERE id=?"));
  s.Bind(1, static_cast<int>(state))
      .Bind(2, error_code)
      .Bind(3, error_message)
      .Bind(4, finished_unix)
      .Bind(5, output_path)
      .Bind(6, job_id);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("update job " + job_id);
  return OkStatus();
}

Status JobStore::StartAttempt(const std::string& job_id, int idx, int attempt,
                              const std::string& worker, double now_unix) {
  Stmt s(
      Prepared("INSERT INTO attempts(job_id, idx, attempt, worker, started_unix) "
               "VALUES(?,?,?,?,?)"));
  s.Bind(1, job_id).Bind(2, idx).Bind(3, attempt).Bind(4, worker).Bind(5, now_unix);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("start attempt of " + job_id);
  return OkStatus();
}

Status JobStore::EndAttempt(const std::string& job_id, int idx, int attempt,
                            const std::string& outcome, const std::string& reason,
                            double now_unix) {
  Stmt s(
      Prepared("UPDATE attempts SET outcome=?, reason=?, finished_unix=? "
               "WHERE job_id=? AND idx=? AND attempt=? AND outcome='running'"));
  s.Bind(1, outcome)
      .Bind(2, reason)
      .Bind(3, now_unix)
      .Bind(4, job_id)
      .Bind(5, idx)
      .Bind(6, attempt);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("end attempt of " + job_id);
  return OkStatus();
}

Status JobStore::SaveResult(const std::string& job_id, int idx, int attempt,
                            const std::string& motion, double compute_seconds, double now_unix) {
  Transaction txn(this);
  LODGE_RETURN_IF_ERROR(txn.status());
  auto fail = [&](const std::string& what) { return Error(what); };  // txn rolls back
  {
    Stmt s(Prepared("INSERT OR REPLACE INTO results(job_id, idx, motion) VALUES(?,?,?)"));
    s.Bind(1, job_id).Bind(2, idx).BindBlob(3, motion);
    if (!s.ok() || s.Step() != SQLITE_DONE) return fail("save result of " + job_id);
  }
  {
    Stmt s(Prepared("UPDATE windows SET done=1 WHERE job_id=? AND idx=?"));
    s.Bind(1, job_id).Bind(2, idx);
    if (!s.ok() || s.Step() != SQLITE_DONE) return fail("mark window of " + job_id);
  }
  {
    Stmt s(
        Prepared("UPDATE attempts SET outcome='ok', finished_unix=?, compute_seconds=? "
                 "WHERE job_id=? AND idx=? AND attempt=?"));
    s.Bind(1, now_unix).Bind(2, compute_seconds).Bind(3, job_id).Bind(4, idx).Bind(5, attempt);
    if (!s.ok() || s.Step() != SQLITE_DONE) return fail("close attempt of " + job_id);
  }
  return txn.Commit();
}

Status JobStore::CloseRunningAttempts(const std::string& reason, double now_unix) {
  Stmt s(db_,
         "UPDATE attempts SET outcome='interrupted', reason=?, finished_unix=? "
         "WHERE outcome='running'");
  s.Bind(1, reason).Bind(2, now_unix);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("close running attempts");
  return OkStatus();
}

Status JobStore::CountPlanAttempt(const std::string& job_id, double now_unix) {
  Stmt s(
      Prepared("UPDATE jobs SET plan_attempts=plan_attempts+1, "
               "started_unix=CASE WHEN started_unix>0 THEN started_unix ELSE ? END WHERE id=?"));
  s.Bind(1, now_unix).Bind(2, job_id);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("count plan attempt of " + job_id);
  return OkStatus();
}

Status JobStore::ResetPlanAttempts(const std::string& job_id) {
  Stmt s(db_, "UPDATE jobs SET plan_attempts=0 WHERE id=?");
  s.Bind(1, job_id);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("reset plan attempts of " + job_id);
  return OkStatus();
}

StatusOr<std::vector<JobRow>> JobStore::LoadJobs(bool unfinished_only) {
  const std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs" +
                          (unfinished_only ? " WHERE state IN (1, 2)" : "") +
                          " ORDER BY created_unix, id";
  Stmt s(db_, sql.c_str());
  if (!s.ok()) return Error("load jobs");
  std::vector<JobRow> jobs;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) jobs.push_back(ReadJob(s));
  if (rc != SQLITE_DONE) return Error("load jobs");
  return jobs;
}

StatusOr<JobRow> JobStore::LoadJob(const std::string& job_id) {
  const std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id=?";
  Stmt s(db_, sql.c_str());
  s.Bind(1, job_id);
  const int rc = s.Step();
  if (rc == SQLITE_ROW) return ReadJob(s);
  if (rc == SQLITE_DONE) return NotFoundError("no job " + job_id);
  return Error("load job " + job_id);
}

StatusOr<std::vector<WindowRow>> JobStore::LoadWindows(const std::string& job_id) {
  Stmt s(db_,
         "SELECT w.idx, w.task, w.done, (SELECT COUNT(*) FROM attempts a WHERE a.job_id=w.job_id "
         "AND a.idx=w.idx) FROM windows w WHERE w.job_id=? ORDER BY w.idx");
  s.Bind(1, job_id);
  std::vector<WindowRow> rows;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) {
    rows.push_back(
        {static_cast<int>(s.Int(0)), s.Text(1), s.Int(2) != 0, static_cast<int>(s.Int(3))});
  }
  if (rc != SQLITE_DONE) return Error("load windows of " + job_id);
  return rows;
}

StatusOr<std::vector<std::string>> JobStore::LoadResults(const std::string& job_id) {
  Stmt s(Prepared("SELECT idx, motion FROM results WHERE job_id=? ORDER BY idx"));
  s.Bind(1, job_id);
  std::vector<std::string> out;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) {
    if (s.Int(0) != static_cast<int64_t>(out.size())) {
      return DataLossError("job store " + path_ + ": job " + job_id +
                           " misses the result of window " + std::to_string(out.size()));
    }
    out.push_back(s.Text(1));
  }
  if (rc != SQLITE_DONE) return Error("load results of " + job_id);
  return out;
}

StatusOr<std::vector<AttemptRow>> JobStore::LoadAttempts(const std::string& job_id) {
  Stmt s(db_,
         "SELECT idx, attempt, worker, outcome, reason FROM attempts WHERE job_id=? "
         "ORDER BY idx, attempt");
  s.Bind(1, job_id);
  std::vector<AttemptRow> out;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) {
    out.push_back(
        {static_cast<int>(s.Int(0)), static_cast<int>(s.Int(1)), s.Text(2), s.Text(3), s.Text(4)});
  }
  if (rc != SQLITE_DONE) return Error("load attempts of " + job_id);
  return out;
}

// --- Retention and the numerics pin ---------------------------------------------------------

Status JobStore::EnsureIncrementalVacuum() {
  int64_t mode = 0;
  {
    Stmt s(db_, "PRAGMA auto_vacuum");
    if (!s.ok() || s.Step() != SQLITE_ROW) return Error("read auto_vacuum");
    mode = s.Int(0);
  }  // finalized here: VACUUM fails while any statement is in progress
  if (mode == kAutoVacuumIncremental) return OkStatus();
  // A store created before retention: one VACUUM makes the setting take effect (at open,
  // before the coordinator serves anyone).
  return Exec("VACUUM");
}

Status JobStore::DeleteJobs(const std::vector<std::string>& job_ids) {
  if (job_ids.empty()) return OkStatus();
  Transaction txn(this);
  LODGE_RETURN_IF_ERROR(txn.status());
  static constexpr const char* kDeletes[] = {
      "DELETE FROM results WHERE job_id=?",      "DELETE FROM attempts WHERE job_id=?",
      "DELETE FROM windows WHERE job_id=?",      "DELETE FROM global_windows WHERE job_id=?",
      "DELETE FROM job_numerics WHERE job_id=?", "DELETE FROM jobs WHERE id=?"};
  for (const std::string& id : job_ids) {
    for (const char* sql : kDeletes) {
      Stmt s(Prepared(sql));
      s.Bind(1, id);
      if (!s.ok() || s.Step() != SQLITE_DONE) return Error("delete job " + id);  // txn rolls back
    }
  }
  return txn.Commit();
}

StatusOr<int64_t> JobStore::IncrementalVacuum(int max_pages) {
  const std::string sql = "PRAGMA incremental_vacuum(" + std::to_string(max_pages) + ")";
  LODGE_RETURN_IF_ERROR(Exec(sql.c_str()));
  int64_t left = 0;
  {
    Stmt s(db_, "PRAGMA freelist_count");
    if (!s.ok() || s.Step() != SQLITE_ROW) return Error("read freelist_count");
    left = s.Int(0);
  }  // finalized: a checkpoint needs no statement of this connection running
  if (left == 0) LODGE_RETURN_IF_ERROR(Exec("PRAGMA wal_checkpoint(TRUNCATE)"));
  return left;
}

Status JobStore::RecordNumerics(const std::string& job_id, const std::string& numerics) {
  Stmt s(db_, "INSERT OR IGNORE INTO job_numerics(job_id, numerics) VALUES(?,?)");
  s.Bind(1, job_id).Bind(2, numerics);
  if (!s.ok() || s.Step() != SQLITE_DONE) return Error("record numerics of " + job_id);
  return OkStatus();
}

StatusOr<std::vector<std::string>> JobStore::LoadNumerics(const std::string& job_id) {
  Stmt s(db_, "SELECT numerics FROM job_numerics WHERE job_id=? ORDER BY numerics");
  s.Bind(1, job_id);
  std::vector<std::string> out;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) out.push_back(s.Text(0));
  if (rc != SQLITE_DONE) return Error("load numerics of " + job_id);
  return out;
}

// --- Global windows (--global-stage workers) ------------------------------------------------

Status JobStore::SaveGlobalTasks(const std::string& job_id, const std::vector<std::string>& tasks) {
  Transaction txn(this);
  LODGE_RETURN_IF_ERROR(txn.status());
  for (size_t g = 0; g < tasks.size(); ++g) {
    Stmt s(
        Prepared("INSERT OR IGNORE INTO global_windows(job_id, idx, task, done) VALUES(?,?,?,0)"));
    s.Bind(1, job_id).Bind(2, static_cast<int>(g)).BindBlob(3, tasks[g]);
    // txn rolls back
    if (!s.ok() || s.Step() != SQLITE_DONE) return Error("save global window of " + job_id);
  }
  return txn.Commit();
}

Status JobStore::SaveGlobalResult(const std::string& job_id, int g, int attempt,
                                  const std::string& motion, double compute_seconds,
                                  double now_unix) {
  Transaction txn(this);
  LODGE_RETURN_IF_ERROR(txn.status());
  Stmt w(Prepared("UPDATE global_windows SET done=1, motion=? WHERE job_id=? AND idx=?"));
  w.BindBlob(1, motion).Bind(2, job_id).Bind(3, g);
  if (!w.ok() || w.Step() != SQLITE_DONE) return Error("save global result of " + job_id);
  Stmt a(
      Prepared("UPDATE attempts SET outcome='ok', finished_unix=?, compute_seconds=? "
               "WHERE job_id=? AND idx=? AND attempt=?"));
  a.Bind(1, now_unix)
      .Bind(2, compute_seconds)
      .Bind(3, job_id)
      .Bind(4, GlobalAttemptIdx(g))
      .Bind(5, attempt);
  if (!a.ok() || a.Step() != SQLITE_DONE) return Error("save global result of " + job_id);
  return txn.Commit();
}

StatusOr<std::vector<GlobalWindowRow>> JobStore::LoadGlobalWindows(const std::string& job_id) {
  Stmt s(db_,
         "SELECT w.idx, w.task, w.done, "
         "(SELECT COUNT(*) FROM attempts a WHERE a.job_id=w.job_id AND a.idx=-1-w.idx), "
         "(SELECT COUNT(*) FROM attempts a WHERE a.job_id=w.job_id AND a.idx=-1-w.idx "
         "AND a.outcome IN ('failed', 'timeout', 'lost')) "
         "FROM global_windows w WHERE w.job_id=? ORDER BY w.idx");
  s.Bind(1, job_id);
  std::vector<GlobalWindowRow> rows;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) {
    rows.push_back({static_cast<int>(s.Int(0)), s.Text(1), s.Int(2) != 0,
                    static_cast<int>(s.Int(3)), static_cast<int>(s.Int(4))});
  }
  if (rc != SQLITE_DONE) return Error("load global windows of " + job_id);
  return rows;
}

StatusOr<std::vector<std::string>> JobStore::LoadGlobalResults(const std::string& job_id) {
  Stmt s(db_, "SELECT idx, done, motion FROM global_windows WHERE job_id=? ORDER BY idx");
  s.Bind(1, job_id);
  std::vector<std::string> out;
  int rc;
  while ((rc = s.Step()) == SQLITE_ROW) {
    if (s.Int(0) != static_cast<int64_t>(out.size()) || s.Int(1) == 0) {
      return DataLossError("job store " + path_ + ": job " + job_id +
                           " misses the result of global window " + std::to_string(out.size()));
    }
    out.push_back(s.Text(2));
  }
  if (rc != SQLITE_DONE) return Error("load global results of " + job_id);
  return out;
}

}  // namespace lodge::coordinator
