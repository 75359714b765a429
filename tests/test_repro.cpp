// Reproducibility checks on real databases: an untouched database passes; an altered
// metric, an altered stored case or a missing job is drift, named by job and metric.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>

#include "db/sqlite.h"
#include "tests/command.h"

namespace fs = std::filesystem;
using namespace cyclo;

namespace {

using test::Output;
using test::run_cyclo;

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
    auto q = c.prepare("SELECT job FROM study_jobs ORDER BY idx LIMIT 1");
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
  exec("UPDATE metrics SET value = value * (1 + 1e-15) WHERE job = '" + job + "' AND name = 'torque_out_mean'");
  Output o = run_cyclo("repro --db " + db_ + " -j 2");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find(job.substr(0, 16)), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("torque_out_mean"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("repro: DRIFT — 1 differences in 1 of 4 jobs"), std::string::npos) << o.out;
  // A tolerance lets such a change pass; counts never do.
  o = run_cyclo("repro --db " + db_ + " -j 2 --rtol 1e-12");
  EXPECT_EQ(o.code, 0) << o.out;
  exec("UPDATE metrics SET value = value + 1 WHERE job = '" + job + "' AND name = 'steps'");
  o = run_cyclo("repro --db " + db_ + " -j 2 --rtol 1");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find("steps"), std::string::npos) << o.out;
}

TEST_F(Repro, AlteredStoredCaseIsDrift) {
  const std::string job = first_job();
  exec("UPDATE jobs SET case_json = json_set(case_json, '$.contact.damping', 201) WHERE id = '" + job + "'");
  const Output o = run_cyclo("repro --db " + db_ + " -j 2");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find(job.substr(0, 16)), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("case"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("torque_out_mean"), std::string::npos) << "the re-run itself differs too: " << o.out;
}

TEST_F(Repro, NullEqualsNullAndAgainstComparesDatabases) {
  exec("UPDATE metrics SET value = NULL WHERE name = 'efficiency'");
  const std::string other = db_ + ".other.db";
  fs::copy_file(db_, other, fs::copy_options::overwrite_existing);
  Output o = run_cyclo("repro --db " + db_ + " --against " + other);
  EXPECT_EQ(o.code, 0) << o.out;
  exec("UPDATE jobs SET series_sha256 = 'x' WHERE id = '" + first_job() + "'");
  o = run_cyclo("repro --db " + db_ + " --against " + other);
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find("series_sha256"), std::string::npos) << o.out;
}

TEST_F(Repro, SampleIsDeterministicForASeed) {
  auto picked = [&](const std::string& seed) {
    const Output o = run_cyclo("repro --db " + db_ + " -j 2 --sample 2 --seed " + seed + " --log-level info");
    EXPECT_EQ(o.code, 0) << o.out;
    return o.out.find("re-running 2 jobs") != std::string::npos;
  };
  EXPECT_TRUE(picked("7"));
  // Which jobs: alter one job's metric and see whether a seed's sample notices, twice alike.
  exec("UPDATE metrics SET value = -1 WHERE name = 'torque_out_mean'");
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
