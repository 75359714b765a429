// The cyclo command as a user meets it: help, version, bad usage, exit codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "tests/command.h"

namespace {

using cyclo::test::Output;
using cyclo::test::run_cyclo;

}  // namespace

TEST(Cli, VersionNamesCommitCompilerAndFlags) {
  const Output o = run_cyclo("--version");
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("cyclo 0."), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("commit "), std::string::npos);
  EXPECT_NE(o.out.find("compiler: GNU"), std::string::npos);
  EXPECT_NE(o.out.find("-ffp-contract=off"), std::string::npos);
  EXPECT_NE(o.out.find("Eigen 3."), std::string::npos);
}

TEST(Cli, HelpListsEveryCommand) {
  const Output o = run_cyclo("--help");
  EXPECT_EQ(o.code, 0);
  for (const char* c :
       {"profile", "simulate", "run", "expand", "status", "repro", "merge", "export", "slurm"})
    EXPECT_NE(o.out.find(c), std::string::npos) << c;
}

// `cyclo help` is `cyclo --help`; `cyclo help COMMAND` is `cyclo COMMAND --help`.
TEST(Cli, HelpIsACommandToo) {
  const Output all = run_cyclo("--help");
  Output o = run_cyclo("help");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(o.out, all.out);
  o = run_cyclo("help run");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(o.out, run_cyclo("run --help").out);
  EXPECT_NE(o.out.find("--dry-run"), std::string::npos) << o.out;
}

// A bisection tolerance coarser than a quarter of the mean parameter spacing would let
// neighbouring points coincide; one below 1e-15 would never finish.
TEST(Cli, ProfileRefusesABisectionToleranceOutOfItsBounds) {
  const std::string paper = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
  Output o = run_cyclo("profile " + paper + " --set profile.bisection_tol=0.5 -o /dev/null");
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("profile.bisection_tol: must be less than pi / (2 profile.points) = "
                       "0.000392699 (got 0.5)"),
            std::string::npos)
      << o.out;
  o = run_cyclo("profile " + paper + " --set profile.bisection_tol=1e-300 -o /dev/null");
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("profile.bisection_tol: must be at least 1e-15"), std::string::npos) << o.out;
  o = run_cyclo("profile " + paper + " --set profile.bisection_tol=1e-15 -o /dev/null");
  EXPECT_EQ(o.code, 0) << o.out;
}

TEST(Cli, BadCommandOrOptionIsExit2WithUsage) {
  Output o = run_cyclo("frobnicate");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("unknown command 'frobnicate' (commands: profile, simulate, run,"),
            std::string::npos)
      << o.out;
  o = run_cyclo("profile --no-such-option x.yaml");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("Usage"), std::string::npos) << o.out;
  EXPECT_EQ(run_cyclo("").code, 2);
  EXPECT_EQ(run_cyclo("--log-level loud profile x.yaml").code, 2);
}

// Counts and limits are refused in plain words before anything runs, not wrapped around
// (-j -5 meant "all cores", a timeout of 9999999999 s overflowed the clock, --shard's N
// wrapped to another number).
TEST(Cli, OutOfRangeCountsAreRefusedWithTheRange) {
  const std::string demo = std::string(CYCLO_SOURCE_DIR) + "/studies/demo.yaml";
  const struct {
    std::string args, message;
  } cases[] = {
      {"run " + demo + " --dry-run -j -5", "--jobs: expected an integer from 1 to 1024, got '-5'"},
      {"run " + demo + " --dry-run -j 2000000000", "--jobs: expected an integer from 1 to 1024"},
      {"run " + demo + " --dry-run -j 2x", "--jobs: expected an integer from 1 to 1024, got '2x'"},
      {"run " + demo + " --dry-run --job-timeout 9999999999",
       "--job-timeout: expected an integer from 1 to 315360000"},
      {"run " + demo + " --dry-run --shard 1/99999999999",
       "--shard 1/99999999999: expected I/N with 0 <= I < N <= 1000000"},
      {"run " + demo + " --dry-run --shard 3/3", "--shard 3/3: expected I/N"},
      {"run " + demo + " --dry-run --shard 1/3x", "--shard 1/3x: expected I/N"},
      {"expand " + demo + " --limit -3", "--limit: expected an integer from 0 to 1000000000"},
      {"expand " + demo + " --max-jobs 0", "--max-jobs: expected an integer from 1"},
      {"status --top -1", "--top: expected an integer from 0 to 1000000, got '-1'"},
      {"slurm " + demo + " --tasks 0", "--tasks: expected an integer from 1 to 1000000, got '0'"},
      {"slurm " + demo + " --cpus-per-task 0", "--cpus-per-task: expected an integer from 1 to 1024"},
      {"slurm " + demo + " --jobs-per-task -2", "--jobs-per-task: expected an integer from 1"},
      {"slurm " + demo + " --db /tmp/", "--db /tmp/: a directory; expected the merged database's file"},
      {"repro --db x.db -j -3", "--jobs: expected an integer from 1 to 1024, got '-3'"},
      {"repro --db x.db -j 0", "--jobs: expected an integer from 1 to 1024, got '0'"},
      {"repro --db x.db --sample -2", "--sample: expected an integer from 1 to"},
      {"repro --db x.db --sample 0", "--sample: expected an integer from 1 to"},
      {"repro --db x.db --sample 2.5", "--sample: expected an integer from 1 to"},
  };
  for (const auto& c : cases) {
    const Output o = run_cyclo(c.args);
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.out;
    EXPECT_NE(o.out.find(c.message), std::string::npos) << c.args << "\n" << o.out;
  }
}

TEST(Cli, ProfileRefusesBadCaseWithItsPlace) {
  const std::string paper = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
  const Output o = run_cyclo("profile " + paper + " --set profile.point=600");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("unknown key profile.point — did you mean profile.points?"),
            std::string::npos)
      << o.out;
  EXPECT_EQ(run_cyclo("profile /nonexistent.yaml").code, 2);
}

TEST(Cli, ProfileWritesOneRowPerPointWithItsColumns) {
  const std::string paper = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
  const std::string csv = testing::TempDir() + "/cyclo-profile.csv";
  const Output o = run_cyclo("profile " + paper + " --set profile.points=600 -o " + csv);
  ASSERT_EQ(o.code, 0) << o.out;
  // The summary names N, the length of eq. 1's closed curve and the concave share.
  EXPECT_NE(o.out.find("profile: 600 points (arc_length, curvature fd), length 0.415426 m"), std::string::npos)
      << o.out;
  FILE* f = fopen(csv.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char line[512];
  ASSERT_NE(fgets(line, sizeof line, f), nullptr);
  EXPECT_STREQ(line, "i,t,x,y,s,R,R_exact\n");
  int rows = 0;
  double last_s = -1, r_min = 1, r_max = 0;
  while (fgets(line, sizeof line, f)) {
    int i;
    double t, x, y, s, R, R_exact;
    ASSERT_EQ(sscanf(line, "%d,%lf,%lf,%lf,%lf,%lf,%lf", &i, &t, &x, &y, &s, &R, &R_exact), 7) << line;
    EXPECT_EQ(i, rows++);
    EXPECT_GT(s, last_s);  // arc length grows along the profile
    last_s = s;
    const double r = std::sqrt(x * x + y * y);
    r_min = std::min(r_min, r), r_max = std::max(r_max, r);
    EXPECT_LE(std::fabs(R), 1.0);  // bounded by stiffness.r_max
  }
  fclose(f);
  EXPECT_EQ(rows, 600);
  // The wheel's radius runs between the pit and the lobe tip (MODEL.md §1).
  EXPECT_NEAR(r_min, 0.0552, 2e-5);
  EXPECT_NEAR(r_max, 0.0608, 2e-6);
}

// A result that cannot be written is an error, not a silent exit 0 (stdout on a full disk).
TEST(Cli, AFullStandardOutputIsAnError) {
  const std::string demo = std::string(CYCLO_SOURCE_DIR) + "/studies/demo.yaml";
  const std::string err = testing::TempDir() + "/cyclo-full-stderr.txt";
  for (const std::string& args : {"expand " + demo, "slurm " + demo}) {
    const Output o =
        cyclo::test::run_shell(std::string(CYCLO_EXE) + " " + args + " >/dev/full", err);
    EXPECT_EQ(o.code, 2) << args;
    EXPECT_NE(o.err.find("standard output: cannot write: No space left on device"),
              std::string::npos)
        << args << ": " << o.err;
  }
}

// An empty file is a new database to `run`, and so to its dry run.
TEST(Cli, DryRunTakesAnEmptyFileAsANewDatabase) {
  const std::string db = testing::TempDir() + "/cyclo-empty.db";
  std::FILE* f = std::fopen(db.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fclose(f);
  const Output o =
      run_cyclo("run " + std::string(CYCLO_SOURCE_DIR) + "/studies/demo.yaml --dry-run --db " + db);
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("30 jobs, 0 already stored; would run 30"), std::string::npos) << o.out;
  std::remove(db.c_str());
}
