// The results database on real files: schema, views, hostile names, refusals, WAL readers,
// and a writer killed with SIGKILL in the middle of its transactions.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "db/results.h"
#include "db/sqlite.h"
#include "engine/sha256.h"
#include "engine/metrics.h"
#include "engine/simulate.h"
#include "runner/job.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

namespace fs = std::filesystem;

// What cyclo registers in a database it writes, and its metric names.
const WriterDefinitions& defs() { return engine_definitions(); }
const std::vector<std::string> kMetrics = [] {
  std::vector<std::string> names;
  for (std::string_view name : metric_names()) names.emplace_back(name);
  return names;
}();
// The jobs table's column of a metric definition (db/schema.cpp): m_NAME, m_NAME_vN after 1.
std::string metric_column(std::string_view name, int version) {
  return version == 1 ? fmt::format("m_{}", name) : fmt::format("m_{}_v{}", name, version);
}
const std::string kBase = "{\"profile\":{\"fd_step\":0.01}}";

using test::TempDir;

StudyRecord make_study(const std::string& name,
                       std::vector<std::string> swept = {"profile.fd_step"}) {
  StudyRecord s{name,  "a test study", "study: " + name + "\n", "[]", "case: text\n", "",
                swept, kBase};
  s.definition_sha256 = sha256_hex(s.yaml_text + s.case_text);
  return s;
}

JobLink make_job(long long index, double h) {
  const std::string json = fmt::format("{{\"profile\":{{\"fd_step\":{}}}}}", h);
  return {index, sha256_hex(json), json, {{"profile.fd_step", fmt::format("{}", h)}}};
}

std::vector<JobLink> make_jobs(int n) {
  std::vector<JobLink> jobs;
  for (int i = 0; i < n; ++i) jobs.push_back(make_job(i, 1e-3 * (i + 1)));
  return jobs;
}

// A study with its jobs linked, as a run makes it; returns the study's id.
long long put(ResultsDb& db, const StudyRecord& s, const std::vector<JobLink>& jobs,
              bool replace = false) {
  const long long id = db.put_study(s, replace);
  db.link_jobs(id, jobs, s.base_json);
  return id;
}

// Metric k is seed + k, but energy_balance_error, which is undefined.
JobResult make_result(const JobLink& j, double seed) {
  JobResult r;
  r.id = j.id;
  r.end_time = 0.5;
  r.started = "2026-01-01T00:00:00Z", r.finished = "2026-01-01T00:00:01Z";
  r.wall_time = 1.0;
  r.host = "test-host";
  r.series_fingerprint = sha256_hex(fmt::format("{}", seed));
  for (size_t k = 0; k < kMetrics.size(); ++k)
    r.metrics.push_back({kMetrics[k], metric_table()[k].version,
                         kMetrics[k] == "energy_balance_error"
                             ? std::nullopt
                             : std::optional(seed + static_cast<double>(k))});
  return r;
}

const Holder kMe{"test-host", getpid()};

Provenance test_provenance() {
  Provenance p;
  p.version = "0.1.0", p.commit = "abc1234", p.compiler = "GNU 12.2.0", p.flags = "-O3";
  p.build_type = "Release", p.eigen = "3.4.0", p.sqlite = "3.40.1", p.yaml_cpp = "0.7.0";
  p.host = "test-host";
  return p;
}

std::vector<std::string> column_names(sql::Connection& c, const std::string& table) {
  auto q = c.prepare("SELECT * FROM " + sql::quote_identifier(table));
  std::vector<std::string> names;
  for (int i = 0; i < q.columns(); ++i) names.push_back(q.column_name(i));
  return names;
}

long long scalar(sql::Connection& c, const std::string& query) {
  auto q = c.prepare(query);
  EXPECT_TRUE(q.step()) << query;
  return q.integer(0);
}

std::string text_of(sql::Connection& c, const std::string& query) {
  auto q = c.prepare(query);
  EXPECT_TRUE(q.step()) << query;
  return q.text(0);
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ResultsDb, NewFileHasTheSchemaVersionAndWal) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  { ResultsDb db(path, Access::create, defs()); }
  sql::Connection c(path, sql::Open::read_only);
  EXPECT_EQ(scalar(c, "PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(scalar(c, "PRAGMA application_id"), 0x6379636c);
  EXPECT_EQ(text_of(c, "PRAGMA journal_mode"), "wal");
  for (const char* table :
       {"studies", "jobs", "provenance", "study_jobs", "timeseries", "claims",
        "metric_definitions", "metric_sets", "series_fingerprints", "cases"})
    EXPECT_EQ(scalar(c, fmt::format("SELECT count(*) FROM sqlite_schema WHERE type = 'table' "
                                    "AND name = '{}'",
                                    table)),
              1)
        << table;
  // Every metric of the engine's table is a registered definition with its column m_NAME
  // in the jobs table, after the job's own columns.
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM metric_definitions"),
            static_cast<long long>(kMetrics.size()));
  const std::vector<std::string> columns = column_names(c, "jobs");
  ASSERT_GE(columns.size(), kMetrics.size());
  for (size_t k = 0; k < kMetrics.size(); ++k)
    EXPECT_EQ(columns[columns.size() - kMetrics.size() + k],
              metric_column(kMetrics[k], metric_table()[k].version));
  EXPECT_EQ(text_of(c, "SELECT name FROM series_fingerprints"), series_fingerprint_method().name);
}

TEST(ResultsDb, ViewHasEveryColumnBeforeAnyJobFinished) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  put(db, make_study("h_sensitivity"), make_jobs(3));
  std::vector<std::string> expected = {"idx", "job", "status", "profile_fd_step"};
  expected.insert(expected.end(), kMetrics.begin(), kMetrics.end());
  expected.push_back("stale_metrics");
  EXPECT_EQ(column_names(db.connection(), "v_h_sensitivity"), expected);
  EXPECT_EQ(scalar(db.connection(),
                   "SELECT count(*) FROM v_h_sensitivity WHERE status = 'pending' AND "
                   "torque_out_p2p IS NULL AND stale_metrics = 0"),
            3);
}

TEST(ResultsDb, TheExampleSelectJustWorks) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const auto jobs = make_jobs(3);
  put(db, make_study("h_sensitivity"), jobs);
  for (size_t i = 0; i < jobs.size(); ++i)
    EXPECT_EQ(db.store(make_result(jobs[i], 10.0 * i), test_provenance(), kMe), StoreOutcome::stored);
  auto q = db.connection().prepare(
      "SELECT profile_fd_step, convergence_time, torque_out_p2p, job FROM v_h_sensitivity "
      "ORDER BY 1");
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(q.step());
    EXPECT_EQ(q.real(0), 1e-3 * (i + 1));
    EXPECT_EQ(q.real(1), 10.0 * i + 1);
    EXPECT_EQ(q.real(2), 10.0 * i + 7);
    EXPECT_EQ(q.text(3), jobs[static_cast<size_t>(i)].id);
  }
  EXPECT_FALSE(q.step());
  EXPECT_EQ(scalar(db.connection(),
                   "SELECT count(*) FROM v_h_sensitivity WHERE energy_balance_error IS NULL"),
            3);
  // The resolved case: the base with the job's difference (json_patch in SQL).
  EXPECT_EQ(text_of(db.connection(),
                    "SELECT json_patch(c.case_json, j.case_diff) FROM jobs j JOIN cases c ON "
                    "c.id = j.base ORDER BY j.id LIMIT 1"),
            "{\"profile\":{\"fd_step\":0.001}}");
}

TEST(ResultsDb, AViewOfADashedNameIsQuoted) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  put(db, make_study("h-sensitivity"), make_jobs(2));
  EXPECT_EQ(study_view_name("h-sensitivity"), "v_h-sensitivity");
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM \"v_h-sensitivity\""), 2);
}

TEST(ResultsDb, HostileNamesCannotChangeTheSql) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const std::string name = "x\"; DROP TABLE jobs; --";
  const std::string key = "a'); DROP TABLE jobs; --";
  StudyRecord s = make_study(name, {key});
  JobLink job = make_job(0, 0.5);
  job.parameters = {{key, "0.5"}};
  put(db, s, {job});
  db.store(make_result(job, 1.0), test_provenance(), kMe);

  ASSERT_TRUE(db.study(name));
  EXPECT_EQ(db.study(name)->swept, std::vector<std::string>{key});
  auto q = db.connection().prepare(fmt::format("SELECT {} FROM {}",
                                               sql::quote_identifier(parameter_column(key)),
                                               sql::quote_identifier(study_view_name(name))));
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.real(0), 0.5);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs"), 1);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs WHERE m_steps IS NOT NULL"), 1);
}

TEST(ResultsDb, ParameterValuesKeepTheirTypeAndBits) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  JobLink job = make_job(0, 0.5);
  // -6554.583279405751: SQLite 3.40's own text-to-real conversion misses it by an ulp.
  job.parameters = {{"profile.points", "4000"},
                    {"profile.fd_step", "-6554.583279405751"},
                    {"solver.integrator", "\"rk4\""},
                    {"metrics.window", "[0.25,0.5]"},
                    {"stiffness.k_min", "null"}};
  put(db, make_study("s", {"profile.points", "profile.fd_step", "solver.integrator",
                           "metrics.window", "stiffness.k_min"}),
      {job});
  auto q = db.connection().prepare(
      "SELECT typeof(profile_points), profile_points, profile_fd_step, solver_integrator, "
      "metrics_window, typeof(stiffness_k_min) FROM v_s");
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.text(0), "integer");
  EXPECT_EQ(q.integer(1), 4000);
  EXPECT_EQ(q.real(2), -6554.583279405751);
  EXPECT_EQ(q.text(3), "rk4");
  EXPECT_EQ(q.text(4), "[0.25,0.5]");
  EXPECT_EQ(q.text(5), "null");
}

TEST(ResultsDb, AResultBeatsAFailureAndIsReplacedOnlyWhenAsked) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const auto jobs = make_jobs(2);
  put(db, make_study("s"), jobs);
  JobResult failed;
  failed.id = jobs[0].id;
  failed.status = JobStatus::failed;
  failed.failure_reason = "timeout: 10 s";
  EXPECT_EQ(db.store(failed, test_provenance(), kMe), StoreOutcome::stored);
  EXPECT_EQ(db.store(make_result(jobs[0], 1.0), test_provenance(), kMe), StoreOutcome::stored);
  // A later failure (a concurrent run's timeout) never replaces the result.
  EXPECT_EQ(db.store(failed, test_provenance(), kMe), StoreOutcome::kept_result);
  // Nor does another result, unless the run was asked to recompute it.
  JobResult other = make_result(jobs[0], 2.0);
  EXPECT_EQ(db.store(other, test_provenance(), kMe), StoreOutcome::kept_result);
  auto& c = db.connection();
  EXPECT_EQ(scalar(c, "SELECT torque_out_mean FROM v_s WHERE idx = 0"), 1 + 3);
  other.replaces_result = true;
  EXPECT_EQ(db.store(other, test_provenance(), kMe), StoreOutcome::stored);
  EXPECT_EQ(scalar(c, "SELECT torque_out_mean FROM v_s WHERE idx = 0"), 2 + 3);

  EXPECT_EQ(scalar(c, "SELECT count(*) FROM jobs WHERE metric_set IS NOT NULL"), 1);
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM jobs WHERE failure_reason IS NULL"), 2);
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM provenance"), 1);
  const auto done = db.job_state(jobs[0].id), pending = db.job_state(jobs[1].id);
  ASSERT_TRUE(done && pending);
  EXPECT_EQ(done->status, JobStatus::done);
  EXPECT_EQ(done->commit, "abc1234");
  EXPECT_FALSE(done->stale_metrics);
  EXPECT_EQ(pending->status, JobStatus::pending);
  EXPECT_EQ(pending->commit, "");
  EXPECT_FALSE(db.job_state("unknown"));
}

TEST(ResultsDb, AStoredSeriesIsReplacedOnlyByOneThatServesIt) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const auto jobs = make_jobs(1);
  put(db, make_study("s"), jobs);
  JobResult r = make_result(jobs[0], 1.0);
  r.every = 10, r.columns = {"t", "torque_out"}, r.rows = {0, 1, 1, 2};
  db.store(r, test_provenance(), kMe);
  auto series = [&] {
    return text_of(db.connection(), "SELECT every || ' ' || columns_json FROM timeseries");
  };
  // The same result with another study's series (coarser, other channels): kept apart.
  JobResult coarse = r;
  coarse.every = 100, coarse.columns = {"t", "torque_in"}, coarse.rows = {0, 5};
  EXPECT_EQ(db.store(coarse, test_provenance(), kMe), StoreOutcome::stored);
  EXPECT_EQ(series(), "10 [\"t\",\"torque_out\"]");
  // One that serves it (finer, both channels) replaces it.
  JobResult finer = r;
  finer.every = 5, finer.columns = {"t", "torque_out", "torque_in"}, finer.rows = {0, 1, 5};
  finer.series_only = true;
  EXPECT_EQ(db.store(finer, test_provenance(), kMe), StoreOutcome::stored);
  EXPECT_EQ(series(), "5 [\"t\",\"torque_out\",\"torque_in\"]");
}

// The batch lookup of a dry run gives what one lookup per job gives, in the batch's order,
// the states of jobs not in the database as JobState{}.
TEST(ResultsDb, BatchStatesEqualOneLookupPerJob) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  std::vector<JobLink> jobs = make_jobs(4);
  put(db, make_study("s"), std::vector<JobLink>(jobs.begin(), jobs.begin() + 3));
  JobResult r = make_result(jobs[0], 1.0);
  r.every = 10, r.columns = {"t", "torque_out"}, r.rows = {0, 1, 1, 2};
  db.store(r, test_provenance(), kMe);
  JobResult failed = make_result(jobs[2], 1.0);
  failed.status = JobStatus::failed;
  failed.failure_reason = "timeout: 10 s";
  db.store(failed, test_provenance(), kMe);
  // jobs[1] linked, never run; jobs[3] not in the database. Out of their order, and a
  // batch of one.
  const std::vector<JobLink> batch = {jobs[3], jobs[2], jobs[0], jobs[1]};
  const std::vector<JobState> states = db.job_states(batch);
  ASSERT_EQ(states.size(), 4u);
  for (size_t i = 0; i < batch.size(); ++i) {
    const JobState one = db.job_state(batch[i].id).value_or(JobState{});
    EXPECT_EQ(states[i].status, one.status) << i;
    EXPECT_EQ(states[i].commit, one.commit) << i;
    EXPECT_EQ(states[i].series_every, one.series_every) << i;
    EXPECT_EQ(states[i].series_columns, one.series_columns) << i;
    EXPECT_EQ(states[i].version, one.version) << i;
  }
  EXPECT_FALSE(db.job_state(batch[0].id));  // not in the database
  EXPECT_EQ(states[1].status, JobStatus::failed);
  EXPECT_EQ(states[2].status, JobStatus::done);
  EXPECT_EQ(states[2].series_every, 10);
  EXPECT_EQ(states[3].status, JobStatus::pending);
  EXPECT_EQ(db.job_states({jobs[0]})[0].commit, "abc1234");
  EXPECT_TRUE(db.job_states({}).empty());
}

TEST(ResultsDb, ASeriesOverSqlitesLimitIsRefusedAloneAndSaid) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const auto jobs = make_jobs(1);
  put(db, make_study("s"), jobs);
  sqlite3_limit(db.connection().handle(), SQLITE_LIMIT_LENGTH, 1000);
  JobResult r = make_result(jobs[0], 1.0);
  r.every = 1, r.columns = {"t", "a"}, r.rows.assign(200, 1.0);  // 1600 bytes
  EXPECT_EQ(db.store(r, test_provenance(), kMe), StoreOutcome::stored);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_s WHERE status = 'done'"), 1);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM timeseries"), 0);
  const auto state = db.job_state(jobs[0].id);
  ASSERT_TRUE(state);
  EXPECT_NE(state->series_refused.find("1600 bytes, over SQLite's limit of 1000 bytes"),
            std::string::npos)
      << state->series_refused;
}

TEST(ResultsDb, StoreOfAJobNeverLinkedIsRefused) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  EXPECT_THROW(db.store(make_result(make_job(0, 1.0), 1.0), test_provenance(), kMe), sql::Error);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs"), 0);
}

TEST(ResultsDb, AnotherDefinitionNeedsReplaceWhichRelinks) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const auto jobs = make_jobs(3);
  put(db, make_study("s"), jobs);
  StudyRecord changed = make_study("s");
  changed.yaml_text += "# changed\n";
  changed.definition_sha256 = sha256_hex(changed.yaml_text);
  EXPECT_THROW(db.put_study(changed, false), sql::Error);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_s"), 3);
  put(db, changed, {jobs[0]}, true);
  EXPECT_EQ(db.study("s")->definition_sha256, changed.definition_sha256);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_s"), 1);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs"), 3);  // results are kept
}

TEST(ResultsDb, TheSameDefinitionLinkedToOtherJobsIsCounted) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const long long s = put(db, make_study("s"), make_jobs(3));
  std::vector<JobLink> other = {make_job(0, 0.5), make_job(1, 2e-3)};  // index 1 is the same
  long long relinked = 0;
  db.link_jobs(s, other, kBase, &relinked);
  EXPECT_EQ(relinked, 1);
  EXPECT_EQ(db.unlink_from(s, 2), 1);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_s"), 2);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs"), 4);
}

TEST(ResultsDb, NamesThatDifferOnlyInLetterCaseAreRefused) {
  // SQL identifiers ignore case: v_crash and v_CRASH are one view.
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  put(db, make_study("crash"), make_jobs(1));
  try {
    db.put_study(make_study("CRASH"), false);
    FAIL() << "stored a study whose name differs only in case";
  } catch (const sql::Error& e) {
    EXPECT_NE(std::string(e.what()).find("differs from it only in letter case"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(db.study_names(), std::vector<std::string>{"crash"});
  EXPECT_FALSE(db.study("CRASH"));
}

TEST(ResultsDb, TwoColumnsOfOneNameAreRefused) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  EXPECT_THROW(db.put_study(make_study("s", {"solver.dt", "solver_DT"}), false), sql::Error);
  EXPECT_THROW(db.put_study(make_study("s", {"steps"}), false), sql::Error);
  EXPECT_FALSE(db.study("s"));
}

// A cyclo whose metric table changed (a new definition of one metric, a metric added) marks
// the jobs computed before as stale; the old values stay in the table, the view shows only
// values of the current definitions.
TEST(ResultsDb, ChangedMetricDefinitionsMarkOlderJobsStale) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  const auto jobs = make_jobs(2);
  {
    ResultsDb db(path, Access::create, defs());
    put(db, make_study("s"), jobs);
    db.store(make_result(jobs[0], 1.0), test_provenance(), kMe);
  }
  WriterDefinitions newer = defs();
  newer.metrics[2].version += 1;  // speed_ratio redefined
  newer.metrics.push_back({"torque_out_kurtosis", 1, "Output torque, kurtosis", "", "fourth moment"});
  ResultsDb db(path, Access::write, newer);
  auto& c = db.connection();
  EXPECT_EQ(scalar(c, "SELECT stale_metrics FROM v_s WHERE idx = 0"), 1);
  EXPECT_EQ(scalar(c, "SELECT stale_metrics FROM v_s WHERE idx = 1"), 0);  // pending
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM v_s WHERE speed_ratio IS NULL AND "
                      "torque_out_kurtosis IS NULL"),
            2);
  EXPECT_EQ(scalar(c, "SELECT torque_out_mean FROM v_s WHERE idx = 0"), 1 + 3);
  EXPECT_EQ(scalar(c, fmt::format("SELECT {} FROM jobs WHERE id = 1",
                                  metric_column("speed_ratio", metric_table()[2].version))),
            1 + 2);  // the old value, kept
  EXPECT_TRUE(db.job_state(jobs[0].id)->stale_metrics);
  // Its recomputation under the new definitions is current again.
  JobResult r = make_result(jobs[0], 5.0);
  for (auto& m : r.metrics)
    if (m.name == "speed_ratio") m.version += 1;
  r.metrics.push_back({"torque_out_kurtosis", 1, 3.0});
  r.replaces_result = true;
  db.store(r, test_provenance(), kMe);
  EXPECT_EQ(scalar(c, "SELECT stale_metrics FROM v_s WHERE idx = 0"), 0);
  EXPECT_EQ(scalar(c, "SELECT speed_ratio FROM v_s WHERE idx = 0"), 5 + 2);
  EXPECT_FALSE(db.job_state(jobs[0].id)->stale_metrics);
  const Outcomes o = db.outcomes("s");
  EXPECT_EQ(o.at(jobs[0].id).versions.at("speed_ratio"), newer.metrics[2].version);
}

TEST(ResultsDb, ClaimsAreExclusiveAndTakenOverFromTheDead) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), Access::create, defs());
  const auto jobs = make_jobs(3);
  put(db, make_study("s"), jobs);
  const long long v = db.job_state(jobs[0].id)->version;
  const Holder other{kMe.host, getppid()};  // a live process of this host
  EXPECT_EQ(db.claim(jobs[0].id, kMe, v, 60), ClaimOutcome::claimed);
  EXPECT_EQ(db.claim(jobs[0].id, kMe, v, 60), ClaimOutcome::claimed);  // its own, again
  EXPECT_EQ(db.claim(jobs[0].id, other, v, 60), ClaimOutcome::held);
  ASSERT_EQ(db.running("s").size(), 1u);
  EXPECT_NE(db.running("s")[0].reason.find(fmt::format("pid {}", getpid())), std::string::npos);

  // A holder whose process is gone: the claim is free at once.
  const pid_t dead = fork();
  if (dead == 0) _exit(0);
  waitpid(dead, nullptr, 0);
  const Holder gone{kMe.host, dead};
  EXPECT_EQ(db.claim(jobs[1].id, gone, v, 60), ClaimOutcome::claimed);
  EXPECT_EQ(db.claim(jobs[1].id, other, v, 60), ClaimOutcome::claimed);
  // A holder on another host: free once its heartbeat is older than the lease.
  const Holder far{"another-host", 1};
  EXPECT_EQ(db.claim(jobs[2].id, far, v, 60), ClaimOutcome::claimed);
  EXPECT_EQ(db.claim(jobs[2].id, kMe, v, 60), ClaimOutcome::held);
  db.connection().exec("UPDATE claims SET heartbeat = heartbeat - 61 WHERE host = 'another-host'");
  EXPECT_EQ(db.claim(jobs[2].id, kMe, v, 60), ClaimOutcome::claimed);
  // A job stored since the plan looked: planned again, not claimed.
  db.store(make_result(jobs[0], 1.0), test_provenance(), kMe);
  EXPECT_EQ(db.claim(jobs[0].id, other, v, 60), ClaimOutcome::changed);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM claims WHERE job = 1"), 0);  // stored: released
  db.release_claims(kMe);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM claims"), 1);  // other's, on job 2
}

TEST(ResultsDb, RefusesAnotherSchemaVersionSayingWhatToDo) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  { ResultsDb db(path, Access::create, defs()); }
  {
    sql::Connection c(path, sql::Open::read_write);
    c.exec("PRAGMA user_version = 99");
  }
  const std::string before = file_bytes(path);
  try {
    ResultsDb db(path, Access::create, defs());
    FAIL() << "opened a database of schema version 99";
  } catch (const sql::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("schema version 99"), std::string::npos) << what;
    EXPECT_NE(what.find("reads versions 1 and 2"), std::string::npos) << what;
    EXPECT_NE(what.find("new database file"), std::string::npos) << what;
  }
  EXPECT_EQ(file_bytes(path), before);
}

TEST(ResultsDb, RefusesATextFileAndLeavesItsBytes) {
  TempDir dir;
  const std::string path = dir.file("notes.txt");
  std::ofstream(path) << "not a database, but precious notes\n";
  const std::string before = file_bytes(path);
  for (Access access : {Access::create, Access::write, Access::read_only}) {
    try {
      ResultsDb db(path, access, defs());
      FAIL() << "opened a text file";
    } catch (const sql::Error& e) {
      EXPECT_NE(std::string(e.what()).find("not a SQLite database"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(file_bytes(path), before);
}

TEST(ResultsDb, AOneByteFileIsNotTakenAsEmpty) {
  // SQLite reads a file shorter than its header as an empty database.
  TempDir dir;
  const std::string path = dir.file("one.db");
  std::ofstream(path) << "x";
  EXPECT_THROW(ResultsDb(path, Access::create, defs()), sql::Error);
  EXPECT_EQ(file_bytes(path), "x");
}

TEST(ResultsDb, ADamagedPageIsFoundBeforeAnythingIsWritten) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  {
    ResultsDb db(path, Access::create, defs());
    put(db, make_study("s"), make_jobs(200));
  }
  size_t page = 0;
  {
    sql::Connection c(path, sql::Open::read_write);
    c.exec("PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode = DELETE");
    auto q = c.prepare("PRAGMA page_size");
    q.step();
    page = static_cast<size_t>(q.integer(0));
  }
  // Overwrite the header of a page in the middle (a b-tree page of the study's rows).
  std::string bytes = file_bytes(path);
  const size_t middle = bytes.size() / page / 2;
  ASSERT_GT(middle, 2u);
  for (size_t i = middle * page; i < middle * page + 64; ++i) bytes[i] = '\x5a';
  std::ofstream(path, std::ios::binary) << bytes;
  try {
    ResultsDb db(path, Access::create, defs());
    FAIL() << "opened a damaged database for writing";
  } catch (const sql::Error& e) {
    EXPECT_NE(std::string(e.what()).find("the database is damaged"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(file_bytes(path) == bytes);
}

TEST(ResultsDb, RefusesAnotherProgramsDatabase) {
  TempDir dir;
  const std::string path = dir.file("other.db");
  {
    sql::Connection c(path, sql::Open::create);
    c.exec("CREATE TABLE jobs (x); INSERT INTO jobs VALUES (1)");
  }
  const std::string before = file_bytes(path);
  try {
    ResultsDb db(path, Access::create, defs());
    FAIL() << "opened another program's database";
  } catch (const sql::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a cyclo results database"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(file_bytes(path), before);
}

TEST(ResultsDb, MissingFileIsCreatedOnlyWhenAsked) {
  TempDir dir;
  EXPECT_THROW(ResultsDb(dir.file("missing.db"), Access::write, defs()), sql::Error);
  EXPECT_FALSE(fs::exists(dir.file("missing.db")));
}

TEST(ResultsDb, AReaderQueriesWhileAWriteIsOpen) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  ResultsDb writer(path, Access::create, defs());
  const auto jobs = make_jobs(2);
  put(writer, make_study("s"), jobs);
  writer.store(make_result(jobs[0], 1.0), test_provenance(), kMe);

  sql::Transaction open_write(writer.connection());
  writer.connection().exec("UPDATE jobs SET status = 'failed'");
  ResultsDb reader(path, Access::read_only, defs());
  EXPECT_EQ(scalar(reader.connection(), "SELECT count(*) FROM v_s WHERE status = 'done'"), 1);
}

// A child stores results in a loop (each with a time series, so a transaction spans many
// pages) until SIGKILL; every job committed before the kill must be whole.
TEST(ResultsDb, SurvivesSigkillDuringWrites) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  const auto jobs = make_jobs(500);
  {
    ResultsDb db(path, Access::create, defs());
    put(db, make_study("s"), jobs);
  }
  for (int round = 0; round < 3; ++round) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        ResultsDb db(path, Access::write, defs());
        for (size_t i = 0;; i = (i + 1) % jobs.size()) {
          JobResult r = make_result(jobs[i], round * 1000.0 + static_cast<double>(i));
          r.every = 10, r.columns = {"t", "a", "b", "c"}, r.rows.assign(4 * 2000, 1.0);
          r.replaces_result = true;
          db.store(r, test_provenance(), kMe);
        }
      } catch (...) {
        _exit(1);
      }
    }
    usleep(150000 + 70000 * round);
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer ended by itself";

    ResultsDb db(path, Access::write, defs());
    auto& c = db.connection();
    EXPECT_EQ(text_of(c, "PRAGMA integrity_check"), "ok");
    EXPECT_GT(scalar(c, "SELECT count(*) FROM jobs WHERE status = 'done'"), 0);
    EXPECT_EQ(scalar(c, "SELECT count(*) FROM jobs j WHERE status = 'done' AND (m_steps IS NULL "
                        "OR (SELECT length(data) FROM timeseries WHERE job = j.id) != 8 * 4 * 2000)"),
              0);
  }
}

// Two processes creating one new database at once (as two `cyclo run` may): each must
// find it new or whole, never half made. Both wait on one pipe, then open it together.
TEST(ResultsDb, TwoProcessesCreateOneDatabaseAtOnce) {
  TempDir dir;
  const auto jobs = make_jobs(3);
  for (int round = 0; round < 12; ++round) {
    const std::string path = dir.file(fmt::format("r{}.db", round));
    const std::string errors = dir.file(fmt::format("errors{}.txt", round));
    int start[2];
    ASSERT_EQ(pipe(start), 0);
    pid_t children[2];
    for (pid_t& child : children) {
      child = fork();
      ASSERT_GE(child, 0);
      if (child == 0) {
        close(start[1]);
        char go;
        if (read(start[0], &go, 1) != 0) _exit(3);  // the parent closes it: both start
        try {
          ResultsDb db(path, Access::create, defs());
          put(db, make_study("s"), jobs);
          _exit(0);
        } catch (const std::exception& e) {
          std::ofstream(errors, std::ios::app) << e.what() << "\n";
          _exit(1);
        }
      }
    }
    close(start[0]);
    close(start[1]);
    for (pid_t child : children) {
      int status = 0;
      waitpid(child, &status, 0);
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
          << "round " << round << ": " << file_bytes(errors);
    }
    ResultsDb db(path, Access::read_only, defs());
    EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM study_jobs"), 3);
  }
}

TEST(ResultsDb, ADirectoryOrAnEmptyFileIsNamedForWhatItIs) {
  TempDir dir;
  const std::string empty = dir.file("empty.db");
  std::ofstream{empty};
  for (Access access : {Access::read_only, Access::write}) {
    try {
      ResultsDb db(empty, access, defs());
      FAIL() << "read an empty file";
    } catch (const sql::Error& e) {
      EXPECT_NE(std::string(e.what()).find(empty + ": an empty database, it holds no results"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(file_bytes(empty), "");
  { ResultsDb db(empty, Access::create, defs()); }  // a new database to a writer
  EXPECT_EQ(ResultsDb(empty, Access::read_only, defs()).study_names().size(), 0u);

  const std::string sub = dir.file("results");
  fs::create_directory(sub);
  for (const std::string command : {"status", "export --study s"}) {
    const test::Output o = test::run_cyclo(command + " --db " + sub);
    EXPECT_EQ(o.code, 2) << o.out;
    EXPECT_NE(o.out.find(sub), std::string::npos) << o.out;
  }
  const test::Output o = test::run_cyclo("status --db " + sub);
  EXPECT_NE(o.out.find(sub + " is a directory, expected a results database file"),
            std::string::npos)
      << o.out;
  std::ofstream{dir.file("new.db")};
  const test::Output status = test::run_cyclo("status --db " + dir.file("new.db"));
  EXPECT_EQ(status.code, 2) << status.out;
  EXPECT_NE(status.out.find("it holds no results yet"), std::string::npos) << status.out;
}

// ---- the schema-1 fixture (tests/fixtures/schema1, written by cyclo 0.1.0) ---------------

struct Fixture {
  TempDir dir;
  std::string db = dir.file("results.db");
  Fixture() {
    for (const char* f : {"results.db", "study.yaml", "case.yaml"})
      fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "tests/fixtures/schema1" / f, dir.file(f));
  }
  std::vector<std::string> ids() const {
    std::ifstream in(fs::path(CYCLO_SOURCE_DIR) / "tests/fixtures/schema1/job_ids.txt");
    std::vector<std::string> out;
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
  }
};

// Every row of a query, as text.
std::vector<std::string> rows(sql::Connection& c, const std::string& query) {
  auto q = c.prepare(query);
  std::vector<std::string> out;
  while (q.step()) {
    std::string row;
    for (int i = 0; i < q.columns(); ++i)
      row += std::string(i ? "|" : "") + (q.type(i) == SQLITE_FLOAT ? fmt::format("{}", q.real(i)) : q.text(i));
    out.push_back(row);
  }
  return out;
}

TEST(SchemaOne, TheFixtureIsTheFileCycloZeroOneWrote) {
  const fs::path dir = fs::path(CYCLO_SOURCE_DIR) / "tests/fixtures/schema1";
  std::string expected = file_bytes((dir / "results.db.sha256").string());
  expected.erase(expected.find_last_not_of("\n") + 1);
  EXPECT_EQ(sha256_hex(file_bytes((dir / "results.db").string())), expected)
      << "tests/fixtures/schema1/results.db was changed: it stands for the databases users "
         "have and is never rewritten";
}

TEST(SchemaOne, IsReadAsItIsAndLeftUnchanged) {
  Fixture f;
  const std::string before = file_bytes(f.db);
  {
    ResultsDb db(f.db, Access::read_only, defs());
    EXPECT_EQ(db.study_names(), std::vector<std::string>{"schema1_fixture"});
    EXPECT_EQ(db.outcomes().size(), 4u);
    EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_schema1_fixture WHERE status = 'done'"), 4);
  }
  for (const std::string& command :
       {"status --db " + f.db, "export --db " + f.db + " --study schema1_fixture",
        "export --db " + f.db + " --timeseries " + f.ids()[0].substr(0, 8),
        "repro --db " + f.db + " --against " + f.db}) {
    const test::Output o = test::run_cyclo(command);
    EXPECT_EQ(o.code, 0) << command << "\n" << o.out;
  }
  EXPECT_TRUE(file_bytes(f.db) == before);
  // A writer refuses it, naming the command that upgrades it.
  const test::Output o = test::run_cyclo("run " + f.dir.file("study.yaml") + " --db " + f.db);
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("cyclo migrate " + f.db), std::string::npos) << o.out;
  EXPECT_TRUE(file_bytes(f.db) == before);
}

TEST(SchemaOne, MigratesWithNothingLostAndResumesWithNothingToRun) {
  Fixture f;
  const std::string original = file_bytes(f.db);
  // What schema 1 holds, read directly from its tables.
  std::vector<std::string> metrics1, series1, links1, params1, studies1, provenance1, jobs1;
  {
    sql::Connection c(f.db, sql::Open::read_only);
    metrics1 = rows(c, "SELECT job, name, value FROM metrics ORDER BY job, name");
    series1 = rows(c, "SELECT job, every, columns_json, hex(data) FROM timeseries ORDER BY job");
    links1 = rows(c, "SELECT study, idx, job FROM study_jobs ORDER BY study, idx");
    params1 = rows(c, "SELECT job, key, value, typeof(value) FROM parameters ORDER BY job, key");
    studies1 = rows(c, "SELECT name, description, yaml_text, sets_json, case_text, "
                       "definition_sha256, swept_json, created FROM studies ORDER BY name");
    provenance1 = rows(c, "SELECT version, git_commit, git_dirty, compiler, flags, build_type, "
                          "eigen, sqlite, yaml_cpp, host, threads FROM provenance ORDER BY id");
    jobs1 = rows(c, "SELECT j.id, j.case_json, j.status, j.failure_reason, j.end_time, j.started, "
                    "j.finished, j.wall_time, j.thread, j.series_sha256, p.git_commit FROM jobs j "
                    "JOIN provenance p ON p.id = j.provenance_id ORDER BY j.id");
  }
  ASSERT_EQ(jobs1.size(), 4u);
  const test::Output m = test::run_cyclo("migrate " + f.db);
  ASSERT_EQ(m.code, 0) << m.out;
  {  // The backup is the old database, as it was.
    sql::Connection b(f.db + ".schema1.bak", sql::Open::read_only);
    EXPECT_EQ(scalar(b, "PRAGMA user_version"), 1);
    EXPECT_EQ(rows(b, "SELECT job, name, value FROM metrics ORDER BY job, name"), metrics1);
    EXPECT_EQ(rows(b, "SELECT job, every, columns_json, hex(data) FROM timeseries ORDER BY job"),
              series1);
  }
  sql::Connection c(f.db, sql::Open::read_only);
  EXPECT_EQ(scalar(c, "PRAGMA user_version"), 2);
  EXPECT_EQ(text_of(c, "PRAGMA integrity_check"), "ok");
  // The same rows, read through schema 2's keys.
  // (Its metrics are schema 1's, cyclo 0.1.0's definitions, version 1: the columns m_NAME.)
  std::set<std::string> names1;
  for (const std::string& r : metrics1) {
    const size_t a = r.find('|'), b = r.find('|', a + 1);
    names1.insert(r.substr(a + 1, b - a - 1));
  }
  std::vector<std::string> metrics2;
  for (const std::string& name : names1)
    for (const auto& r : rows(c, fmt::format("SELECT hash, '{0}', {1} FROM jobs WHERE "
                                             "metric_set IS NOT NULL",
                                             name, sql::quote_identifier("m_" + name))))
      metrics2.push_back(r);
  std::sort(metrics2.begin(), metrics2.end());
  std::sort(metrics1.begin(), metrics1.end());
  EXPECT_EQ(metrics2, metrics1);
  EXPECT_EQ(rows(c, "SELECT j.hash, t.every, t.columns_json, hex(t.data) FROM timeseries t JOIN "
                    "jobs j ON j.id = t.job ORDER BY j.hash"),
            series1);
  EXPECT_EQ(rows(c, "SELECT s.name, sj.idx, j.hash FROM study_jobs sj JOIN studies s ON s.id = "
                    "sj.study JOIN jobs j ON j.id = sj.job ORDER BY s.name, sj.idx"),
            links1);
  // The swept values: the view's columns (contact.damping, profile.points).
  std::vector<std::string> params2 = rows(
      c, "SELECT job, 'contact.damping', contact_damping, typeof(contact_damping) FROM "
         "v_schema1_fixture UNION ALL SELECT job, 'profile.points', profile_points, "
         "typeof(profile_points) FROM v_schema1_fixture ORDER BY 1, 2");
  EXPECT_EQ(params2, params1);
  EXPECT_EQ(rows(c, "SELECT name, description, yaml_text, sets_json, case_text, "
                    "definition_sha256, swept_json, created FROM studies ORDER BY name"),
            studies1);
  EXPECT_EQ(rows(c, "SELECT version, git_commit, git_dirty, compiler, flags, build_type, eigen, "
                    "sqlite, yaml_cpp, host, threads FROM provenance ORDER BY id"),
            provenance1);
  EXPECT_EQ(rows(c, "SELECT j.hash, j.case_diff, j.status, j.failure_reason, j.end_time, "
                    "j.started, j.finished, j.wall_time, j.thread, j.series_fingerprint, "
                    "p.git_commit FROM jobs j JOIN provenance p ON p.id = j.provenance ORDER BY "
                    "j.hash"),
            jobs1);
  EXPECT_EQ(rows(c, "SELECT hash FROM jobs ORDER BY hash"), f.ids());
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM v_schema1_fixture"), 4);
  EXPECT_EQ(text_of(c, "SELECT name FROM series_fingerprints f JOIN jobs j ON j.fingerprint = "
                       "f.id LIMIT 1"),
            "sha256-rows-1");

  // The same study again: its jobs are found (same ids), nothing runs.
  const test::Output run = test::run_cyclo("run " + f.dir.file("study.yaml") + " --db " + f.db);
  EXPECT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find("4 jobs, 4 already stored"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("nothing to run"), std::string::npos) << run.out;
  // A second migrate has nothing to do.
  const test::Output again = test::run_cyclo("migrate " + f.db);
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("nothing to do"), std::string::npos) << again.out;
}

// A database argument is a file path, always: SQLite's special names (":memory:", URIs
// "file:...") are plain file names (tests/test_cli.cpp runs them through the commands), an
// empty name or a NUL byte is refused, and a name whose -journal would exceed NAME_MAX is
// refused before any file is made (a 254-byte name left an empty file). Open::memory is
// the one way to a database in memory.
TEST(Connection, ADatabaseNameIsAFilePath) {
  TempDir dir;
  auto refusal = [](const std::string& path) {
    try {
      sql::Connection c(path, sql::Open::create);
    } catch (const sql::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(refusal(""), "an empty database name: name the file");
  EXPECT_EQ(refusal(dir.file("a.db") + std::string(1, '\0') + "x"),
            dir.file("a.db") + ": a database name with a NUL byte in it");
  const std::string too_long = dir.file(std::string(248, 'a'));  // 248 + 8 > 255
  EXPECT_NE(refusal(too_long).find(too_long + ": a file name of 248 bytes, too long for the "
                                   "NAME-journal, NAME-wal and NAME-shm files SQLite puts "
                                   "beside it (a file name has at most 255 bytes): name the "
                                   "database at most 247 bytes long"),
            std::string::npos);
  EXPECT_TRUE(fs::is_empty(dir.file("")));  // nothing made
  {
    ResultsDb db(dir.file(std::string(247, 'a')), Access::create, defs());  // its -journal fits
  }
  EXPECT_TRUE(fs::exists(dir.file(std::string(247, 'a'))));
  // Names that SQLite would read specially, given as paths, are files of those names.
  for (const std::string name : {":memory:", "file:m.db?mode=memory"}) {
    { ResultsDb db(dir.file(name), Access::create, defs()); }
    EXPECT_EQ(ResultsDb(dir.file(name), Access::read_only, defs()).study_names().size(), 0u) << name;
  }
}

TEST(Connection, MemoryModeMakesNoFile) {
  TempDir dir;
  const std::string cwd = fs::current_path();
  fs::current_path(dir.file(""));
  {
    auto db = ResultsDb::in_memory(defs());
    put(*db, make_study("s"), make_jobs(2));
    EXPECT_EQ(db->study_names(), (std::vector<std::string>{"s"}));
  }
  fs::current_path(cwd);
  EXPECT_TRUE(fs::is_empty(dir.file("")));
}

}  // namespace
}  // namespace cyclo

namespace cyclo {
namespace {

// A schema-1 database merges with a schema-2 one into a new file (the old one is read as
// it is); into a schema-1 output the merge is refused, naming what to do.
TEST(SchemaOne, MergesWithASchemaTwoDatabase) {
  Fixture f;
  const std::string before = file_bytes(f.db);
  const std::string other = f.dir.file("other.db");
  {
    ResultsDb db(other, Access::create, defs());
    put(db, make_study("s"), make_jobs(2));
    db.store(make_result(make_jobs(2)[0], 1.0), test_provenance(), kMe);
  }
  const std::string out = f.dir.file("out.db");
  const test::Output o = test::run_cyclo("merge " + out + " " + f.db + " " + other);
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(file_bytes(f.db) == before);
  sql::Connection c(out, sql::Open::read_only);
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM v_schema1_fixture WHERE status = 'done'"), 4);
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM v_s"), 2);
  EXPECT_EQ(rows(c, "SELECT job FROM v_schema1_fixture ORDER BY job"), f.ids());
  const test::Output into = test::run_cyclo("merge " + f.db + " " + other);
  EXPECT_EQ(into.code, 2) << into.out;
  EXPECT_NE(into.out.find("cyclo migrate " + f.db), std::string::npos) << into.out;
  EXPECT_TRUE(file_bytes(f.db) == before);
}

// repro re-runs a database's jobs on the executor of `run`, without claims: it writes
// nothing into the database it checks.
TEST(SchemaOne, ReproWritesNothingIntoTheDatabaseItChecks) {
  Fixture f;
  ASSERT_EQ(test::run_cyclo("migrate " + f.db).code, 0);
  { sql::Connection c(f.db, sql::Open::read_write); c.exec("PRAGMA wal_checkpoint(TRUNCATE)"); }
  const std::string before = file_bytes(f.db);
  const auto mtime = fs::last_write_time(f.db);
  const test::Output o = test::run_cyclo("repro --db " + f.db + " -j 2");
  EXPECT_TRUE(o.code == 0 || o.code == 1) << o.out;  // no drift, or drift: never a write
  EXPECT_TRUE(file_bytes(f.db) == before);
  EXPECT_EQ(fs::last_write_time(f.db), mtime);
  EXPECT_TRUE(!fs::exists(f.db + "-wal") || fs::file_size(f.db + "-wal") == 0);
}

}  // namespace
}  // namespace cyclo
