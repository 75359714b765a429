// Reproducibility checks on real databases: an untouched database passes; an altered
// metric, an altered stored case or a missing job is drift, named by job and metric.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <set>

#include "db/sqlite.h"
#include "tests/command.h"

namespace fs = std::filesystem;
using namespace cyclo;

namespace {

using test::Output;
using test::run_cyclo;
using test::run_shell;

// One stored study of four short jobs, shared by the tests (each test copies it).
class Repro : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("cyclo-repro-" + std::to_string(getpid()));
    fs::create_directories(dir_ / "cases");
    fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml", dir_ / "cases/paper.yaml");
    std::ofstream(dir_ / "s.yaml") << "study: s\ncase: cases/paper.yaml\n"
                                      "set: {solver.t_end: 0.02, metrics.window: [0.01, 0.02]}\n"
                                      "sweep:\n  - grid: {contact.damping: [200, 250, 300, 350]}\n";
    const Output o = run_cyclo("run " + (dir_ / "s.yaml").string() + " --db " + (dir_ / "base.db").string() + " -j 2");
    ASSERT_EQ(o.code, 0) << o.out;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override {
    db_ = (dir_ / (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".db")).string();
    fs::copy_file(dir_ / "base.db", db_, fs::copy_options::overwrite_existing);
  }
  void exec(const std::string& sql) {
    sql::Connection c(db_, sql::Open::read_write);
    c.exec(sql);
  }
  std::string first_job() {
    sql::Connection c(db_, sql::Open::read_only);
    auto q = c.prepare(
        "SELECT j.hash FROM study_jobs sj JOIN jobs j ON j.id = sj.job ORDER BY sj.idx LIMIT 1");
    q.step();
    return q.text(0);
  }
  static fs::path dir_;
  std::string db_;
};
fs::path Repro::dir_;

}  // namespace

TEST_F(Repro, UntouchedDatabasePasses) {
  const Output o = run_cyclo("repro --db " + db_ + " -j 2");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("repro: OK — 4 jobs bit-identical"), std::string::npos) << o.out;
}

TEST_F(Repro, AlteredMetricIsDriftNamingJobAndMetric) {
  const std::string job = first_job();
  const std::string row = " WHERE hash = '" + job + "'";
  exec("UPDATE jobs SET m_torque_out_mean = m_torque_out_mean * (1 + 1e-15)" + row);
  Output o = run_cyclo("repro --db " + db_ + " -j 2");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find(job.substr(0, 16)), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("torque_out_mean"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("repro: DRIFT — 1 differences in 1 of 4 jobs"), std::string::npos) << o.out;
  // A tolerance lets such a change pass; counts never do.
  o = run_cyclo("repro --db " + db_ + " -j 2 --rtol 1e-12");
  EXPECT_EQ(o.code, 0) << o.out;
  exec("UPDATE jobs SET m_steps = m_steps + 1" + row);
  o = run_cyclo("repro --db " + db_ + " -j 2 --rtol 1");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find("steps"), std::string::npos) << o.out;
}

TEST_F(Repro, AlteredStoredCaseIsDrift) {
  const std::string job = first_job();
  exec("UPDATE jobs SET case_diff = json_set(case_diff, '$.contact.damping', 201) WHERE hash = '" + job + "'");
  const Output o = run_cyclo("repro --db " + db_ + " -j 2");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find(job.substr(0, 16)), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("case"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("torque_out_mean"), std::string::npos) << "the re-run itself differs too: " << o.out;
}

TEST_F(Repro, NullEqualsNullAndAgainstComparesDatabases) {
  exec("UPDATE jobs SET m_efficiency = NULL");
  const std::string other = db_ + ".other.db";
  fs::copy_file(db_, other, fs::copy_options::overwrite_existing);
  Output o = run_cyclo("repro --db " + db_ + " --against " + other);
  EXPECT_EQ(o.code, 0) << o.out;
  exec("UPDATE jobs SET series_fingerprint = 'x' WHERE hash = '" + first_job() + "'");
  o = run_cyclo("repro --db " + db_ + " --against " + other);
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find("series_fingerprint"), std::string::npos) << o.out;
}

TEST_F(Repro, SampleIsDeterministicForASeed) {
  auto picked = [&](const std::string& seed) {
    const Output o = run_cyclo("repro --db " + db_ + " -j 2 --sample 2 --seed " + seed + " --log-level info");
    EXPECT_EQ(o.code, 0) << o.out;
    return o.out.find("re-running 2 jobs") != std::string::npos;
  };
  EXPECT_TRUE(picked("7"));
  // Which jobs: alter one job's metric and see whether a seed's sample notices, twice alike.
  exec("UPDATE jobs SET m_torque_out_mean = -1");
  for (const char* seed : {"1", "2", "3"}) {
    const Output a = run_cyclo("repro --db " + db_ + " --sample 2 --seed " + std::string(seed));
    const Output b = run_cyclo("repro --db " + db_ + " --sample 2 --seed " + std::string(seed));
    EXPECT_EQ(a.out, b.out);
    EXPECT_NE(a.out.find("in 2 of 2 jobs"), std::string::npos) << a.out;
  }
}

TEST_F(Repro, BadInputIsExit2) {
  EXPECT_EQ(run_cyclo("repro").code, 2);
  EXPECT_EQ(run_cyclo("repro --db /nonexistent.db").code, 2);
  EXPECT_EQ(run_cyclo("repro --db " + db_ + " --study nope").code, 2);
  EXPECT_EQ(run_cyclo("repro --golden /nonexistent.csv").code, 2);
}

TEST_F(Repro, AGoldenFileWithABadIndexIsExit2NamingTheLine) {
  const std::string golden = db_ + ".golden.csv";
  for (const std::string index : {"abc", "99999999999999999999", "-1"}) {
    std::ofstream(golden) << "# study: ok.yaml\njob,index,quantity,value\n"
                          << std::string(64, 'a') << "," << index << ",status,done\n";
    const Output o = run_cyclo("repro --golden " + golden);
    EXPECT_EQ(o.code, 2) << o.out;
    EXPECT_NE(o.out.find(golden + ":3: index: expected a non-negative integer, got '" + index + "'"),
              std::string::npos)
        << o.out;
  }
}

TEST_F(Repro, AJobIdThatIsNotAHashIsADamagedDatabase) {
  exec("UPDATE jobs SET hash = 'not-hex' WHERE hash = '" + first_job() + "'");
  for (const std::string& args : {std::string(" --sample 1"), std::string(), " --against " + db_}) {
    const Output o = run_cyclo("repro --db " + db_ + args);
    EXPECT_EQ(o.code, 2) << args << ": " << o.out;
    EXPECT_NE(o.out.find("job id 'not-hex' is not a job hash (64 hex digits)"), std::string::npos)
        << o.out;
  }
}

TEST_F(Repro, AnUnknownStudyOrNoJobInCommonIsRefused) {
  Output o = run_cyclo("repro --db " + db_ + " --against " + db_ + " --study typo");
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("no study 'typo' (studies: s)"), std::string::npos) << o.out;
  const std::string other = db_ + ".other.db";
  fs::copy_file(db_, other, fs::copy_options::overwrite_existing);
  {
    sql::Connection c(other, sql::Open::read_write);
    c.exec("UPDATE jobs SET status = 'pending'");
  }
  o = run_cyclo("repro --db " + db_ + " --against " + other);
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("no finished jobs in common, nothing compared"), std::string::npos) << o.out;
}

TEST_F(Repro, ToleranceInputsAreRefusedSayingWhereAndWhat) {
  const std::string tol = db_ + ".tol.yaml";
  const std::pair<std::string, std::string> files[] = {
      {"torque_out_mean: 5\n",
       ":1:18: torque_out_mean: expected a map {rtol: X, atol: Y, margin: M}"},
      {"torque_mean: {rtol: 1}\n", ":1:1: 'torque_mean': not a metric; expected one of converged,"},
      {"torque_out_std: {rtol: 1e-3}\ntorque_out_mean: {rtol: abc}\n",
       ":2:25: torque_out_mean.rtol: expected a finite number >= 0, got 'abc'"},
      {"torque_out_mean: {rtol: .nan}\n", ":1:25: torque_out_mean.rtol: expected a finite number >= 0"},
      {"torque_out_mean: {rtl: 1}\n",
       ":1:19: torque_out_mean.rtl: unknown key, expected rtol, atol or margin"},
      {"torque_out_mean: {margin: -1}\n",
       ":1:27: torque_out_mean.margin: expected a finite number >= 0, got '-1'"},
      {"steps: {atol: 1}\n", ":1:1: steps: a count or flag, always compared exactly"},
      // The bounds of every YAML file cyclo reads (runner/yaml_load.h).
      {"torque_out_mean: " + std::string(150, '[') + std::string(150, ']') + "\n",
       ":1:117: lists and maps nested deeper than 100 levels"},
  };
  for (const auto& [text, message] : files) {
    std::ofstream(tol) << text;
    const Output o = run_cyclo("repro --db " + db_ + " --against " + db_ + " --tolerances " + tol);
    EXPECT_EQ(o.code, 2) << text << o.out;
    EXPECT_NE(o.out.find(tol + message), std::string::npos) << o.out;
  }
  const std::pair<std::string, std::string> options[] = {
      {"--rtol nan", "--rtol: expected a finite number >= 0, got 'nan'"},
      {"--rtol -1", "--rtol: expected a finite number >= 0, got '-1'"},
      {"--atol inf", "--atol: expected a finite number >= 0, got 'inf'"},
      {"--seed -1 --sample 1", "--seed: expected a whole number >= 0, got '-1'"},
  };
  for (const auto& [option, message] : options) {
    const Output o = run_cyclo("repro --db " + db_ + " --against " + db_ + " " + option);
    EXPECT_EQ(o.code, 2) << option << ": " << o.out;
    EXPECT_NE(o.out.find(message), std::string::npos) << o.out;
  }
  EXPECT_EQ(run_cyclo("repro --db " + db_ + " --against " + db_ + " --rtol 1e-9 --atol 0").code, 0);
}

// As another user (root may write anywhere): a database in a directory that user cannot
// write to is read by every command; one whose -wal holds commits cannot be, and says why.
TEST_F(Repro, ADatabaseInAReadOnlyDirectoryIsRead) {
  if (geteuid() != 0 || run_shell("runuser -u nobody -- true").code != 0)
    GTEST_SKIP() << "needs root and runuser to act as the user nobody";
  const fs::path ro = dir_ / "rodir", out = dir_ / "out";
  fs::create_directories(ro);
  fs::create_directories(out);
  fs::permissions(out, fs::perms::all);
  fs::copy_file(db_, ro / "r1.db");
  {  // a copy taken while a writer is open: its last commit is still in the -wal only
    sql::Connection c(db_, sql::Open::read_write);
    c.exec("PRAGMA wal_autocheckpoint = 0; UPDATE jobs SET thread = 99");
    fs::copy_file(db_, ro / "w.db");
    fs::copy_file(db_ + "-wal", ro / "w.db-wal");
  }
  fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                          fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const std::string nobody = "runuser -u nobody -- " + std::string(CYCLO_EXE) + " ";
  const std::string r1 = (ro / "r1.db").string();
  Output o = run_shell(nobody + "status --db " + r1);
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("4 done"), std::string::npos) << o.out;
  o = run_shell(nobody + "export --db " + r1 + " --study s");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(o.out.starts_with("idx,job,status,contact_damping,")) << o.out;
  o = run_shell(nobody + "repro --db " + r1 + " --against " + r1);
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("repro: OK — 4 jobs bit-identical"), std::string::npos) << o.out;
  o = run_shell(nobody + "merge " + (out / "m.db").string() + " " + r1);
  EXPECT_EQ(o.code, 0) << o.out;
  std::set<std::string> files;
  for (const auto& f : fs::directory_iterator(ro)) files.insert(f.path().filename().string());
  EXPECT_EQ(files, (std::set<std::string>{"r1.db", "w.db", "w.db-wal"}));
  o = run_shell(nobody + "status --db " + (ro / "w.db").string());
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("cannot create " + (ro / "w.db").string() + "-shm: the directory is read-only"),
            std::string::npos)
      << o.out;
  fs::permissions(ro, fs::perms::owner_all, fs::perm_options::add);
}
