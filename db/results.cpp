// Design: the database is the product, read by people in the sqlite3 shell and pandas, so
// names are plain, metrics are rows (one per name, NULL when undefined) and each study has a
// view that pivots them into columns. A file is recognised by application_id and refused
// unless its user_version is ours; a schema change bumps kSchemaVersion and adds a
// migration step from the previous version here.
#include "db/results.h"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <charconv>
#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include "db/json.h"
#include "db/sqlite.h"
#include "engine/sha256.h"

namespace cyclo {

namespace {

constexpr int kApplicationId = 0x6379636c;  // "cycl", shown by `file` and `PRAGMA application_id`

constexpr const char* kSchemaSql = R"sql(
CREATE TABLE studies (
  name TEXT PRIMARY KEY,
  description TEXT NOT NULL,
  yaml_text TEXT NOT NULL,
  sets_json TEXT NOT NULL,
  case_text TEXT NOT NULL,
  definition_sha256 TEXT NOT NULL,
  swept_json TEXT NOT NULL,
  metrics_json TEXT NOT NULL,
  created TEXT NOT NULL
);
CREATE TABLE provenance (
  id TEXT PRIMARY KEY,
  version TEXT NOT NULL,
  git_commit TEXT NOT NULL,
  git_dirty INTEGER NOT NULL,
  compiler TEXT NOT NULL,
  flags TEXT NOT NULL,
  build_type TEXT NOT NULL,
  eigen TEXT NOT NULL,
  sqlite TEXT NOT NULL,
  yaml_cpp TEXT NOT NULL,
  host TEXT NOT NULL,
  threads INTEGER NOT NULL
);
CREATE TABLE jobs (
  id TEXT PRIMARY KEY,
  case_json TEXT NOT NULL,
  status TEXT NOT NULL CHECK (status IN ('pending', 'done', 'diverged', 'failed')),
  failure_reason TEXT,
  end_time REAL,
  started TEXT,
  finished TEXT,
  wall_time REAL,
  host TEXT,
  thread INTEGER,
  series_sha256 TEXT,
  provenance_id TEXT REFERENCES provenance (id)
);
CREATE TABLE study_jobs (
  study TEXT NOT NULL REFERENCES studies (name) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  job TEXT NOT NULL REFERENCES jobs (id),
  PRIMARY KEY (study, idx)
) WITHOUT ROWID;
CREATE INDEX study_jobs_job ON study_jobs (job);
CREATE TABLE parameters (
  job TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  key TEXT NOT NULL,
  value,
  PRIMARY KEY (job, key)
) WITHOUT ROWID;
CREATE TABLE metrics (
  job TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  name TEXT NOT NULL,
  value REAL,
  PRIMARY KEY (job, name)
) WITHOUT ROWID;
CREATE TABLE timeseries (
  job TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  every INTEGER NOT NULL,
  columns_json TEXT NOT NULL,
  data BLOB NOT NULL
);
)sql";

constexpr const char* kStatusNames[] = {"pending", "done", "diverged", "failed"};

JobStatus parse_status(const std::string& name) {
  for (size_t i = 0; i < std::size(kStatusNames); ++i)
    if (name == kStatusNames[i]) return static_cast<JobStatus>(i);
  throw sql::Error("unknown job status '" + name + "' in the database");
}

long long pragma(sql::Connection& db, const char* name) {
  auto q = db.prepare(fmt::format("PRAGMA {}", name));
  q.step();
  return q.integer(0);
}

bool is_empty(sql::Connection& db) {
  auto q = db.prepare("SELECT count(*) FROM sqlite_schema");
  q.step();
  return q.integer(0) == 0 && pragma(db, "user_version") == 0;
}

// Refuses anything but an empty database or one of ours at our schema version; returns
// whether it is empty. Reads only, so a refused file is left as it was.
bool check_file(sql::Connection& db) {
  const std::string& path = db.path();
  // One snapshot: another process creating the file commits between two reads otherwise,
  // and its tables would then seem to lack its application_id.
  sql::Transaction snapshot(db, sql::Transaction::read);
  long long app = 0;
  try {
    app = pragma(db, "application_id");
  } catch (const sql::Error&) {
    const int code = sqlite3_extended_errcode(db.handle());
    if (((code & 0xff) == SQLITE_READONLY || (code & 0xff) == SQLITE_CANTOPEN) &&
        !sql::directory_writable(path))
      throw sql::Error(fmt::format(
          "{0}: cannot read it in a read-only directory ({1}): SQLite needs to create "
          "{0}-shm there. Open it once where the directory is writable.",
          path, sqlite3_errmsg(db.handle())));
    throw sql::Error(fmt::format(
        "{}: not a SQLite database, or a damaged one ({}); it was left unchanged. Name a "
        "cyclo results database, or a new file to create one.",
        path, sqlite3_errmsg(db.handle())));
  }
  if (app == 0 && is_empty(db)) return true;
  if (app != kApplicationId)
    throw sql::Error(fmt::format(
        "{}: a SQLite database, but not a cyclo results database (application_id {}); it "
        "was left unchanged. Name a cyclo results database, or a new file to create one.",
        path, app));
  const long long version = pragma(db, "user_version");
  if (version != kSchemaVersion)
    throw sql::Error(fmt::format(
        "{}: results schema version {}, but this cyclo reads version {}. Read it with the "
        "cyclo that wrote it (e.g. its `cyclo export`), or write to a new database file.",
        path, version, kSchemaVersion));
  return false;
}

// Two connections switching one new file to WAL at once both hold a shared lock and want
// the exclusive one: SQLite fails one of them at once instead of waiting (its busy handler
// would deadlock), so that one waits here and tries again.
void enable_wal(sql::Connection& db) {
  using namespace std::chrono_literals;
  for (auto waited = 0ms;; waited += 10ms) {
    try {
      db.exec("PRAGMA journal_mode = WAL");
      return;
    } catch (const sql::Error&) {
      if ((sqlite3_extended_errcode(db.handle()) & 0xff) != SQLITE_BUSY ||
          waited.count() >= sql::Connection::kBusyTimeoutMs)
        throw;
    }
    std::this_thread::sleep_for(10ms);
  }
}

void create_schema(sql::Connection& db) {
  sql::Transaction t(db);
  if (!is_empty(db)) return;  // another process created it since we looked
  db.exec(kSchemaSql);
  db.exec(fmt::format("PRAGMA application_id = {}; PRAGMA user_version = {}", kApplicationId,
                      kSchemaVersion));
  t.commit();
}

// `a` followed by the names of `b` that it lacks.
std::vector<std::string> union_of(std::vector<std::string> a, const std::vector<std::string>& b) {
  for (const auto& name : b)
    if (std::find(a.begin(), a.end(), name) == a.end()) a.push_back(name);
  return a;
}

// A JSON number as a SQL number, exactly (SQLite's own parser may miss by an ulp).
void bind_json_number(sql::Statement& q, int i, std::string_view json) {
  const char* end = json.data() + json.size();
  long long n = 0;
  if (auto r = std::from_chars(json.data(), end, n); r.ec == std::errc() && r.ptr == end) {
    q.bind(i, n);
    return;
  }
  double x = 0;
  if (auto r = std::from_chars(json.data(), end, x); r.ec == std::errc() && r.ptr == end) {
    q.bind(i, x);
    return;
  }
  q.bind_null(i);
}

std::string provenance_id(const Provenance& p) {
  Sha256 h;
  for (const std::string* s : {&p.version, &p.commit, &p.compiler, &p.flags, &p.build_type,
                               &p.eigen, &p.sqlite, &p.yaml_cpp, &p.host})
    h.update(fmt::format("{}:{};", s->size(), *s));
  h.update(fmt::format("{};{}", p.dirty, p.threads));
  return h.hex().substr(0, 16);
}

std::string view_sql(const std::string& study, const std::vector<std::string>& swept,
                     const std::vector<std::string>& metrics) {
  std::set<std::string> names = {"idx", "job", "status"};  // lower case, as SQL compares them
  std::string columns = "sj.idx AS idx, sj.job AS job, j.status AS status";
  auto add = [&](const char* table, const char* key, const std::string& name,
                 const std::string& column) {
    std::string lower = column;
    for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (!names.insert(lower).second)
      throw sql::Error(
          fmt::format("study '{}': two columns of its view would be named '{}'", study, column));
    columns += fmt::format(",\n  (SELECT value FROM {} WHERE job = sj.job AND {} = {}) AS {}",
                           table, key, sql::quote_literal(name), sql::quote_identifier(column));
  };
  for (const auto& key : swept) add("parameters", "key", key, parameter_column(key));
  for (const auto& name : metrics) add("metrics", "name", name, name);
  return fmt::format(
      "CREATE VIEW {} AS SELECT\n  {}\nFROM study_jobs sj JOIN jobs j ON j.id = sj.job\n"
      "WHERE sj.study = {}",
      sql::quote_identifier(study_view_name(study)), columns, sql::quote_literal(study));
}

// The CREATE statement of a table or view, "" when there is none.
std::string stored_sql(sql::Connection& db, const std::string& name) {
  auto q = db.prepare("SELECT sql FROM sqlite_schema WHERE name = ?");
  q.bind(1, name);
  return q.step() ? q.text(0) : "";
}

// The statements of store(), prepared once: a store is ~30 of them in one transaction.
struct StoreStatements {
  explicit StoreStatements(sql::Connection& db)
      : provenance(db.prepare(
            "INSERT OR IGNORE INTO provenance VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)")),
        job(db.prepare(
            "UPDATE jobs SET status = ?2, failure_reason = ?3, end_time = ?4, started = ?5, "
            "finished = ?6, wall_time = ?7, host = ?8, thread = ?9, series_sha256 = ?10, "
            "provenance_id = ?11 WHERE id = ?1")),
        clear_metrics(db.prepare("DELETE FROM metrics WHERE job = ?")),
        metric(db.prepare("INSERT INTO metrics VALUES (?, ?, ?)")),
        clear_series(db.prepare("DELETE FROM timeseries WHERE job = ?")),
        series(db.prepare("INSERT INTO timeseries VALUES (?, ?, ?, ?)")) {}
  sql::Statement provenance, job, clear_metrics, metric, clear_series, series;
};

// `path`, unless it names a directory (SQLite would say only "disk I/O error").
const std::string& database_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw sql::Error(
        fmt::format("{} is a directory, expected a results database file", path));
  return path;
}

}  // namespace

struct ResultsDb::Impl {
  Impl(const std::string& path, sql::Open mode) : db(path, mode) {}
  sql::Connection db;
  std::optional<StoreStatements> store;  // prepared at the first store()
};

const char* status_name(JobStatus s) {
  return kStatusNames[static_cast<size_t>(s)];
}

std::string study_view_name(const std::string& study) {
  return "v_" + study;
}

std::string parameter_column(const std::string& key) {
  std::string column = key;
  std::replace(column.begin(), column.end(), '.', '_');
  return column;
}

ResultsDb::ResultsDb(const std::string& path, sql::Open mode)
    : impl_(std::make_unique<Impl>(database_file(path), mode)) {
  sql::Connection& db = impl_->db;
  const bool empty = check_file(db);
  // An empty file is a new database to a writer; to a reader it holds nothing yet.
  if (empty && mode != sql::Open::create && mode != sql::Open::memory)
    throw sql::Error(fmt::format(
        "{0}: an empty database, it holds no results yet (`cyclo run STUDY --db {0}` stores "
        "some)",
        path));
  // WAL: readers never block the writer nor see half a job; NORMAL: a commit survives a
  // crash of the process (only a power cut may lose the last ones), at no fsync per job.
  if (mode != sql::Open::read_only) {
    enable_wal(db);
    db.exec("PRAGMA synchronous = NORMAL");
  }
  db.exec("PRAGMA foreign_keys = ON");
  if (empty) create_schema(db);
}

ResultsDb::ResultsDb(const std::string& path, bool create)
    : ResultsDb(path, create ? sql::Open::create : sql::Open::read_write) {}

ResultsDb::~ResultsDb() = default;

const std::string& ResultsDb::path() const {
  return impl_->db.path();
}
sql::Connection& ResultsDb::connection() {
  return impl_->db;
}

std::optional<StudyRecord> ResultsDb::study(const std::string& name) {
  sql::Connection& db = impl_->db;
  auto q = db.prepare(
      "SELECT description, yaml_text, sets_json, case_text, definition_sha256, swept_json, "
      "metrics_json FROM studies WHERE name = ?");
  q.bind(1, name);
  if (!q.step()) return std::nullopt;
  return StudyRecord{name,
                     q.text(0),
                     q.text(1),
                     q.text(2),
                     q.text(3),
                     q.text(4),
                     json_strings(db, q.text(5)),
                     json_strings(db, q.text(6))};
}

std::vector<std::string> ResultsDb::study_names() {
  auto q = impl_->db.prepare("SELECT name FROM studies ORDER BY name");
  std::vector<std::string> names;
  while (q.step()) names.push_back(q.text(0));
  return names;
}

void ResultsDb::put_study(const StudyRecord& s, const std::vector<StudyJob>& jobs, bool replace) {
  sql::Connection& db = impl_->db;
  sql::Transaction t(db);
  std::vector<std::string> metrics = s.metrics;
  if (auto stored = study(s.name)) {
    if (stored->definition_sha256 != s.definition_sha256 && !replace)
      throw sql::Error(fmt::format(
          "{}: study '{}' is stored with another definition: replace it, or give the study "
          "a new name",
          db.path(), s.name));
    if (replace)
      db.prepare("DELETE FROM study_jobs WHERE study = ?").bind(1, s.name).run();
    else
      metrics = union_of(stored->metrics, s.metrics);
  }
  db.prepare(
        "INSERT INTO studies VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, "
        "strftime('%Y-%m-%dT%H:%M:%SZ', 'now')) ON CONFLICT (name) DO UPDATE SET "
        "description = ?2, yaml_text = ?3, sets_json = ?4, case_text = ?5, "
        "definition_sha256 = ?6, swept_json = ?7, metrics_json = ?8")
      .bind(1, s.name)
      .bind(2, s.description)
      .bind(3, s.yaml_text)
      .bind(4, s.sets_json)
      .bind(5, s.case_text)
      .bind(6, s.definition_sha256)
      .bind(7, json_array(s.swept))
      .bind(8, json_array(metrics))
      .run();

  auto job =
      db.prepare("INSERT OR IGNORE INTO jobs (id, case_json, status) VALUES (?, ?, 'pending')");
  // A number binds exactly; any other JSON value through SQLite ("rk4" -> rk4, null -> NULL).
  auto parameter = db.prepare(
      "INSERT OR IGNORE INTO parameters VALUES (?1, ?2, coalesce(?3, json_extract(?4, '$')))");
  auto link = db.prepare(
      "INSERT INTO study_jobs VALUES (?, ?, ?) ON CONFLICT (study, idx) DO UPDATE SET job = "
      "excluded.job");
  for (const StudyJob& j : jobs) {
    job.bind(1, j.id).bind(2, j.case_json).run();
    for (const auto& [key, json] : j.parameters) {
      bind_json_number(parameter, 3, json);
      parameter.bind(1, j.id).bind(2, key).bind(4, json).run();
    }
    link.bind(1, s.name).bind(2, j.index).bind(3, j.id).run();
  }
  refresh_view(s.name);
  t.commit();
}

std::map<std::string, JobState> ResultsDb::job_states(const std::vector<std::string>& ids) {
  sql::Connection& db = impl_->db;
  sql::Transaction snapshot(db, sql::Transaction::read);
  auto q = db.prepare(
      "SELECT j.status, p.git_commit, t.every, t.columns_json FROM jobs j "
      "LEFT JOIN provenance p ON p.id = j.provenance_id LEFT JOIN timeseries t ON t.job = j.id "
      "WHERE j.id = ?");
  std::map<std::string, JobState> states;
  for (const auto& id : ids) {
    q.bind(1, id);
    if (q.step()) {
      JobState& s = states[id];
      s.status = parse_status(q.text(0));
      s.commit = q.text(1);
      if (!q.is_null(2)) {
        s.series_every = static_cast<int>(q.integer(2));
        s.series_columns = json_strings(db, q.text(3));
      }
    }
    q.reset();
  }
  return states;
}

bool ResultsDb::store(const JobResult& r, const Provenance& p) {
  assert(r.status != JobStatus::pending);
  assert(r.columns.empty() || r.rows.size() % r.columns.size() == 0);
  sql::Connection& db = impl_->db;
  if (!impl_->store) impl_->store.emplace(db);
  StoreStatements& q = *impl_->store;
  sql::Transaction t(db);

  if (r.series_only) {
    auto same = db.prepare(
        "SELECT COUNT(*) FROM jobs WHERE id = ?1 AND status = ?2 AND series_sha256 IS ?3");
    same.bind(1, r.id).bind(2, status_name(r.status)).bind_text_or_null(3, r.series_sha256);
    same.step();
    if (same.integer(0) != 1) return false;
    q.clear_series.bind(1, r.id).run();
    if (!r.columns.empty())
      q.series.bind(1, r.id).bind(2, r.every).bind(3, json_array(r.columns)).bind(4, r.rows).run();
    t.commit();
    return true;
  }

  const std::string prov = provenance_id(p);
  q.provenance.bind(1, prov).bind(2, p.version).bind(3, p.commit).bind(4, p.dirty ? 1 : 0);
  q.provenance.bind(5, p.compiler).bind(6, p.flags).bind(7, p.build_type).bind(8, p.eigen);
  q.provenance.bind(9, p.sqlite).bind(10, p.yaml_cpp).bind(11, p.host).bind(12, p.threads).run();

  q.job.bind(1, r.id).bind(2, status_name(r.status)).bind_text_or_null(3, r.failure_reason);
  q.job.bind(4, r.end_time).bind_text_or_null(5, r.started).bind_text_or_null(6, r.finished);
  q.job.bind(7, r.wall_time).bind(8, r.host).bind(9, r.thread);
  q.job.bind_text_or_null(10, r.series_sha256).bind(11, prov).run();
  if (db.changes() != 1)
    throw sql::Error(
        fmt::format("{}: job {} is not in the database (put_study links it)", db.path(), r.id));

  q.clear_metrics.bind(1, r.id).run();
  for (const auto& [name, value] : r.metrics)
    q.metric.bind(1, r.id).bind(2, name).bind(3, value).run();
  q.clear_series.bind(1, r.id).run();
  if (!r.columns.empty())
    q.series.bind(1, r.id).bind(2, r.every).bind(3, json_array(r.columns)).bind(4, r.rows).run();
  t.commit();
  return true;
}

void ResultsDb::add_metrics(const std::string& study, const std::vector<std::string>& names) {
  const std::optional<StudyRecord> s = this->study(study);
  if (!s) throw sql::Error(fmt::format("{}: no study '{}'", path(), study));
  const std::vector<std::string> all = union_of(s->metrics, names);
  if (all.size() > s->metrics.size())
    impl_->db.prepare("UPDATE studies SET metrics_json = ? WHERE name = ?")
        .bind(1, json_array(all))
        .bind(2, study)
        .run();
  refresh_view(study);
}

void ResultsDb::refresh_view(const std::string& study) {
  const std::optional<StudyRecord> s = this->study(study);
  if (!s) throw sql::Error(fmt::format("{}: no study '{}'", path(), study));
  const std::string sql = view_sql(study, s->swept, s->metrics);
  if (stored_sql(impl_->db, study_view_name(study)) == sql) return;  // readers keep their plans
  impl_->db.exec("DROP VIEW IF EXISTS " + sql::quote_identifier(study_view_name(study)));
  impl_->db.exec(sql);
}

}  // namespace cyclo
