// The results database: one SQLite file per study run (or per shard), the product's main
// output. Schema (PRAGMA user_version = kSchemaVersion, application_id = 'cycl'; the full
// text is kSchemaSql in results.cpp, the user's guide db/README.md):
//
//   studies(name PK, description, yaml_text, sets_json, case_text, definition_sha256,
//           swept_json, metrics_json, created)
//   jobs(id PK = job hash (64 hex), case_json, status, failure_reason, end_time,
//        started, finished, wall_time, host, thread, series_sha256, provenance_id)
//   provenance(id PK = hash of the rest, version, git_commit, git_dirty, compiler, flags,
//              build_type, eigen, sqlite, yaml_cpp, host, threads)
//   study_jobs(study, idx, job; PK (study, idx))  -- a job may be in several studies
//   parameters(job, key, value; PK (job, key))     -- swept values: REAL, INTEGER or TEXT
//   metrics(job, name, value; PK (job, name))      -- value NULL when undefined
//   timeseries(job PK, every, columns_json, data)  -- optional decimated rows, BLOB of f64
//   view "v_<study>": one row per job of the study: idx, job, status, one column per
//     swept key (dots -> '_') and one per metric name in studies.metrics_json.
//
// Writes take BEGIN IMMEDIATE, one transaction per finished job; WAL mode and a busy
// timeout let a reader (the sqlite3 shell) query while a study runs. A ResultsDb is one
// connection: use it from one thread at a time.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cyclo {

namespace sql {
class Connection;
enum class Open;
}  // namespace sql

inline constexpr int kSchemaVersion = 1;

enum class JobStatus { pending, done, diverged, failed };
const char* status_name(JobStatus s);

// What built and ran a job.
struct Provenance {
  std::string version, commit, compiler, flags, build_type, eigen, sqlite, yaml_cpp, host;
  bool dirty = false;  // commit is the bare hash; dirty = the work tree had changes
  int threads = 1;
};

struct StudyRecord {
  std::string name;
  std::string description;
  std::string yaml_text;           // the study file as written
  std::string sets_json;           // the --set overrides of the run, JSON array of "K=V"
  std::string case_text;           // the text of its case file
  std::string definition_sha256;   // over the three above
  std::vector<std::string> swept;  // swept keys, in order: the view's parameter columns
  // The metric names its jobs record, in order (engine metric_names()): the view's metric
  // columns, there before any job has finished.
  std::vector<std::string> metrics{};
};

// One job of a study: its place, identity and swept values (JSON text per key).
struct StudyJob {
  long long index = 0;
  std::string id;         // job hash, 64 hex digits
  std::string case_json;  // fully resolved case (identity form)
  std::vector<std::pair<std::string, std::string>> parameters;  // (key, JSON value)
};

struct JobResult {
  std::string id;
  JobStatus status = JobStatus::done;
  std::string failure_reason;      // empty when done
  std::optional<double> end_time;  // [s] simulated time reached
  std::string started, finished;   // ISO 8601 UTC
  double wall_time = 0.0;          // [s]
  std::string host;
  int thread = 0;
  std::string series_sha256;
  std::vector<std::pair<std::string, std::optional<double>>> metrics;
  // Optional decimated time series (none when columns is empty).
  int every = 0;
  std::vector<std::string> columns;
  std::vector<double> rows;  // row-major, columns.size() per row
  // A finished job run again for its time series: only the series is stored, and only
  // when the run gave the stored result (status and series hash).
  bool series_only = false;
};

// A stored job's state, for resume and repro.
struct JobState {
  JobStatus status = JobStatus::pending;
  std::string commit;  // provenance commit of its result ("" when pending)
  int series_every = 0;                     // its stored time series: 0 when none
  std::vector<std::string> series_columns;  // (t first)
};

class ResultsDb {
 public:
  // Opens `path` (sql::Open::read_only, read_write, or create: creating it with the schema
  // when missing or empty). Refuses, with a message saying what to do, a file that is not
  // a SQLite database, another program's database or another schema version; never
  // changes such a file. Throws sql::Error.
  ResultsDb(const std::string& path, sql::Open mode);
  // create ? Open::create : Open::read_write.
  ResultsDb(const std::string& path, bool create);
  ~ResultsDb();
  ResultsDb(const ResultsDb&) = delete;

  std::optional<StudyRecord> study(const std::string& name);
  std::vector<std::string> study_names();  // sorted
  // Stores the study and links its jobs (inserting them as pending where new), replacing
  // an existing study's definition and links when `replace` (a study stored with another
  // definition is refused otherwise; its metric names are merged), then (re)creates its
  // view. One transaction.
  void put_study(const StudyRecord& study, const std::vector<StudyJob>& jobs, bool replace);
  // The states of the given job ids (missing ids are absent from the map).
  std::map<std::string, JobState> job_states(const std::vector<std::string>& ids);
  // Stores a finished job's result (replacing an earlier one, its metrics and series) and
  // its provenance: one BEGIN IMMEDIATE transaction. The job must have been put_study'd.
  // False when a series_only result differs from the stored one (nothing is stored then).
  bool store(const JobResult& result, const Provenance& provenance);
  // Adds to a stored study's metric names those of `names` it lacks (a newer cyclo records
  // more), and the columns to its view. Runs inside the caller's transaction, if any.
  void add_metrics(const std::string& study, const std::vector<std::string>& names);

  const std::string& path() const;
  sql::Connection& connection();

 private:
  // Creates the study's view from its stored keys and metric names, or recreates it when
  // they changed.
  void refresh_view(const std::string& study);

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The view name of a study: v_<name> (quote it in SQL when the name contains '-').
std::string study_view_name(const std::string& study);
// The view column of a swept key: dots become '_' (profile.fd_step -> profile_fd_step).
std::string parameter_column(const std::string& key);

}  // namespace cyclo
