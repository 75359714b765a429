// The results database on real files: schema, views, hostile names, refusals, WAL readers,
// and a writer killed with SIGKILL in the middle of its transactions.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "db/results.h"
#include "db/sqlite.h"
#include "engine/sha256.h"
#include "engine/simulate.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

namespace fs = std::filesystem;

// What the runner passes as StudyRecord::metrics.
const std::vector<std::string> kMetrics = [] {
  std::vector<std::string> names;
  for (std::string_view name : metric_names()) names.emplace_back(name);
  return names;
}();

using test::TempDir;

StudyRecord make_study(const std::string& name,
                       std::vector<std::string> swept = {"profile.fd_step"}) {
  StudyRecord s{name,  "a test study", "study: " + name + "\n", "[]", "case: text\n", "",
                swept, kMetrics};
  s.definition_sha256 = sha256_hex(s.yaml_text + s.case_text);
  return s;
}

StudyJob make_job(long long index, double h) {
  const std::string json = fmt::format("{{\"profile\":{{\"fd_step\":{}}}}}", h);
  return {index, sha256_hex(json), json, {{"profile.fd_step", fmt::format("{}", h)}}};
}

std::vector<StudyJob> make_jobs(int n) {
  std::vector<StudyJob> jobs;
  for (int i = 0; i < n; ++i) jobs.push_back(make_job(i, 1e-3 * (i + 1)));
  return jobs;
}

// Metric k is seed + k, but energy_balance_error, which is undefined.
JobResult make_result(const StudyJob& j, double seed) {
  JobResult r;
  r.id = j.id;
  r.end_time = 0.5;
  r.started = "2026-01-01T00:00:00Z", r.finished = "2026-01-01T00:00:01Z";
  r.wall_time = 1.0;
  r.host = "test-host";
  r.series_sha256 = sha256_hex(fmt::format("{}", seed));
  for (size_t k = 0; k < kMetrics.size(); ++k)
    r.metrics.emplace_back(kMetrics[k], kMetrics[k] == "energy_balance_error"
                                            ? std::nullopt
                                            : std::optional(seed + static_cast<double>(k)));
  return r;
}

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
  { ResultsDb db(path, true); }
  sql::Connection c(path, sql::Open::read_only);
  EXPECT_EQ(scalar(c, "PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(scalar(c, "PRAGMA application_id"), 0x6379636c);
  EXPECT_EQ(text_of(c, "PRAGMA journal_mode"), "wal");
  for (const char* table :
       {"studies", "jobs", "provenance", "study_jobs", "parameters", "metrics", "timeseries"})
    EXPECT_EQ(scalar(c, fmt::format("SELECT count(*) FROM sqlite_schema WHERE type = 'table' "
                                    "AND name = '{}'",
                                    table)),
              1)
        << table;
  EXPECT_EQ(
      column_names(c, "provenance"),
      (std::vector<std::string>{"id", "version", "git_commit", "git_dirty", "compiler", "flags",
                                "build_type", "eigen", "sqlite", "yaml_cpp", "host", "threads"}));
}

TEST(ResultsDb, ViewHasEveryColumnBeforeAnyJobFinished) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  db.put_study(make_study("h_sensitivity"), make_jobs(3), false);
  std::vector<std::string> expected = {"idx", "job", "status", "profile_fd_step"};
  expected.insert(expected.end(), kMetrics.begin(), kMetrics.end());
  EXPECT_EQ(column_names(db.connection(), "v_h_sensitivity"), expected);
  EXPECT_EQ(scalar(db.connection(),
                   "SELECT count(*) FROM v_h_sensitivity WHERE status = 'pending' AND "
                   "torque_out_p2p IS NULL"),
            3);
}

TEST(ResultsDb, TheExampleSelectJustWorks) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  const auto jobs = make_jobs(3);
  db.put_study(make_study("h_sensitivity"), jobs, false);
  for (size_t i = 0; i < jobs.size(); ++i)
    db.store(make_result(jobs[i], 10.0 * i), test_provenance());
  auto q = db.connection().prepare(
      "SELECT profile_fd_step, convergence_time, torque_out_p2p FROM v_h_sensitivity ORDER BY 1");
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(q.step());
    EXPECT_EQ(q.real(0), 1e-3 * (i + 1));
    EXPECT_EQ(q.real(1), 10.0 * i + 1);
    EXPECT_EQ(q.real(2), 10.0 * i + 7);
  }
  EXPECT_FALSE(q.step());
  EXPECT_EQ(scalar(db.connection(),
                   "SELECT count(*) FROM v_h_sensitivity WHERE energy_balance_error IS NULL"),
            3);
}

TEST(ResultsDb, AViewOfADashedNameIsQuoted) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  db.put_study(make_study("h-sensitivity"), make_jobs(2), false);
  EXPECT_EQ(study_view_name("h-sensitivity"), "v_h-sensitivity");
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM \"v_h-sensitivity\""), 2);
}

TEST(ResultsDb, HostileNamesCannotChangeTheSql) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  const std::string name = "x\"; DROP TABLE jobs; --";
  const std::string key = "a'); DROP TABLE jobs; --";
  StudyRecord s = make_study(name, {key});
  s.metrics.push_back("m\"; DROP TABLE metrics; --");
  StudyJob job = make_job(0, 0.5);
  job.parameters = {{key, "0.5"}};
  db.put_study(s, {job}, false);
  db.store(make_result(job, 1.0), test_provenance());

  ASSERT_TRUE(db.study(name));
  EXPECT_EQ(db.study(name)->swept, std::vector<std::string>{key});
  auto q = db.connection().prepare(fmt::format("SELECT {} FROM {}",
                                               sql::quote_identifier(parameter_column(key)),
                                               sql::quote_identifier(study_view_name(name))));
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.real(0), 0.5);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs"), 1);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM metrics"),
            static_cast<long long>(kMetrics.size()));
}

TEST(ResultsDb, ParameterValuesKeepTheirTypeAndBits) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  StudyJob job = make_job(0, 0.5);
  // -6554.583279405751: SQLite 3.40's own text-to-real conversion misses it by an ulp.
  job.parameters = {{"profile.points", "4000"},
                    {"profile.fd_step", "-6554.583279405751"},
                    {"solver.integrator", "\"rk4\""},
                    {"metrics.window", "[0.25,0.5]"},
                    {"stiffness.k_min", "null"}};
  db.put_study(make_study("s", {"profile.points", "profile.fd_step", "solver.integrator",
                                "metrics.window", "stiffness.k_min"}),
               {job}, false);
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

TEST(ResultsDb, StoreReplacesAnEarlierResultAndStatesTellIt) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  const auto jobs = make_jobs(2);
  db.put_study(make_study("s"), jobs, false);
  JobResult failed;
  failed.id = jobs[0].id;
  failed.status = JobStatus::failed;
  failed.failure_reason = "timeout: 10 s";
  failed.metrics = {{"steps", 3.0}};
  db.store(failed, test_provenance());
  db.store(make_result(jobs[0], 1.0), test_provenance());

  auto& c = db.connection();
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM metrics"), static_cast<long long>(kMetrics.size()));
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM jobs WHERE failure_reason IS NULL"), 2);
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM provenance"), 1);
  const auto states = db.job_states({jobs[0].id, jobs[1].id, "unknown"});
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states.at(jobs[0].id).status, JobStatus::done);
  EXPECT_EQ(states.at(jobs[0].id).commit, "abc1234");
  EXPECT_EQ(states.at(jobs[1].id).status, JobStatus::pending);
  EXPECT_EQ(states.at(jobs[1].id).commit, "");
}

TEST(ResultsDb, StoreOfAJobNeverLinkedIsRefused) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  EXPECT_THROW(db.store(make_result(make_job(0, 1.0), 1.0), test_provenance()), sql::Error);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM metrics"), 0);
}

TEST(ResultsDb, AnotherDefinitionNeedsReplaceWhichRelinks) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  const auto jobs = make_jobs(3);
  db.put_study(make_study("s"), jobs, false);
  StudyRecord changed = make_study("s");
  changed.yaml_text += "# changed\n";
  changed.definition_sha256 = sha256_hex(changed.yaml_text);
  EXPECT_THROW(db.put_study(changed, {jobs[0]}, false), sql::Error);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_s"), 3);
  db.put_study(changed, {jobs[0]}, true);
  EXPECT_EQ(db.study("s")->definition_sha256, changed.definition_sha256);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM v_s"), 1);
  EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM jobs"), 3);  // results are kept
}

TEST(ResultsDb, NewMetricNamesBecomeColumns) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  db.put_study(make_study("s"), make_jobs(1), false);
  StudyRecord newer = make_study("s");
  newer.metrics.push_back("torque_out_kurtosis");
  db.put_study(newer, make_jobs(1), false);
  EXPECT_EQ(column_names(db.connection(), "v_s").back(), "torque_out_kurtosis");
  EXPECT_EQ(db.study("s")->metrics.size(), kMetrics.size() + 1);
}

TEST(ResultsDb, TwoColumnsOfOneNameAreRefused) {
  TempDir dir;
  ResultsDb db(dir.file("r.db"), true);
  EXPECT_THROW(db.put_study(make_study("s", {"solver.dt", "solver_DT"}), {}, false), sql::Error);
  EXPECT_THROW(db.put_study(make_study("s", {"steps"}), {}, false), sql::Error);
  EXPECT_FALSE(db.study("s"));
}

TEST(ResultsDb, RefusesAnotherSchemaVersionSayingWhatToDo) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  { ResultsDb db(path, true); }
  {
    sql::Connection c(path, sql::Open::read_write);
    c.exec("PRAGMA user_version = 99");
  }
  const std::string before = file_bytes(path);
  try {
    ResultsDb db(path, true);
    FAIL() << "opened a database of schema version 99";
  } catch (const sql::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("schema version 99"), std::string::npos) << what;
    EXPECT_NE(what.find("reads version 1"), std::string::npos) << what;
    EXPECT_NE(what.find("new database file"), std::string::npos) << what;
  }
  EXPECT_EQ(file_bytes(path), before);
}

TEST(ResultsDb, RefusesATextFileAndLeavesItsBytes) {
  TempDir dir;
  const std::string path = dir.file("notes.txt");
  std::ofstream(path) << "not a database, but precious notes\n";
  const std::string before = file_bytes(path);
  for (bool create : {true, false}) {
    try {
      ResultsDb db(path, create);
      FAIL() << "opened a text file";
    } catch (const sql::Error& e) {
      EXPECT_NE(std::string(e.what()).find("not a SQLite database"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ResultsDb(path, sql::Open::read_only), sql::Error);
  EXPECT_EQ(file_bytes(path), before);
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
    ResultsDb db(path, true);
    FAIL() << "opened another program's database";
  } catch (const sql::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a cyclo results database"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(file_bytes(path), before);
}

TEST(ResultsDb, MissingFileIsCreatedOnlyWhenAsked) {
  TempDir dir;
  EXPECT_THROW(ResultsDb(dir.file("missing.db"), false), sql::Error);
  EXPECT_FALSE(fs::exists(dir.file("missing.db")));
}

TEST(ResultsDb, AReaderQueriesWhileAWriteIsOpen) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  ResultsDb writer(path, true);
  const auto jobs = make_jobs(2);
  writer.put_study(make_study("s"), jobs, false);
  writer.store(make_result(jobs[0], 1.0), test_provenance());

  sql::Transaction open_write(writer.connection());
  writer.connection().exec("UPDATE jobs SET status = 'failed'");
  ResultsDb reader(path, sql::Open::read_only);
  EXPECT_EQ(scalar(reader.connection(), "SELECT count(*) FROM v_s WHERE status = 'done'"), 1);
}

// A child stores results in a loop (each with a time series, so a transaction spans many
// pages) until SIGKILL; every job committed before the kill must be whole.
TEST(ResultsDb, SurvivesSigkillDuringWrites) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  const auto jobs = make_jobs(500);
  { ResultsDb(path, true).put_study(make_study("s"), jobs, false); }
  for (int round = 0; round < 3; ++round) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        ResultsDb db(path, false);
        for (size_t i = 0;; i = (i + 1) % jobs.size()) {
          JobResult r = make_result(jobs[i], round * 1000.0 + static_cast<double>(i));
          r.every = 10, r.columns = {"t", "a", "b", "c"}, r.rows.assign(4 * 2000, 1.0);
          db.store(r, test_provenance());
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

    ResultsDb db(path, false);
    auto& c = db.connection();
    EXPECT_EQ(text_of(c, "PRAGMA integrity_check"), "ok");
    EXPECT_GT(scalar(c, "SELECT count(*) FROM jobs WHERE status = 'done'"), 0);
    EXPECT_EQ(scalar(c, fmt::format("SELECT count(*) FROM jobs WHERE status = 'done' AND "
                                    "((SELECT count(*) FROM metrics WHERE job = id) != {} OR "
                                    "(SELECT length(data) FROM timeseries WHERE job = id) != "
                                    "8 * 4 * 2000)",
                                    kMetrics.size())),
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
          ResultsDb(path, true).put_study(make_study("s"), jobs, false);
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
    ResultsDb db(path, sql::Open::read_only);
    EXPECT_EQ(scalar(db.connection(), "SELECT count(*) FROM study_jobs"), 3);
  }
}

TEST(ResultsDb, ADirectoryOrAnEmptyFileIsNamedForWhatItIs) {
  TempDir dir;
  const std::string empty = dir.file("empty.db");
  std::ofstream{empty};
  for (sql::Open mode : {sql::Open::read_only, sql::Open::read_write}) {
    try {
      ResultsDb db(empty, mode);
      FAIL() << "read an empty file";
    } catch (const sql::Error& e) {
      EXPECT_NE(std::string(e.what()).find(empty + ": an empty database, it holds no results"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(file_bytes(empty), "");
  { ResultsDb db(empty, sql::Open::create); }  // a new database to a writer
  EXPECT_EQ(ResultsDb(empty, sql::Open::read_only).study_names().size(), 0u);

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
    ResultsDb db(dir.file(std::string(247, 'a')), sql::Open::create);  // its -journal fits
  }
  EXPECT_TRUE(fs::exists(dir.file(std::string(247, 'a'))));
  // Names that SQLite would read specially, given as paths, are files of those names.
  for (const std::string name : {":memory:", "file:m.db?mode=memory"}) {
    { ResultsDb db(dir.file(name), sql::Open::create); }
    EXPECT_EQ(ResultsDb(dir.file(name), sql::Open::read_only).study_names().size(), 0u) << name;
  }
}

TEST(Connection, MemoryModeMakesNoFile) {
  TempDir dir;
  const std::string label = dir.file("dry-run.db");
  ResultsDb db(label, sql::Open::memory);
  db.put_study(make_study("s"), make_jobs(2), false);
  EXPECT_EQ(db.study_names(), (std::vector<std::string>{"s"}));
  EXPECT_EQ(db.path(), label);  // named in messages
  EXPECT_TRUE(fs::is_empty(dir.file("")));
}

}  // namespace
}  // namespace cyclo
