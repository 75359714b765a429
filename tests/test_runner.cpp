// The study runner end to end, through the cyclo command on real database files: jobs run
// on threads, resume, survive SIGKILL, and give the same bits at any thread count.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "db/results.h"
#include "db/sqlite.h"
#include "engine/simulate.h"
#include "tests/command.h"

namespace fs = std::filesystem;
using namespace cyclo;

namespace {

using test::Output;

class Runner : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("cyclo-runner-") + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "cases");
    fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml", dir_ / "cases/paper.yaml");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A 2 x 3 study of short runs (20 ms of simulated time each).
  std::string study(const std::string& name = "grid", const std::string& sweep =
                        "  - grid:\n      profile.points: [1000, 2000]\n"
                        "      contact.damping: [200, 250, 300]\n") {
    const fs::path p = dir_ / (name + ".yaml");
    std::ofstream(p) << "study: " << name << "\ncase: cases/paper.yaml\n"
                     << "set: {solver.t_end: 0.02, metrics.window: [0.01, 0.02]}\nsweep:\n" << sweep;
    return p.string();
  }
  Output cyclo(const std::string& args) { return test::run_cyclo(args); }
  std::string db(const std::string& name = "results.db") { return (dir_ / name).string(); }

  // `cyclo run STUDY` of 0.1 s jobs on two threads, as a child process to signal.
  pid_t start_run(const std::string& study_path) {
    const pid_t child = fork();
    if (child == 0) {
      const int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, STDOUT_FILENO);
      dup2(devnull, STDERR_FILENO);
      const std::string database = db();
      execl(CYCLO_EXE, "cyclo", "run", study_path.c_str(), "--db", database.c_str(), "-j", "2",
            "--set", "solver.t_end=0.1", static_cast<char*>(nullptr));
      _exit(127);
    }
    return child;
  }

  // (job, metric, value in shortest round-trip form) of every stored metric, sorted.
  std::set<std::string> metric_rows(const std::string& path) {
    sql::Connection c(path, sql::Open::read_only);
    auto q = c.prepare("SELECT * FROM jobs WHERE metric_set IS NOT NULL");
    std::set<std::string> rows;
    while (q.step())
      for (int i = 0; i < q.columns(); ++i)
        if (q.column_name(i).starts_with("m_"))
        rows.insert(q.text(1) + " " + q.column_name(i) + " " +
                    (q.is_null(i) ? "NULL" : fmt::format("{}", q.real(i))));
    return rows;
  }
  long long count(const std::string& path, const std::string& sql) {
    sql::Connection c(path, sql::Open::read_only);
    auto q = c.prepare(sql);
    q.step();
    return q.integer(0);
  }
  // The study "name" over two damping values, storing the time series `request`.
  std::string with_series(const std::string& name, const std::string& request) {
    const fs::path p = dir_ / (name + ".yaml");
    std::ofstream(p) << "study: " << name << "\ncase: cases/paper.yaml\n"
                     << "set: {solver.t_end: 0.02, metrics.window: [0.01, 0.02]}\n"
                     << "sweep:\n  - grid: {contact.damping: [200, 300]}\n"
                     << "timeseries: " << request << "\n";
    return p.string();
  }
  // The distinct "every columns" of the stored time series.
  std::set<std::string> series() {
    sql::Connection c(db(), sql::Open::read_only);
    auto q = c.prepare("SELECT DISTINCT every || ' ' || columns_json FROM timeseries");
    std::set<std::string> all;
    while (q.step()) all.insert(q.text(0));
    return all;
  }
  void exec(const std::string& statement) {
    sql::Connection c(db(), sql::Open::read_write);
    c.exec(statement);
  }
  fs::path dir_;
};

}  // namespace

TEST_F(Runner, RunsEveryJobOnTwoThreadsAndResumes) {
  const Output first = cyclo("run " + study() + " --db " + db() + " -j 2");
  ASSERT_EQ(first.code, 0) << first.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 6);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM v_grid"), 6);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE metric_set IS NOT NULL"), 6);
  // Every job has every metric.
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM v_grid WHERE steps = 2000 AND converged = 1 AND "
                        "stale_metrics = 0"),
            6);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM v_grid WHERE profile_points IN (1000, 2000) AND "
                        "contact_damping IN (200, 250, 300) AND status = 'done'"), 6);

  const auto before = metric_rows(db());
  const Output second = cyclo("run " + study() + " --db " + db() + " -j 2");
  EXPECT_EQ(second.code, 0) << second.out;
  EXPECT_NE(second.out.find("nothing to run"), std::string::npos) << second.out;
  EXPECT_EQ(metric_rows(db()), before);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs"), 6);
}

TEST_F(Runner, SameBitsAtOneAndTwoThreads) {
  ASSERT_EQ(cyclo("run " + study() + " --db " + db("j1.db") + " -j 1").code, 0);
  ASSERT_EQ(cyclo("run " + study() + " --db " + db("j2.db") + " -j 2").code, 0);
  const auto a = metric_rows(db("j1.db")), b = metric_rows(db("j2.db"));
  EXPECT_EQ(a.size(), 6u * metric_names().size());
  EXPECT_EQ(a, b);
  auto hashes = [&](const std::string& path) {
    sql::Connection c(path, sql::Open::read_only);
    auto q = c.prepare("SELECT hash || series_fingerprint FROM jobs ORDER BY hash");
    std::vector<std::string> out;
    while (q.step()) out.push_back(q.text(0));
    return out;
  };
  EXPECT_EQ(hashes(db("j1.db")), hashes(db("j2.db")));
}

TEST_F(Runner, KilledRunResumesWithNoDuplicateAndNoLoss) {
  // Longer jobs, so that the kill lands mid-study.
  const std::string s = study("long", "  - grid:\n      contact.damping: {linspace: [200, 300, 8]}\n");
  const std::string args = s + " --db " + db() + " -j 2 --set solver.t_end=0.1";
  const pid_t child = start_run(s);
  // Wait for the first stored results, then kill the run at once.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  long long stored = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(db())) continue;
    try {
      stored = count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'");
    } catch (const std::exception&) {
      continue;
    }
    if (stored >= 2) break;
  }
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  ASSERT_GE(stored, 2);
  const auto kept = metric_rows(db());
  const long long done_after_kill = count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'");
  EXPECT_LT(done_after_kill, 8) << "the kill came too late to test anything";

  const Output resumed = cyclo("run " + args);
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 8);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM study_jobs"), 8);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE metric_set IS NOT NULL"), 8);
  // Every result stored before the kill is still there, unchanged.
  const auto all = metric_rows(db());
  for (const auto& row : kept) EXPECT_TRUE(all.count(row)) << row;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM pragma_integrity_check WHERE integrity_check = 'ok'"), 1);
}

TEST_F(Runner, ChangedDefinitionIsRefusedWithTheDifferenceUnlessReplaced) {
  ASSERT_EQ(cyclo("run " + study() + " --db " + db() + " -j 2").code, 0);
  const std::string changed = study("grid", "  - grid:\n      profile.points: [1000, 3000]\n"
                                            "      contact.damping: [200, 250, 300]\n");
  Output o = cyclo("run " + changed + " --db " + db());
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("study 'grid' is stored in the database with another definition"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("-       profile.points: [1000, 2000]"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("+       profile.points: [1000, 3000]"), std::string::npos) << o.out;
  o = cyclo("run " + changed + " --db " + db() + " --replace -j 2");
  EXPECT_EQ(o.code, 0) << o.out;
  // Three new jobs ran; the three jobs no longer linked keep their results.
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 9);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM study_jobs"), 6);
}

TEST_F(Runner, SameCaseInTwoStudiesIsOneJob) {
  ASSERT_EQ(cyclo("run " + study("a") + " --db " + db()).code, 0);
  const Output o = cyclo("run " + study("b", "  - list: [{profile.points: 2000, contact.damping: 300},"
                                             " {profile.points: 600}]\n") + " --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("1 already stored"), std::string::npos) << o.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs"), 7);
}

// A job computed for another study holds no time series, or other channels: a study that
// asks for one runs the job again to store it (same metrics, bit for bit), keeping the
// channels stored before when the sampling is the same.
TEST_F(Runner, AStudyGetsTheTimeSeriesItAsksForOfJobsSharedWithAnother) {
  ASSERT_EQ(cyclo("run " + study("plain", "  - grid: {contact.damping: [200, 300]}\n") + " --db " + db()).code, 0);
  const auto metrics = metric_rows(db());
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM timeseries"), 0);

  Output o = cyclo("run " + with_series("out", "{every: 50, channels: [torque_out]}") + " --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("2 already stored (2 without this study's time series, run again to store it)"),
            std::string::npos) << o.out;
  EXPECT_EQ(series(), (std::set<std::string>{"50 [\"t\",\"torque_out\"]"}));
  EXPECT_EQ(metric_rows(db()), metrics);
  // 2000 steps sampled every 50: rows at t = 0 and 40 more, 2 columns.
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM timeseries WHERE length(data) = 41 * 2 * 8"), 2);

  o = cyclo("run " + with_series("out", "{every: 50, channels: [torque_out]}") + " --db " + db());
  EXPECT_NE(o.out.find("nothing to run"), std::string::npos) << o.out;

  // Another channel at the same sampling: both are kept.
  o = cyclo("run " + with_series("in", "{every: 50, channels: [torque_in]}") + " --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(series(), (std::set<std::string>{"50 [\"t\",\"torque_in\",\"torque_out\"]"}));
  EXPECT_NE(cyclo("run " + with_series("out", "{every: 50, channels: [torque_out]}") + " --db " + db())
                .out.find("nothing to run"),
            std::string::npos);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs"), 2);
  EXPECT_EQ(metric_rows(db()), metrics);
}

// Two samplings meet at the finer one (their gcd), which serves both: neither study runs
// again after that, and neither loses its channel.
TEST_F(Runner, TwoSamplingsOfSharedJobsMeetAtTheFinerOne) {
  ASSERT_EQ(cyclo("run " + with_series("a", "{every: 100, channels: [torque_out]}") + " --db " + db()).code, 0);
  ASSERT_EQ(cyclo("run " + with_series("b", "{every: 40, channels: [torque_in]}") + " --db " + db()).code, 0);
  EXPECT_EQ(series(), (std::set<std::string>{"20 [\"t\",\"torque_in\",\"torque_out\"]"}));
  for (const auto& [name, request] : {std::pair{"a", "{every: 100, channels: [torque_out]}"},
                                      std::pair{"b", "{every: 40, channels: [torque_in]}"}}) {
    const Output o = cyclo("run " + with_series(name, request) + " --db " + db());
    EXPECT_NE(o.out.find("nothing to run"), std::string::npos) << name << ": " << o.out;
  }
}

// A run for the time series alone never touches the stored result: when it gives other
// bits (here: a stored series hash that no run gives) it stores nothing and says so; a
// --rerun-stale run keeps the channels stored before.
TEST_F(Runner, ARunForTheTimeSeriesNeverReplacesTheStoredResult) {
  ASSERT_EQ(cyclo("run " + study("plain", "  - grid: {contact.damping: [200, 300]}\n") + " --db " + db()).code, 0);
  exec("UPDATE jobs SET series_fingerprint = 'another'");
  const auto metrics = metric_rows(db());
  Output o = cyclo("run " + with_series("out", "{every: 50, channels: [torque_out]}") + " --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("gave other results than the stored ones"), std::string::npos) << o.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM timeseries"), 0);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE series_fingerprint = 'another'"), 2);
  EXPECT_EQ(metric_rows(db()), metrics);

  exec("UPDATE jobs SET series_fingerprint = NULL");  // recomputed below
  exec("UPDATE provenance SET git_commit = 'an-older-commit'");
  o = cyclo("run " + with_series("out", "{every: 50, channels: [torque_out]}") + " --db " + db() +
            " --rerun-stale");
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(series(), (std::set<std::string>{"50 [\"t\",\"torque_out\"]"}));
  exec("UPDATE provenance SET git_commit = 'an-older-commit'");
  o = cyclo("run " + study("plain", "  - grid: {contact.damping: [200, 300]}\n") + " --db " + db() +
            " --rerun-stale");
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(series(), (std::set<std::string>{"50 [\"t\",\"torque_out\"]"}));
  EXPECT_EQ(metric_rows(db()), metrics);
}

// A study sweeping the sleeve count asks for a sleeve that some jobs do not have: those
// jobs are served by what they record, not run again at every run.
TEST_F(Runner, AChannelAJobDoesNotRecordIsNotAskedOfIt) {
  const fs::path p = dir_ / "sleeves.yaml";
  std::ofstream(p) << "study: sleeves\ncase: cases/paper.yaml\n"
                   << "set: {solver.t_end: 0.02, metrics.window: [0.01, 0.02]}\n"
                   << "sweep:\n  - grid: {gearbox.sleeves: [16, 20]}\n"
                   << "timeseries: {every: 50, channels: [torque_out, force_ext_20]}\n";
  Output o = cyclo("run " + p.string() + " --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  o = cyclo("run " + p.string() + " --db " + db());
  EXPECT_NE(o.out.find("nothing to run"), std::string::npos) << o.out;
}

TEST_F(Runner, BadInputIsRefusedBeforeAnyJobRuns) {
  struct Bad {
    std::string sweep, args, expect;
  } cases[] = {
      {"  - grid: {profile.point: [1000]}\n", "", "grid.yaml:5:12: unknown key profile.point in the sweep — did you mean profile.points?"},
      {"  - grid: {profile.points: [1000, -4000]}\n", "", "grid.yaml:5:35: profile.points: must be at least 3 (got -4000)"},
      {"  - grid: {contact.damping: [1, 2]}\n", "--set contact.damping=3", "contact.damping is swept by the study"},
      {"  - grid: {contact.damping: [1, 2]}\n", "--set profile.pionts=3", "did you mean profile.points?"},
      {"  - grid: {contact.damping: [1, 2]}\n", "--shard 3/3", "--shard 3/3: expected I/N"},
  };
  for (const auto& bad : cases) {
    const Output o = cyclo("run " + study("grid", bad.sweep) + " --db " + db() + " " + bad.args);
    EXPECT_EQ(o.code, 2) << bad.sweep;
    EXPECT_NE(o.out.find(bad.expect), std::string::npos) << bad.sweep << " gave: " << o.out;
    EXPECT_FALSE(fs::exists(db())) << "a refused study must not create its database";
  }
  const fs::path missing = dir_ / "m.yaml";
  std::ofstream(missing) << "study: m\ncase: nowhere.yaml\nsweep:\n  - grid: {contact.damping: [1]}\n";
  const Output o = cyclo("run " + missing.string() + " --db " + db());
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("m.yaml:2:7: case: cannot read the case file"), std::string::npos) << o.out;
}

TEST_F(Runner, ExpandListsJobsAndRepeats) {
  const Output o = cyclo("expand " + study("e", "  - grid: {contact.damping: [300, 300.0, 200]}\n"));
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("study e: 2 jobs (3 sweep entries, 1 of them repeat another job)"), std::string::npos) << o.out;
}

TEST_F(Runner, StatusCountsJobsPerStudy) {
  ASSERT_EQ(cyclo("run " + study() + " --db " + db() + " -j 2").code, 0);
  const Output o = cyclo("status --db " + db());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("study grid: 6 jobs — 6 done, 0 diverged, 0 failed, 0 pending"), std::string::npos) << o.out;
  EXPECT_EQ(cyclo("status --db " + db() + " --study nope").code, 2);
}

TEST_F(Runner, CtrlCKeepsResultsExits130AndTheNextRunResumes) {
  const std::string s = study("long", "  - grid:\n      contact.damping: {linspace: [200, 300, 8]}\n");
  const pid_t child = start_run(s);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    try {
      if (fs::exists(db()) && count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'") >= 1) break;
    } catch (const std::exception&) {
    }
  }
  const auto sent = std::chrono::steady_clock::now();
  kill(child, SIGINT);
  int status = 0;
  waitpid(child, &status, 0);
  const double stop_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_LT(stop_seconds, 1.5) << "in-flight jobs must be abandoned within about a second";
  const long long kept = count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'");
  EXPECT_GE(kept, 1);
  EXPECT_LT(kept, 8);
  const Output resumed = cyclo("run " + s + " --db " + db() + " -j 2 --set solver.t_end=0.1");
  EXPECT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find(std::to_string(kept) + " already stored"), std::string::npos) << resumed.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 8);
}

TEST_F(Runner, TimeoutFailsTheJobNotTheStudyAndRetryRunsItAgain) {
  // One job of 10 s simulated time (about 11 s of CPU in release) cannot finish in 3 s of
  // wall time; the other, of 0.02 s, finishes well within it also under ASan on a busy machine.
  const std::string s = study("t", "  - list: [{solver.t_end: 10.0, metrics.window: [1.0, 2.0]},"
                                   " {contact.damping: 200}]\n");
  Output o = cyclo("run " + s + " --db " + db() + " -j 2 --job-timeout 3");
  EXPECT_EQ(o.code, 3) << o.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'failed' AND failure_reason LIKE 'timeout%'"), 1);
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 1);
  o = cyclo("run " + s + " --db " + db());
  EXPECT_EQ(o.code, 3) << o.out;  // still failed, not retried
  EXPECT_NE(o.out.find("1 failed before (--retry-failed)"), std::string::npos) << o.out;
  o = cyclo("run " + s + " --db " + db() + " --retry-failed --dry-run");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("would run 1"), std::string::npos) << o.out;
}

TEST_F(Runner, DivergenceIsAResultNotAFailure) {
  // RK2 at twice the paper's step leaves its stability region within milliseconds.
  const std::string s = study("d", "  - grid: {solver.dt: [2.0e-5, 1.0e-5]}\n");
  const Output o = cyclo("run " + s + " --db " + db() + " -j 2");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM v_d WHERE solver_dt = 2e-5 AND status = 'diverged' "
                        "AND converged = 0 AND convergence_time < 0.02"), 1) << o.out;
  EXPECT_EQ(count(db(), "SELECT COUNT(*) FROM jobs WHERE status = 'diverged' AND failure_reason <> ''"), 1);
}
