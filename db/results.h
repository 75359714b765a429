// The results database: one SQLite file per study run (or per shard), the product's main
// output, read by people in the sqlite3 shell and pandas. Schema 2 (PRAGMA user_version,
// application_id 'cycl'; the SQL is kSchemaSql in results.cpp, the user's guide the
// README's "Schema" section):
//
//   jobs(id INTEGER PK, hash UNIQUE = the job id (64 hex), base -> cases, case_diff, status,
//        failure_reason, end_time, started, finished, wall_time, thread, series_fingerprint,
//        fingerprint -> series_fingerprints, metric_set -> metric_sets, series_refused,
//        provenance -> provenance, revision, then one REAL column m_<name> per metric
//        definition)                                                  -- one wide row per job
//   metric_definitions(id, name, version, column_name, label, unit, meaning)
//   metric_sets(id, definitions)              -- the definitions a job's metrics come from
//   cases(id, case_json)                      -- a study's resolved base case
//   studies(id, name UNIQUE NOCASE, description, yaml_text, sets_json, case_text,
//           definition_sha256, swept_json, base -> cases, created)
//   study_jobs(study, idx, job, p0..p15; PK (study, idx))  -- p_k: the value of swept key k
//   timeseries(job PK, every, columns_json, data)   -- decimated rows, BLOB of f64
//   claims(job PK, host, pid, since, heartbeat)     -- jobs being simulated right now
//   provenance(id, fingerprint UNIQUE, version, git_commit, ...), series_fingerprints(id, name,
//           algorithm, covers)
//   view "v_<study>": idx, job, status, one column per swept key (dots -> '_'), one per
//     metric (its current definition), stale_metrics.
//
// Design note. Integer keys, one wide row per job with its metrics, and a study's swept
// values in its links keep a job to well under a kilobyte and make a view a scan of
// study_jobs with one rowid lookup per row; a job's
// resolved case is stored as its difference from the study's base case. Every write is
// one short transaction (BEGIN IMMEDIATE; WAL, busy timeout), so readers and several
// writing processes share a file; a job being simulated is claimed first, so that two
// processes never compute one job. A stored result is never replaced by a failure. A
// database of schema 1 is read through a migrated copy in memory, and migrated in place
// by migrate_database() after a backup copy beside it. A ResultsDb is one connection: use
// it from one thread at a time.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cyclo {

namespace sql {
class Connection;
}  // namespace sql

inline constexpr int kSchemaVersion = 2;

enum class JobStatus { pending, done, diverged, failed };
const char* status_name(JobStatus s);
bool is_result(JobStatus s);  // done or diverged

// What built and ran a job.
struct Provenance {
  std::string version, commit, compiler, flags, build_type, eigen, sqlite, yaml_cpp, host;
  bool dirty = false;  // commit is the bare hash; dirty = the work tree had changes
  int threads = 1;
};

// A metric's definition as the database records it (the engine's metric table).
struct MetricDefinitionRecord {
  std::string name;
  int version = 1;
  std::string label, unit, meaning;
};

// How a series fingerprint is computed (the engine names it).
struct FingerprintMethod {
  std::string name, algorithm, covers;
};

// What a writing cyclo registers in a database it opens: its metric definitions and its
// series fingerprint.
struct WriterDefinitions {
  std::vector<MetricDefinitionRecord> metrics;  // in the order of its results
  std::vector<MetricDefinitionRecord> retired;  // older versions it no longer computes
  FingerprintMethod fingerprint;
};

struct StudyRecord {
  std::string name;
  std::string description;
  std::string yaml_text;           // the study file as written
  std::string sets_json;           // the --set overrides of the run, JSON array of "K=V"
  std::string case_text;           // the text of its case file
  std::string definition_sha256;   // over the three above
  std::vector<std::string> swept;  // swept keys, in order: the view's parameter columns
  std::string base_json;           // the resolved base case (identity JSON), "" unknown
};

// One job of a study: its place, identity, case and swept values.
struct JobLink {
  long long index = 0;
  std::string id;         // job hash, 64 hex digits
  std::string case_diff;  // JSON object of the keys that differ from the study's base
  std::vector<std::pair<std::string, std::string>> parameters;  // (key, JSON value)
};

struct MetricValue {
  std::string name;
  int version = 1;
  std::optional<double> value;  // nullopt: undefined (NULL)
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
  std::string series_fingerprint;  // of the writer's fingerprint method
  std::vector<MetricValue> metrics;
  // Optional decimated time series (none when columns is empty).
  int every = 0;
  std::vector<std::string> columns;
  std::vector<double> rows;  // row-major, columns.size() per row
  // A finished job run again for its time series: only the series is stored, and only
  // when the run gave the stored result (status and fingerprint).
  bool series_only = false;
  // The run was asked to recompute a stored result (--rerun-stale): it replaces it.
  bool replaces_result = false;
};

// A stored job's state, for planning a run.
struct JobState {
  JobStatus status = JobStatus::pending;
  std::string commit;          // provenance commit of its result ("" when pending)
  bool stale_metrics = false;  // computed with other metric definitions than the writer's
  int series_every = 0;        // its stored time series: 0 when none
  std::string series_columns;  // JSON array (t first)
  std::string series_refused;  // why a series could not be stored, "" if none was refused
  long long version = 0;       // changes whenever the job's row or series is written
};

// Who holds a claim: a process on a host.
struct Holder {
  std::string host;
  long long pid = 0;
};

enum class ClaimOutcome {
  claimed,  // this process may simulate the job now
  held,     // another live process is simulating it
  changed,  // the job's state is no longer the one planned from: plan it again
};

enum class StoreOutcome {
  stored,
  kept_result,        // a failure arrived for a job with a stored result: the result stays
  series_not_stored,  // series_only: the run gave another result than the stored one
};

struct StatusCounts {
  long long pending = 0, done = 0, diverged = 0, failed = 0;
  double wall_time = 0.0;  // [s] summed over the study's jobs
};
struct JobLine {
  long long index = 0;
  std::string id, status;
  std::optional<double> end_time, wall_time;
  std::string reason;  // failure reason, or the holder of a running job
};

// A job's stored outcome, for reproducibility checks.
struct JobOutcome {
  long long index = 0;  // in its study, for reports
  std::string status;
  std::string series_fingerprint;
  std::string fingerprint_method;  // name; "" when none
  std::string base_json, case_diff;  // its resolved case: the base with the diff applied
  std::map<std::string, std::optional<double>> metrics;
  std::map<std::string, int> versions;  // definition version of each stored metric
};
using Outcomes = std::map<std::string, JobOutcome>;  // by job id

// Everything a database holds of one job, as merge copies it between databases.
struct JobRecord {
  std::string id, base_json, case_diff;
  JobResult result;  // status pending: no result yet
  std::vector<MetricDefinitionRecord> definitions;  // of result.metrics, in order
  FingerprintMethod fingerprint;                    // of result.series_fingerprint
  std::optional<Provenance> provenance;
  std::string series_refused;
};

struct LinkRecord {
  std::string study;
  long long index = 0;
  std::string job;                  // hash
  std::vector<std::string> values;  // the study's swept values of the job, JSON texts
};

// The search state of one design point of a boundary study (runner/boundary.h).
struct BoundaryRow {
  long long point = 0;      // the design point's index
  long long first_idx = 0;  // the study_jobs index of its first evaluation
  std::optional<double> low, high;  // the bracket
  std::optional<bool> criterion_low, criterion_high;  // the criterion at its ends
  int evaluations = 0;
  std::string outcome;      // searching, found, none_in_range, not_monotone, failed
  std::string note;
  bool finished = false;  // its links beyond its evaluations' jobs are removed
  long long jobs = 0;     // its evaluations' jobs (evaluations x members)
};

enum class Access { read_only, write, create };

class ResultsDb {
 public:
  // Opens `path`. A reader takes a schema-1 database through a migrated copy in memory and
  // never changes the file; a writer refuses it, naming `cyclo migrate`. create makes a
  // missing or empty file a new database. A writer registers `writer`'s definitions.
  // Refuses, saying what to do and leaving the file unchanged, anything that is not a
  // cyclo results database of a version it reads, or a damaged one. Throws sql::Error.
  ResultsDb(const std::string& path, Access access, const WriterDefinitions& writer = {});
  // A new database in memory (dry runs, tests).
  static std::unique_ptr<ResultsDb> in_memory(const WriterDefinitions& writer = {});
  ~ResultsDb();
  ResultsDb(const ResultsDb&) = delete;

  const std::string& path() const;

  // ---- studies --------------------------------------------------------------------------
  std::optional<StudyRecord> study(const std::string& name);
  std::vector<std::string> study_names();  // sorted
  // Stores the study (replacing a stored study's definition when `replace`; a stored
  // study of another definition is refused otherwise, and so is a name that differs from
  // a stored one only in letter case) and (re)creates its view. Returns its id.
  long long put_study(const StudyRecord& study, bool replace);
  // Links a batch of the study's jobs at their indices (inserting new jobs as pending) in
  // one transaction, and returns each job's state, in order. Counts links that moved to
  // another job (a study whose same definition now expands differently).
  std::vector<JobState> link_jobs(long long study, const std::vector<JobLink>& jobs,
                                  const std::string& base_json, long long* relinked = nullptr);
  // Removes the study's links at indices >= `count` (it expands to fewer jobs than were
  // linked); returns how many.
  long long unlink_from(long long study, long long count);
  // Writes the rows of a boundary study (table boundaries, made when missing) in one
  // transaction and makes its view b_<study>: the design point's swept values but `keys`
  // (from its first evaluation's link), then the rows' columns. A finished point's links
  // beyond its evaluations' jobs, up to `max_jobs`, are removed (left by an earlier
  // definition).
  void put_boundaries(long long study, const std::vector<std::string>& keys, long long max_jobs,
                      const std::vector<BoundaryRow>& rows);
  // The states of jobs, nullopt for ids not in the database.
  std::optional<JobState> job_state(const std::string& id);
  // The same for a batch, in order, in one read transaction (a dry run looks up every
  // job; one transaction per lookup was a third of its time); JobState{} where not stored.
  std::vector<JobState> job_states(const std::vector<JobLink>& jobs);

  // ---- claims ---------------------------------------------------------------------------
  // Claims the job for `holder` if nobody live holds it and its state is still `planned`
  // (its version). A claim is live while its heartbeat is younger than `lease` seconds
  // and, on this host, its process exists.
  ClaimOutcome claim(const std::string& id, const Holder& holder, long long planned_version,
                     double lease);
  void heartbeat(const Holder& holder);
  void release_claims(const Holder& holder);

  // ---- results --------------------------------------------------------------------------
  // Stores a finished job's result (its metrics, series and provenance) and drops its
  // claim: one transaction. The job must be linked. A series over SQLite's length limit
  // is refused on its own (the result is stored, the reason recorded).
  StoreOutcome store(const JobResult& result, const Provenance& provenance,
                     const Holder& holder);

  // ---- merging --------------------------------------------------------------------------
  std::optional<JobRecord> read_job(const std::string& id);
  std::vector<std::string> job_ids();
  std::vector<LinkRecord> links();
  // Writes a job as another database holds it: its row (made when new), parameters and,
  // when it has one, its result with metrics, provenance and series. A stored series is
  // replaced only by one that serves it (at least as fine, its channels at least).
  // Inside the caller's transaction, if there is one.
  void write_job(const JobRecord& record);
  // Links a job at a study's index (both must exist).
  void write_link(const LinkRecord& link);
  // A boundary study's design points as put_boundaries() stored them (finished false) and
  // the swept keys its view b_<study> leaves out; nullopt when the study has none.
  struct Boundaries {
    std::vector<std::string> hidden;
    std::vector<BoundaryRow> rows;  // by point
  };
  std::optional<Boundaries> read_boundaries(const std::string& study);
  // Stores them for the study (which must exist) as put_boundaries() does, removing no link.
  void write_boundaries(const std::string& study, const Boundaries& b);

  // ---- reading --------------------------------------------------------------------------
  StatusCounts counts(const std::string& study);
  std::vector<JobLine> slowest(const std::string& study, int n);
  std::vector<JobLine> failures(const std::string& study, int n);
  std::vector<JobLine> running(const std::string& study);
  // Finished (done or diverged) jobs, of one study or of all.
  Outcomes outcomes(const std::string& study = "");
  // Ids starting with `prefix`, sorted.
  std::vector<std::string> ids_with_prefix(const std::string& prefix);

  sql::Connection& connection();

 private:
  struct Impl;
  explicit ResultsDb(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Migrates a schema-1 database in place, after copying it to `backup`. Returns false
// when the file already has the current schema (nothing done). Throws sql::Error.
bool migrate_database(const std::string& path, const std::string& backup,
                      const WriterDefinitions& writer);

// The view name of a study: v_<name> (quote it in SQL when the name contains '-').
std::string study_view_name(const std::string& study);
// The view of a boundary study's design points: b_<name>.
std::string boundary_view_name(const std::string& study);
// The view column of a swept key: dots become '_' (profile.fd_step -> profile_fd_step).
std::string parameter_column(const std::string& key);

}  // namespace cyclo
