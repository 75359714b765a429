// Design: the database is the product, read by people, so names are plain; a job's metrics
// are one wide row (a column per metric definition, added by ALTER TABLE when a cyclo
// with a new metric or a new version of one first writes), and each study has a view
// that joins its links, jobs, parameters and metric row. A file is recognised by
// application_id and user_version; schema 1 (cyclo 0.1.0) is migrated by
// migrate_from_1, which copies every row into the new tables in one transaction and
// checks the counts.
#include "db/schema.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <set>
#include <thread>
#include <tuple>

#include "db/json.h"
#include "db/sqlite.h"
#include "db/statistics_view.h"

namespace cyclo {

namespace {

constexpr int kApplicationId = 0x6379636c;  // "cycl", shown by `file` and `PRAGMA application_id`

constexpr const char* kSchemaSql = R"sql(
CREATE TABLE provenance (
  id INTEGER PRIMARY KEY,
  fingerprint TEXT NOT NULL UNIQUE,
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
CREATE TABLE series_fingerprints (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  algorithm TEXT NOT NULL,
  covers TEXT NOT NULL
);
CREATE TABLE metric_definitions (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL,
  version INTEGER NOT NULL,
  column_name TEXT NOT NULL UNIQUE,
  label TEXT NOT NULL,
  unit TEXT NOT NULL,
  meaning TEXT NOT NULL,
  UNIQUE (name, version)
);
CREATE TABLE metric_sets (
  id INTEGER PRIMARY KEY,
  definitions TEXT NOT NULL UNIQUE
);
CREATE TABLE cases (
  id INTEGER PRIMARY KEY,
  case_json TEXT NOT NULL UNIQUE
);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  hash TEXT NOT NULL UNIQUE,
  base INTEGER REFERENCES cases (id),
  case_diff TEXT NOT NULL,
  status TEXT NOT NULL CHECK (status IN ('pending', 'done', 'diverged', 'failed')),
  failure_reason TEXT,
  end_time REAL,
  started TEXT,
  finished TEXT,
  wall_time REAL,
  thread INTEGER,
  series_fingerprint TEXT,
  fingerprint INTEGER REFERENCES series_fingerprints (id),
  metric_set INTEGER REFERENCES metric_sets (id),
  series_refused TEXT,
  provenance INTEGER REFERENCES provenance (id),
  revision INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE studies (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  description TEXT NOT NULL,
  yaml_text TEXT NOT NULL,
  sets_json TEXT NOT NULL,
  case_text TEXT NOT NULL,
  definition_sha256 TEXT NOT NULL,
  swept_json TEXT NOT NULL,
  base INTEGER REFERENCES cases (id),
  created TEXT NOT NULL
);
CREATE TABLE study_jobs (
  study INTEGER NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  job INTEGER NOT NULL REFERENCES jobs (id),
  p0, p1, p2, p3, p4, p5, p6, p7,
  PRIMARY KEY (study, idx)
) WITHOUT ROWID;
CREATE INDEX study_jobs_job ON study_jobs (job);
CREATE TABLE timeseries (
  job INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  every INTEGER NOT NULL,
  columns_json TEXT NOT NULL,
  data BLOB NOT NULL
);
CREATE TABLE claims (
  job INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  host TEXT NOT NULL,
  pid INTEGER NOT NULL,
  since TEXT NOT NULL,
  heartbeat REAL NOT NULL
);
)sql";

// The series fingerprint of cyclo 0.1.0, which schema-1 databases hold.
const FingerprintMethod kSchema1Fingerprint{
    "sha256-rows-1", "SHA-256",
    "every value of every recorded row of every step (all channels, float64 little-endian)"};

long long pragma(sql::Connection& db, const char* name) {
  auto q = db.prepare(fmt::format("PRAGMA {}", name));
  q.step();
  return q.integer(0);
}

long long count(sql::Connection& db, const std::string& table) {
  auto q = db.prepare("SELECT count(*) FROM " + table);
  q.step();
  return q.integer(0);
}

bool is_empty(sql::Connection& db) {
  auto q = db.prepare("SELECT count(*) FROM sqlite_schema");
  q.step();
  return q.integer(0) == 0 && pragma(db, "user_version") == 0;
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string ids_json(const std::vector<long long>& ids) {
  std::string out = "[";
  for (long long id : ids) out += (out.size() > 1 ? "," : "") + std::to_string(id);
  return out + "]";
}

std::vector<long long> parse_ids(const std::string& json) {
  std::vector<long long> ids;
  long long v = 0;
  bool in = false;
  for (char ch : json) {
    if (ch >= '0' && ch <= '9') {
      v = v * 10 + (ch - '0'), in = true;
    } else if (in) {
      ids.push_back(v), v = 0, in = false;
    }
  }
  return ids;
}

}  // namespace

std::string stored_sql(sql::Connection& db, const std::string& name) {
  auto q = db.prepare("SELECT sql FROM sqlite_schema WHERE name = ?");
  q.bind(1, name);
  return q.step() ? q.text(0) : "";
}

std::string host_of_this_process() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

FileKind inspect_file(sql::Connection& db) {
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
  if (app == 0 && is_empty(db)) return FileKind::empty;
  if (app != kApplicationId)
    throw sql::Error(fmt::format(
        "{}: a SQLite database, but not a cyclo results database (application_id {}); it "
        "was left unchanged. Name a cyclo results database, or a new file to create one.",
        path, app));
  const long long version = pragma(db, "user_version");
  if (version == 1) return FileKind::schema1;
  if (version != kSchemaVersion)
    throw sql::Error(fmt::format(
        "{}: results schema version {}, but this cyclo reads versions 1 and {}. Read it with "
        "the cyclo that wrote it (e.g. its `cyclo export`), or write to a new database file.",
        path, version, kSchemaVersion));
  return FileKind::current;
}

void check_integrity(sql::Connection& db) {
  std::string problems;
  try {
    auto q = db.prepare("PRAGMA quick_check");
    int n = 0;
    while (q.step()) {
      const std::string line = q.text(0);
      if (line == "ok") return;
      if (n++ < 3) problems += "\n  " + line;
    }
  } catch (const sql::Error& e) {  // so damaged that the check itself cannot read it
    problems = std::string("\n  ") + e.what();
  }
  throw sql::Error(fmt::format(
      "{0}: the database is damaged (PRAGMA quick_check:{1}); nothing was written into it. "
      "Recover what it holds into a new file with `sqlite3 {0} .recover | sqlite3 new.db`, "
      "or write to another database.",
      db.path(), problems));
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

void copy_database(sql::Connection& from, sql::Connection& to) {
  sqlite3_backup* b = sqlite3_backup_init(to.handle(), "main", from.handle(), "main");
  if (!b) to.fail("cannot copy " + from.path());
  const int rc = sqlite3_backup_step(b, -1);
  sqlite3_backup_finish(b);
  if (rc != SQLITE_DONE) from.fail("cannot read it to copy it");
}

// ---- Schema -------------------------------------------------------------------------------

void Schema::create() {
  sql::Transaction t(db_);
  if (!is_empty(db_)) return;  // another process created it since we looked
  db_.exec(kSchemaSql);
  db_.exec(fmt::format("PRAGMA application_id = {}; PRAGMA user_version = {}", kApplicationId,
                       kSchemaVersion));
  t.commit();
}

void Schema::load_definitions() {
  definitions_.clear();
  sets_.clear();
  auto q = db_.prepare("SELECT id, name, version, column_name FROM metric_definitions");
  while (q.step())
    definitions_[q.integer(0)] = {q.integer(0), q.text(1), static_cast<int>(q.integer(2)), q.text(3)};
  auto s = db_.prepare("SELECT id, definitions FROM metric_sets");
  while (s.step()) sets_[s.integer(0)] = parse_ids(s.text(1));
}

const Schema::Definition* Schema::definition(const std::string& name, int version) {
  for (const auto& [id, d] : definitions_)
    if (d.name == name && d.version == version) return &d;
  return nullptr;
}

long long Schema::ensure_definition(const MetricDefinitionRecord& d) {
  if (const Definition* known = definition(d.name, d.version)) return known->id;
  // In the jobs table, apart from its own columns by the m_ prefix.
  std::string column =
      d.version == 1 ? "m_" + d.name : fmt::format("m_{}_v{}", d.name, d.version);
  db_.prepare(
         "INSERT INTO metric_definitions (name, version, column_name, label, unit, meaning) "
         "VALUES (?, ?, ?, ?, ?, ?)")
      .bind(1, d.name)
      .bind(2, d.version)
      .bind(3, column)
      .bind(4, d.label)
      .bind(5, d.unit)
      .bind(6, d.meaning)
      .run();
  const long long id = sqlite3_last_insert_rowid(db_.handle());
  db_.exec(fmt::format("ALTER TABLE jobs ADD COLUMN {} REAL", sql::quote_identifier(column)));
  definitions_[id] = {id, d.name, d.version, column};
  return id;
}

long long Schema::ensure_fingerprint(const FingerprintMethod& f) {
  db_.prepare("INSERT OR IGNORE INTO series_fingerprints (name, algorithm, covers) VALUES (?, ?, ?)")
      .bind(1, f.name)
      .bind(2, f.algorithm)
      .bind(3, f.covers)
      .run();
  auto q = db_.prepare("SELECT id FROM series_fingerprints WHERE name = ?");
  q.bind(1, f.name).step();
  return q.integer(0);
}

long long Schema::find_set(const std::string& definitions_json, bool insert) {
  for (const auto& [id, defs] : sets_)
    if (ids_json(defs) == definitions_json) return id;
  if (!insert) return -1;
  db_.prepare("INSERT INTO metric_sets (definitions) VALUES (?)").bind(1, definitions_json).run();
  const long long id = sqlite3_last_insert_rowid(db_.handle());
  sets_[id] = parse_ids(definitions_json);
  return id;
}

void Schema::load(const WriterDefinitions& writer) {
  load_definitions();
  writer_metrics_.clear();
  bool all = !writer.metrics.empty();
  for (const MetricDefinitionRecord& d : writer.metrics) {
    if (const Definition* known = definition(d.name, d.version))
      writer_metrics_.push_back(known->id);
    else
      all = false;
  }
  set_ = all ? find_set(ids_json(writer_metrics_), false) : -1;
  auto q = db_.prepare("SELECT id FROM series_fingerprints WHERE name = ?");
  q.bind(1, writer.fingerprint.name);
  fingerprint_ = q.step() ? q.integer(0) : -1;
}

void Schema::register_writer(const WriterDefinitions& writer) {
  load(writer);
  if (set_ >= 0 && fingerprint_ >= 0) return;  // nothing to write
  sql::Transaction t(db_);
  register_in_transaction(writer);
  t.commit();
}

void Schema::register_in_transaction(const WriterDefinitions& writer) {
  load_definitions();  // another process may have registered since
  writer_metrics_.clear();
  for (const MetricDefinitionRecord& d : writer.metrics)
    writer_metrics_.push_back(ensure_definition(d));
  const size_t sets_before = sets_.size();
  set_ = find_set(ids_json(writer_metrics_), true);
  fingerprint_ = ensure_fingerprint(writer.fingerprint);
  // A writer with other definitions than the views show: they show its metrics now.
  if (sets_.size() != sets_before) refresh_all_views();
}

long long Schema::metric_set_of(const std::vector<MetricValue>& metrics) {
  std::vector<long long> ids;
  for (const MetricValue& m : metrics) {
    const Definition* d = definition(m.name, m.version);
    if (!d)
      throw sql::Error(fmt::format("{}: metric {} (definition {}) is not registered", db_.path(),
                                   m.name, m.version));
    ids.push_back(d->id);
  }
  return find_set(ids_json(ids), true);
}

std::vector<const Schema::Definition*> Schema::metric_set_definitions(long long set) {
  std::vector<const Definition*> out;
  auto it = sets_.find(set);
  if (it == sets_.end()) return out;
  for (long long id : it->second)
    if (auto d = definitions_.find(id); d != definitions_.end()) out.push_back(&d->second);
  return out;
}

void Schema::write_metrics(long long job, const std::vector<MetricValue>& metrics) {
  // Every metric column of the job: the result's values, NULL for the others (values of
  // other definitions belong to another result).
  std::map<std::string, const MetricValue*> value_of;
  for (const MetricValue& m : metrics) value_of[definition(m.name, m.version)->column] = &m;
  std::string set;
  std::vector<std::optional<double>> values;
  for (const auto& [id, d] : definitions_) {
    set += (set.empty() ? "" : ", ") + sql::quote_identifier(d.column) + " = ?";
    auto it = value_of.find(d.column);
    values.push_back(it == value_of.end() ? std::nullopt : it->second->value);
  }
  if (set.empty()) return;
  auto q = db_.prepare(fmt::format("UPDATE jobs SET {} WHERE id = ?", set));
  for (size_t i = 0; i < values.size(); ++i) q.bind(static_cast<int>(i) + 1, values[i]);
  q.bind(static_cast<int>(values.size()) + 1, job).run();
}

bool Schema::write_series(long long job, const JobResult& r, bool only_if_serving) {
  auto q = db_.prepare("SELECT every, columns_json FROM timeseries WHERE job = ?");
  q.bind(1, job);
  const bool stored_any = q.step();
  if (stored_any && only_if_serving) {
    if (r.columns.empty()) return false;
    const long long every = q.integer(0);
    const std::vector<std::string> stored = json_strings(q.text(1));
    if (every == r.every && stored == r.columns) return false;  // the same series
    const bool finer = r.every > 0 && every % r.every == 0;
    const bool all = std::all_of(stored.begin(), stored.end(), [&](const std::string& c) {
      return std::find(r.columns.begin(), r.columns.end(), c) != r.columns.end();
    });
    if (!finer || !all) return false;
  }
  q.reset();
  if (stored_any) db_.prepare("DELETE FROM timeseries WHERE job = ?").bind(1, job).run();
  if (r.columns.empty()) return stored_any;
  const long long bytes = static_cast<long long>(r.rows.size() * sizeof(double));
  const long long limit = sqlite3_limit(db_.handle(), SQLITE_LIMIT_LENGTH, -1);
  if (bytes > limit) {
    db_.prepare("UPDATE jobs SET series_refused = ? WHERE id = ?")
        .bind(1, fmt::format("its time series ({} rows of {} channels, every {} steps) is {} "
                             "bytes, over SQLite's limit of {} bytes for one value; store fewer "
                             "channels or a larger every",
                             r.rows.size() / r.columns.size(), r.columns.size(), r.every, bytes,
                             limit))
        .bind(2, job)
        .run();
    return true;
  }
  db_.prepare("INSERT INTO timeseries VALUES (?, ?, ?, ?)")
      .bind(1, job)
      .bind(2, r.every)
      .bind(3, json_array(r.columns))
      .bind(4, r.rows)
      .run();
  return true;
}

void Schema::refresh_view(long long study) {
  auto s = db_.prepare("SELECT name, swept_json FROM studies WHERE id = ?");
  s.bind(1, study);
  if (!s.step()) throw sql::Error(fmt::format("{}: no study with id {}", db_.path(), study));
  const std::string name = s.text(0);
  const std::vector<std::string> swept = json_strings(s.text(1));
  s.reset();
  std::set<std::string> names = {"idx", "job", "status", "stale_metrics"};  // as SQL compares
  std::string columns = "sj.idx AS idx, j.hash AS job, j.status AS status";
  auto add = [&](const std::string& column, const std::string& expression) {
    if (!names.insert(lower(column)).second)
      throw sql::Error(
          fmt::format("study '{}': two columns of its view would be named '{}'", name, column));
    columns += fmt::format(",\n  {} AS {}", expression, sql::quote_identifier(column));
  };
  ensure_swept_columns(swept.size());
  for (size_t k = 0; k < swept.size(); ++k) add(parameter_column(swept[k]), fmt::format("sj.p{}", k));
  // The writer's metrics, else the newest definition of every metric the file knows.
  std::vector<const Definition*> shown;
  if (!writer_metrics_.empty()) {
    for (long long id : writer_metrics_) shown.push_back(&definitions_.at(id));
  } else {
    std::map<std::string, const Definition*> newest;
    for (const auto& [id, d] : definitions_)
      if (!newest.count(d.name) || newest[d.name]->version < d.version) newest[d.name] = &d;
    for (const auto& [id, d] : definitions_)
      if (newest[d.name] == &d) shown.push_back(&d);
  }
  for (const Definition* d : shown) add(d->name, "j." + sql::quote_identifier(d->column));
  const std::string stale =
      set_ >= 0 ? fmt::format("(j.metric_set IS NOT {} AND j.status IN ('done', 'diverged'))", set_)
                : "0";
  columns += fmt::format(",\n  {} AS stale_metrics", stale);
  const std::string view = study_view_name(name);
  const std::string sql = fmt::format(
      "CREATE VIEW {} AS SELECT\n  {}\nFROM study_jobs sj JOIN jobs j ON j.id = sj.job\n"
      "WHERE sj.study = {}",
      sql::quote_identifier(view), columns, study);
  if (stored_sql(db_, view) != sql) {  // else readers keep their plans
    db_.exec("DROP VIEW IF EXISTS " + sql::quote_identifier(view));
    db_.exec(sql);
  }
  std::vector<std::string> metrics;
  for (const Definition* d : shown) metrics.push_back(d->name);
  refresh_statistics_view(db_, name, swept, metrics);
}

size_t Schema::swept_columns() {
  auto q = db_.prepare("SELECT count(*) FROM pragma_table_info('study_jobs') WHERE name LIKE 'p%'");
  q.step();
  return static_cast<size_t>(q.integer(0));
}

void Schema::ensure_swept_columns(size_t n) {
  for (size_t k = swept_columns(); k < n; ++k)
    db_.exec(fmt::format("ALTER TABLE study_jobs ADD COLUMN p{}", k));
}

// Boundary studies are rare: their table is made by the first one, so that a database
// without one keeps the schema it had.
constexpr const char* kBoundariesSql = R"sql(
CREATE TABLE IF NOT EXISTS boundaries (
  study INTEGER NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
  point INTEGER NOT NULL,
  first_idx INTEGER NOT NULL,
  low REAL,
  high REAL,
  criterion_low INTEGER,
  criterion_high INTEGER,
  evaluations INTEGER NOT NULL,
  outcome TEXT NOT NULL CHECK (outcome IN ('searching', 'found', 'none_in_range',
                                           'not_monotone', 'failed')),
  note TEXT NOT NULL,
  PRIMARY KEY (study, point)
) WITHOUT ROWID
)sql";

void Schema::refresh_boundary_view(long long study, const std::vector<std::string>& keys) {
  db_.exec(kBoundariesSql);
  auto s = db_.prepare("SELECT name, swept_json FROM studies WHERE id = ?");
  s.bind(1, study);
  if (!s.step()) throw sql::Error(fmt::format("{}: no study with id {}", db_.path(), study));
  const std::string name = s.text(0);
  const std::vector<std::string> swept = json_strings(s.text(1));
  s.reset();
  std::string columns = "b.point AS point";
  for (size_t k = 0; k < swept.size(); ++k)
    if (std::find(keys.begin(), keys.end(), swept[k]) == keys.end())
      columns += fmt::format(", sj.p{} AS {}", k,
                             sql::quote_identifier(parameter_column(swept[k])));
  columns +=
      ", b.low AS low, b.high AS high, b.criterion_low AS criterion_low, b.criterion_high AS "
      "criterion_high, b.evaluations AS evaluations, b.outcome AS outcome, b.note AS note";
  const std::string view = boundary_view_name(name);
  const std::string sql = fmt::format(
      "CREATE VIEW {} AS SELECT {}\nFROM boundaries b JOIN study_jobs sj ON sj.study = b.study "
      "AND sj.idx = b.first_idx\nWHERE b.study = {}",
      sql::quote_identifier(view), columns, study);
  if (stored_sql(db_, view) == sql) return;
  db_.exec("DROP VIEW IF EXISTS " + sql::quote_identifier(view));
  db_.exec(sql);
}

void Schema::refresh_all_views() {
  auto q = db_.prepare("SELECT id FROM studies ORDER BY id");
  std::vector<long long> ids;
  while (q.step()) ids.push_back(q.integer(0));
  for (long long id : ids) refresh_view(id);
}

// ---- schema 1 -> 2 ------------------------------------------------------------------------

void Schema::migrate_from_1(const WriterDefinitions& writer) {
  sql::Transaction t(db_);
  const char* tables[] = {"studies", "provenance", "jobs", "study_jobs", "parameters", "metrics",
                          "timeseries"};
  std::map<std::string, long long> before;
  for (const char* table : tables) before[table] = count(db_, table);
  // The old views and index go; the tables are renamed, copied from and dropped.
  std::vector<std::string> views;
  {
    auto q = db_.prepare("SELECT name FROM sqlite_schema WHERE type = 'view'");
    while (q.step()) views.push_back(q.text(0));
  }
  for (const auto& v : views) db_.exec("DROP VIEW " + sql::quote_identifier(v));
  db_.exec("DROP INDEX IF EXISTS study_jobs_job");
  for (const char* table : tables) db_.exec(fmt::format("ALTER TABLE {0} RENAME TO s1_{0}", table));
  db_.exec(kSchemaSql);
  db_.exec(
      "INSERT INTO provenance (fingerprint, version, git_commit, git_dirty, compiler, flags, "
      "build_type, eigen, sqlite, yaml_cpp, host, threads) SELECT id, version, git_commit, "
      "git_dirty, compiler, flags, build_type, eigen, sqlite, yaml_cpp, host, threads FROM "
      "s1_provenance ORDER BY rowid");
  const long long fingerprint = ensure_fingerprint(kSchema1Fingerprint);

  // Every metric name the old file holds, as version 1 of its definition.
  load_definitions();
  std::vector<long long> v1;
  {
    // In the writer's order (the order cyclo 0.1.0 listed them), names it lacks last.
    auto names = db_.prepare("SELECT DISTINCT name FROM s1_metrics ORDER BY name");
    std::vector<std::string> list, others;
    while (names.step()) others.push_back(names.text(0));
    for (const auto* known : {&writer.metrics, &writer.retired})
      for (const auto& k : *known)
        if (k.version == 1 && std::find(others.begin(), others.end(), k.name) != others.end()) {
          list.push_back(k.name);
          others.erase(std::find(others.begin(), others.end(), k.name));
        }
    list.insert(list.end(), others.begin(), others.end());
    for (const auto& n : list) {
      MetricDefinitionRecord d{n, 1, n, "", ""};
      for (const auto* known : {&writer.metrics, &writer.retired})
        for (const auto& k : *known)
          if (k.name == n && k.version == 1) d = k;
      v1.push_back(ensure_definition(d));
    }
  }
  const long long set = v1.empty() ? -1 : find_set(ids_json(v1), true);
  auto jobs = db_.prepare(
      "INSERT INTO jobs (hash, base, case_diff, status, failure_reason, end_time, started, "
      "finished, wall_time, thread, series_fingerprint, fingerprint, metric_set, provenance) "
      "SELECT o.id, NULL, o.case_json, o.status, o.failure_reason, o.end_time, o.started, "
      "o.finished, o.wall_time, o.thread, o.series_sha256, CASE WHEN o.series_sha256 IS NULL "
      "THEN NULL ELSE ?1 END, CASE WHEN EXISTS (SELECT 1 FROM s1_metrics m WHERE m.job = o.id) "
      "THEN ?2 END, p.id FROM s1_jobs o LEFT JOIN provenance p ON p.fingerprint = "
      "o.provenance_id ORDER BY o.rowid");
  jobs.bind(1, fingerprint);
  if (set >= 0)
    jobs.bind(2, set);
  else
    jobs.bind_null(2);
  jobs.run();
  // One row of metrics per name becomes a column of the job's row.
  for (long long id : v1) {
    const Definition& d = definitions_.at(id);
    db_.prepare(fmt::format("UPDATE jobs SET {} = (SELECT value FROM s1_metrics m WHERE m.job = "
                            "jobs.hash AND m.name = ?)",
                            sql::quote_identifier(d.column)))
        .bind(1, d.name)
        .run();
  }
  db_.exec(
      "INSERT INTO studies (name, description, yaml_text, sets_json, case_text, "
      "definition_sha256, swept_json, base, created) SELECT name, description, yaml_text, "
      "sets_json, case_text, definition_sha256, swept_json, NULL, created FROM s1_studies "
      "ORDER BY rowid");
  // A study's links with its jobs' swept values, in the order of its swept keys.
  {
    auto studies = db_.prepare("SELECT id, name, swept_json FROM studies");
    std::vector<std::tuple<long long, std::string, std::vector<std::string>>> list;
    while (studies.step())
      list.emplace_back(studies.integer(0), studies.text(1), json_strings(studies.text(2)));
    for (const auto& [id, name, swept] : list) {
      ensure_swept_columns(swept.size());
      std::string columns = "study, idx, job", values = "?1, o.idx, j.id";
      for (size_t k = 0; k < swept.size(); ++k) {
        columns += fmt::format(", p{}", k);
        values += fmt::format(
            ", (SELECT value FROM s1_parameters p WHERE p.job = o.job AND p.key = {})",
            sql::quote_literal(swept[k]));
      }
      db_.prepare(fmt::format("INSERT INTO study_jobs ({}) SELECT {} FROM s1_study_jobs o JOIN "
                              "jobs j ON j.hash = o.job WHERE o.study = ?2",
                              columns, values))
          .bind(1, id)
          .bind(2, name)
          .run();
    }
  }
  db_.exec(
      "INSERT INTO timeseries SELECT j.id, o.every, o.columns_json, o.data FROM s1_timeseries "
      "o JOIN jobs j ON j.hash = o.job");
  // Nothing lost: every row has its copy (a metric value: a column of its job's row; a
  // swept value: a column of each link of its job to a study sweeping its key).
  std::map<std::string, long long> after = {
      {"studies", count(db_, "studies")},       {"provenance", count(db_, "provenance")},
      {"jobs", count(db_, "jobs")},             {"study_jobs", count(db_, "study_jobs")},
      {"timeseries", count(db_, "timeseries")}};
  {
    long long values = 0;
    for (long long id : v1)
      values += count(db_, fmt::format("jobs WHERE {} IS NOT NULL",
                                       sql::quote_identifier(definitions_.at(id).column)));
    before["metrics"] = count(db_, "s1_metrics WHERE value IS NOT NULL");
    after["metrics"] = values;
    auto q = db_.prepare(
        "SELECT count(*) FROM s1_study_jobs o JOIN s1_studies s ON s.name = o.study, "
        "json_each(s.swept_json) k JOIN s1_parameters p ON p.job = o.job AND p.key = k.value");
    q.step();
    before["parameters"] = q.integer(0);
    auto a = db_.prepare(
        "SELECT total(json_array_length(s.swept_json)) FROM study_jobs sj JOIN studies s ON "
        "s.id = sj.study");
    a.step();
    after["parameters"] = a.integer(0);
  }
  for (const auto& [table, n] : before)
    if (after[table] != n)
      throw sql::Error(fmt::format(
          "{}: migrating table {} from schema 1 would keep {} of its {} rows; nothing was "
          "changed",
          db_.path(), table, after[table], n));
  for (const char* table : tables) db_.exec(fmt::format("DROP TABLE s1_{}", table));
  db_.exec(fmt::format("PRAGMA user_version = {}", kSchemaVersion));
  if (!writer.metrics.empty()) register_in_transaction(writer);
  refresh_all_views();
  t.commit();
}

}  // namespace cyclo
