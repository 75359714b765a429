// Several cyclo runs on one database, and storage faults, through the real binary: two
// processes share a study's jobs (each simulated once), two studies sharing jobs keep both
// their time series, a full disk stops a run keeping every stored job (the fault-injecting
// VFS of db/fault_vfs.cpp: deterministic, no file system to fill), and a run killed at
// random moments, alone or beside another, never loses or corrupts a result.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include "db/sqlite.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

namespace cyclo {
namespace {

namespace fs = std::filesystem;
using test::Output;
using test::run_cyclo;
using test::run_shell;
using test::shell_quote;

class Shared : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml", dir.file("paper.yaml"));
  }
  // A study of `n` short jobs (damping n values), with an optional time-series request.
  std::string study(const std::string& name, int n, const std::string& series = "",
                    double t_end = 0.005) {
    const std::string path = dir.file(name + ".yaml");
    std::ofstream(path) << "study: " << name << "\ncase: paper.yaml\n"
                        << fmt::format("set: {{solver.t_end: {0}, metrics.window: [{1}, {0}], "
                                       "profile.points: 500}}\n",
                                       t_end, t_end / 2)
                        << "sweep:\n  - grid: {contact.damping: {range: [100, " << 100 + 10 * n
                        << ", 10]}}\n"
                        << (series.empty() ? "" : "timeseries: " + series + "\n");
    return path;
  }
  long long count(const std::string& query) {
    sql::Connection c(db, sql::Open::read_only);
    auto q = c.prepare(query);
    q.step();
    return q.integer(0);
  }
  std::string text(const std::string& query) {
    sql::Connection c(db, sql::Open::read_only);
    auto q = c.prepare(query);
    return q.step() ? q.text(0) : "";
  }
  // The "ran N" of a run's summary line.
  static long long ran(const std::string& out) {
    const size_t at = out.find("; ran ");
    return at == std::string::npos ? 0 : std::stoll(out.substr(at + 6));
  }
  test::TempDir dir;
  std::string db = dir.file("r.db");
};

// Two processes of -j 1 started together on one 40-job study: every job is claimed by one
// of them, so each is simulated exactly once, and both end with the study complete.
TEST_F(Shared, TwoRunsOfOneStudySimulateEachJobOnce) {
  const std::string s = study("forty", 40);
  const std::string cmd = std::string(CYCLO_EXE) + " run " + shell_quote(s) + " --db " +
                          shell_quote(db) + " -j 1";
  const Output both = run_shell("( " + cmd + " > " + dir.file("a.txt") + " 2>&1 & " + cmd +
                                " > " + dir.file("b.txt") + " 2>&1 & wait )");
  ASSERT_EQ(both.code, 0) << both.out;
  const std::string a = test::read_text(dir.file("a.txt")), b = test::read_text(dir.file("b.txt"));
  EXPECT_EQ(ran(a) + ran(b), 40) << a << "\n" << b;
  EXPECT_EQ(count("SELECT count(*) FROM v_forty WHERE status = 'done'"), 40);
  EXPECT_EQ(count("SELECT count(*) FROM claims"), 0);
  // Run again: nothing left to do for either.
  EXPECT_NE(run_cyclo("run " + s + " --db " + db).out.find("nothing to run"), std::string::npos);
}

// Two studies sharing their jobs, run at the same time with different time-series requests:
// the job each computes first is left to it by the other, which then stores the series at
// the finer sampling of both with both channels. Neither loses its series.
TEST_F(Shared, TwoStudiesSharingJobsKeepBothTimeSeries) {
  const std::string a = study("a", 12, "{every: 100, channels: [torque_out]}");
  const std::string b = study("b", 12, "{every: 40, channels: [torque_in]}");
  auto cmd = [&](const std::string& s, const std::string& out) {
    return std::string(CYCLO_EXE) + " run " + shell_quote(s) + " --db " + shell_quote(db) +
           " -j 1 > " + shell_quote(out) + " 2>&1";
  };
  const Output both =
      run_shell("( " + cmd(a, dir.file("a.txt")) + " & " + cmd(b, dir.file("b.txt")) + " & wait )");
  ASSERT_EQ(both.code, 0) << both.out;
  EXPECT_EQ(count("SELECT count(*) FROM jobs"), 12);  // one set of jobs
  EXPECT_EQ(count("SELECT count(*) FROM timeseries WHERE every = 20 AND columns_json IN "
                  "('[\"t\",\"torque_out\",\"torque_in\"]', '[\"t\",\"torque_in\",\"torque_out\"]')"),
            12)
      << test::read_text(dir.file("a.txt")) << test::read_text(dir.file("b.txt"));
  for (const std::string& s : {a, b})
    EXPECT_NE(run_cyclo("run " + s + " --db " + db).out.find("nothing to run"), std::string::npos);
}

// A full disk stops the run at once with its own exit code; every job stored before is
// whole, the others stay pending, and the next run (with space again) does just those.
TEST_F(Shared, AFullDiskStopsTheRunKeepingEveryStoredJob) {
  const std::string s = study("ten", 10);
  Output o;
  long long done = 0;
  // Byte budgets that fall inside the run (what SQLite writes per job is the same for this
  // build every time: the outcome is deterministic; the new file's schema alone, in 16 KiB
  // pages, takes about half a megabyte).
  for (long long budget : {600000LL, 900000LL, 1200000LL, 1600000LL, 2400000LL, 3600000LL}) {
    fs::remove(db), fs::remove(db + "-wal"), fs::remove(db + "-shm");
    o = run_shell(fmt::format("CYCLO_TEST_DISK_FULL_AFTER={} {} run {} --db {} -j 1", budget,
                              CYCLO_EXE, shell_quote(s), shell_quote(db)));
    done = fs::exists(db) ? count("SELECT count(*) FROM jobs WHERE status = 'done'") : 0;
    if (done > 0 && done < 10) break;
  }
  ASSERT_GT(done, 0) << o.out;
  ASSERT_LT(done, 10) << o.out;
  EXPECT_EQ(o.code, 4) << o.out;
  EXPECT_NE(o.out.find("disk full"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("every job stored before is kept"), std::string::npos) << o.out;
  EXPECT_EQ(text("PRAGMA integrity_check"), "ok");
  EXPECT_EQ(count("SELECT count(*) FROM v_ten WHERE status = 'done' AND steps = 500 AND "
                  "torque_out_mean IS NOT NULL"),
            done);
  EXPECT_EQ(count("SELECT count(*) FROM v_ten WHERE status = 'pending'"), 10 - done);
  const Output again = run_cyclo("run " + s + " --db " + db + " -j 2");
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_EQ(ran(again.out), 10 - done) << again.out;
  EXPECT_EQ(count("SELECT count(*) FROM v_ten WHERE status = 'done'"), 10);
}

TEST_F(Shared, AFullDiskWhenTheFileIsMadeSaysDiskFull) {
  const Output o = run_shell(fmt::format("CYCLO_TEST_DISK_FULL_AFTER=0 {} run {} --db {}",
                                         CYCLO_EXE, shell_quote(study("ten", 10)), shell_quote(db)));
  EXPECT_EQ(o.code, 4) << o.out;
  EXPECT_NE(o.out.find("disk full (no space left on the device)"), std::string::npos) << o.out;
  EXPECT_EQ(o.out.find("disk I/O error"), std::string::npos) << o.out;
}

// Crash consistency: runs killed with SIGKILL at moments drawn from a fixed seed (20 kills,
// the last 8 of them while a second process works on the same study), then checked each
// time: the file is sound, no finished job is lost, every finished job is whole; in the
// end the results equal an uninterrupted run's, bit for bit (metrics, series fingerprint,
// series).
TEST_F(Shared, KilledRunsNeverLoseOrCorruptAResult) {
  const std::string s = study("crash", 24, "{every: 50, channels: [torque_out, torque_in]}", 0.01);
  const std::string reference = dir.file("reference.db");
  ASSERT_EQ(run_cyclo("run " + s + " --db " + reference + " -j 2").code, 0);
  auto start = [&] {
    const pid_t child = fork();
    if (child == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      dup2(devnull, STDOUT_FILENO), dup2(devnull, STDERR_FILENO);
      execl(CYCLO_EXE, "cyclo", "run", s.c_str(), "--db", db.c_str(), "-j", "2",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    return child;
  };
  std::mt19937 rng(20261217);
  std::uniform_int_distribution<int> delay_ms(50, 900);
  long long done_before = 0;
  int kills = 0;
  for (int round = 0; round < 20; ++round) {
    const bool two = round >= 12;
    const pid_t a = start(), b = two ? start() : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    for (pid_t p : {a, b}) {
      if (p < 0) continue;
      kills += kill(p, SIGKILL) == 0;
      waitpid(p, nullptr, 0);
    }
    if (!fs::exists(db)) continue;
    ASSERT_EQ(text("PRAGMA integrity_check"), "ok") << "round " << round;
    const long long done = count("SELECT count(*) FROM jobs WHERE status = 'done'");
    EXPECT_GE(done, done_before) << "round " << round;
    done_before = done;
    EXPECT_EQ(count("SELECT count(*) FROM v_crash v JOIN jobs j ON j.hash = v.job LEFT JOIN "
                    "timeseries t ON t.job = j.id WHERE v.status = 'done' AND (v.steps IS NULL "
                    "OR v.torque_out_mean IS NULL OR t.job IS NULL OR j.series_fingerprint IS "
                    "NULL)"),
              0)
        << "round " << round;
  }
  EXPECT_GE(kills, 20);
  // Finish uninterrupted: the same bits as the reference.
  ASSERT_EQ(run_cyclo("run " + s + " --db " + db + " -j 2").code, 0);
  auto rows = [&](const std::string& path) {
    sql::Connection c(path, sql::Open::read_only);
    auto q = c.prepare(
        "SELECT v.*, j.series_fingerprint, t.every, t.columns_json, hex(t.data) FROM v_crash v "
        "JOIN jobs j ON j.hash = v.job JOIN timeseries t ON t.job = j.id ORDER BY v.idx");
    std::vector<std::string> out;
    while (q.step()) {
      std::string row;
      for (int i = 0; i < q.columns(); ++i)
        row += (q.type(i) == SQLITE_FLOAT ? fmt::format("{}", q.real(i)) : q.text(i)) + "|";
      out.push_back(row);
    }
    return out;
  };
  const auto want = rows(reference);
  EXPECT_EQ(want.size(), 24u);
  EXPECT_TRUE(rows(db) == want);
}

}  // namespace
}  // namespace cyclo
