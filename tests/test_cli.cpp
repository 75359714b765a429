// The cyclo command as a user meets it: help, version, bad usage, exit codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "db/sqlite.h"
#include "tests/command.h"
#include "tests/temp_dir.h"

namespace fs = std::filesystem;

namespace {

using cyclo::test::Output;
using cyclo::test::read_text;
using cyclo::test::run_cyclo;
using cyclo::test::shell_quote;

const std::string kPaper = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
const std::string kShort = " --set solver.t_end=0.02 --set 'metrics.window=[0.01, 0.02]'";

// The names in a directory, sorted.
std::vector<std::string> names_in(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// A small SQLite database (not cyclo's: any database must survive).
std::string make_database(const std::string& path) {
  cyclo::sql::Connection c(path, cyclo::sql::Open::create);
  c.exec("CREATE TABLE t (x); INSERT INTO t VALUES (42)");
  return path;
}

// A study of one tiny job (a few milliseconds) in `dir`.
std::string tiny_study(const std::string& dir, const std::string& extra = "") {
  const std::string path = dir + "/tiny.yaml";
  std::ofstream(path) << "study: tiny\ncase: " << kPaper
                      << "\nset: {solver.t_end: 0.002, metrics.window: [0.001, 0.002], "
                         "profile.points: 600}\nsweep:\n  - grid: {contact.damping: [300]}\n"
                      << extra;
  return path;
}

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

// The summary counts the points whose R has the other sign than R_exact: the CSV's count.
// The three-point circle in float at N = 16 000 loses about 712 (MODEL.md §3).
TEST(Cli, ProfileReportsThePointsWithTheWrongSign) {
  const std::string parametric =
      std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper_parametric.yaml";
  const std::string csv = testing::TempDir() + "/cyclo-profile-signs.csv";
  const Output o = run_cyclo("profile " + parametric +
                             " --set profile.points=16000 --set profile.circle3_precision=single -o " + csv);
  ASSERT_EQ(o.code, 0) << o.out;
  const size_t at = o.out.find(" points with the wrong sign");
  ASSERT_NE(at, std::string::npos) << o.out;
  const size_t start = o.out.rfind(' ', at - 1) + 1;
  const int reported = std::stoi(o.out.substr(start, at - start));
  FILE* f = fopen(csv.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char line[512];
  ASSERT_NE(fgets(line, sizeof line, f), nullptr);  // the header
  int wrong = 0;
  while (fgets(line, sizeof line, f)) {
    int i;
    double t, x, y, s, R, R_exact;
    ASSERT_EQ(sscanf(line, "%d,%lf,%lf,%lf,%lf,%lf,%lf", &i, &t, &x, &y, &s, &R, &R_exact), 7) << line;
    wrong += (R < 0) != (R_exact < 0);
  }
  fclose(f);
  EXPECT_EQ(reported, wrong);
  EXPECT_NEAR(wrong, 712, 71);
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

// simulate writes both files through temporaries put in place at the end: a full disk
// (here a file-size limit, which fails the write with EFBIG) leaves the previous run's pair
// whole, and no temporary. It once truncated timeseries.csv beside the old metrics.json.
TEST(Cli, SimulateOnAFullDiskLeavesThePreviousRunWhole) {
  cyclo::test::TempDir tmp;
  const std::string out = tmp.file("out");
  Output o = run_cyclo("simulate " + kPaper + kShort + " -q -o " + out);
  ASSERT_EQ(o.code, 0) << o.out;
  const std::string csv = read_text(out + "/timeseries.csv"), json = read_text(out + "/metrics.json");
  ASSERT_GT(csv.size(), 200'000u);  // far beyond the limit below
  o = cyclo::test::run_shell("ulimit -f 64 && trap '' XFSZ && " + std::string(CYCLO_EXE) +
                             " simulate " + kPaper + kShort +
                             " --set contact.damping=250 -q -o " + out);
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("cyclo: error: " + out + "/timeseries.csv: cannot write the file: File too large"),
            std::string::npos)
      << o.out;
  EXPECT_EQ(read_text(out + "/timeseries.csv"), csv);
  EXPECT_EQ(read_text(out + "/metrics.json"), json);
  EXPECT_EQ(names_in(out), (std::vector<std::string>{"metrics.json", "timeseries.csv"}));
}

// A hard link or a symlink named DIR/timeseries.csv or DIR/metrics.json that leads to a
// database is refused before the run, the database left as it was (it was overwritten, exit 0).
TEST(Cli, SimulateNeverWritesOverADatabase) {
  cyclo::test::TempDir tmp;
  const std::string db = make_database(tmp.file("results.db"));
  const std::string bytes = read_text(db);
  for (const char* name : {"timeseries.csv", "metrics.json"})
    for (const bool hard : {true, false}) {
      const std::string out = tmp.file(std::string("out-") + name + (hard ? "-hard" : "-soft"));
      fs::create_directory(out);
      if (hard)
        fs::create_hard_link(db, out + "/" + name);
      else
        fs::create_symlink(db, out + "/" + name);
      const Output o = run_cyclo("simulate " + kPaper + kShort + " -q -o " + out);
      EXPECT_EQ(o.code, 2) << name << hard << o.out;
      EXPECT_EQ(o.out, "cyclo: error: " + out + "/" + name +
                           " is a SQLite database; cyclo never writes over one\n");
      EXPECT_EQ(read_text(db), bytes) << name << hard;
      EXPECT_EQ(names_in(out), (std::vector<std::string>{name})) << name << hard;
    }
}

// A closed pipe (`| head`) ends a command quietly, exit 0 (it died of SIGPIPE, 141); a full
// standard output is exit 2 with a message, from every command that writes much to it (a
// large expand was "internal error", exit 1; --help > /dev/full was exit 0).
TEST(Cli, AClosedPipeEndsQuietlyAndAFullOutputIsExit2) {
  cyclo::test::TempDir tmp;
  const std::string big = tmp.file("big.yaml");
  std::ofstream(big) << "study: big\ncase: " << kPaper
                     << "\nsweep:\n  - grid: {contact.damping: {linspace: [100, 400, 3000]}}\n";
  const std::string exe = std::string(CYCLO_EXE) + " ";
  const std::string expand = "expand " + big + " --limit 3000";  // 140 kB, beyond a pipe's 64 kB
  const std::string err = tmp.file("stderr.txt"), status = tmp.file("status.txt");
  // `cyclo ARGS | true`: cyclo's exit code and standard error (the pipe takes the output).
  auto into_closed_pipe = [&](const std::string& args) {
    cyclo::test::run_shell("{ " + exe + args + " 2>" + err + "; echo $? >" + status + "; } | true");
    return read_text(status) + read_text(err);
  };
  EXPECT_EQ(into_closed_pipe(expand), "0\n");
  Output o;
  // The first lines reach the reader.
  o = cyclo::test::run_shell(exe + expand + " | head -2");
  EXPECT_EQ(o.out.rfind("study big: 3000 jobs; swept: contact.damping\n", 0), 0u) << o.out;

  // A tiny study run into a database, for status, export and repro's report.
  const std::string study = tiny_study(tmp.file("")), db = tmp.file("tiny.db");
  o = run_cyclo("run " + study + " -j 1 --db " + db);
  ASSERT_EQ(o.code, 0) << o.out;
  for (const std::string& args :
       {expand, std::string("--help"), std::string("--version"), std::string("run --help"),
        "status --db " + db, "export --db " + db + " --study tiny",
        "repro --db " + db + " --against " + db}) {
    o = cyclo::test::run_shell(exe + args + " >/dev/full", err);
    EXPECT_EQ(o.code, 2) << args;
    EXPECT_EQ(o.err, "cyclo: error: standard output: cannot write: No space left on device\n") << args;
    EXPECT_EQ(into_closed_pipe(args), "0\n") << args;
  }
}

// A database argument is a file path, always: SQLite's ":memory:" and URIs ran every job and
// saved nothing (exit 0), `status --db file:x.db` could not find what `run` wrote, an empty
// name meant results.db, a 254-byte name left an empty file.
TEST(Cli, ADatabaseArgumentIsAFilePathAlways) {
  cyclo::test::TempDir tmp;
  const std::string dir = tmp.file("");
  const std::string in_dir = "cd " + shell_quote(dir) + " && " + CYCLO_EXE + " ";
  const std::string study = tiny_study(dir);
  for (const std::string name : {":memory:", "file:m.db?mode=memory", "file:x.db"}) {
    Output o = cyclo::test::run_shell(in_dir + "run tiny.yaml -j 1 --db " + shell_quote(name));
    EXPECT_EQ(o.code, 0) << o.out;
    EXPECT_TRUE(fs::is_regular_file(dir + name)) << name;
    o = cyclo::test::run_shell(in_dir + "status --db " + shell_quote(name));
    EXPECT_EQ(o.code, 0) << o.out;
    EXPECT_NE(o.out.find("study tiny: 1 jobs — 1 done"), std::string::npos) << name << o.out;
    o = cyclo::test::run_shell(in_dir + "run tiny.yaml -j 1 --db " + shell_quote(name));
    EXPECT_NE(o.out.find("1 already stored; nothing to run"), std::string::npos) << name << o.out;
  }
  // A study's db: is a path too.
  std::ofstream(dir + "db.yaml") << read_text(study) << "db: ':memory:'\n";
  fs::remove(dir + ":memory:");
  EXPECT_EQ(cyclo::test::run_shell(in_dir + "run db.yaml -j 1").code, 0);
  EXPECT_TRUE(fs::is_regular_file(dir + ":memory:"));

  // The files there but for the -wal and -shm a reader may leave.
  auto databases = [&] {
    std::vector<std::string> names = names_in(dir);
    std::erase_if(names, [](const std::string& n) { return n.ends_with("-wal") || n.ends_with("-shm"); });
    return names;
  };
  const auto before = databases();
  for (const std::string args :
       {"run tiny.yaml --db ''", "run tiny.yaml --dry-run --db ''", "status --db ''",
        "export --db '' --study tiny", "repro --db ''", "repro --db x.db --against ''",
        "merge '' x.db", "merge out.db ''", "slurm tiny.yaml --db ''"}) {
    const Output o = cyclo::test::run_shell(in_dir + args);
    EXPECT_EQ(o.code, 2) << args << o.out;
    EXPECT_NE(o.out.find(": expected the name of a database file, got an empty one"), std::string::npos)
        << args << o.out;
  }
  const std::string long_name(248, 'a');  // its -journal: 256 bytes
  for (const std::string args : {"run tiny.yaml -j 1 --db ", "run tiny.yaml --dry-run --db ",
                                 "merge ", "slurm tiny.yaml --db "}) {
    const Output o = cyclo::test::run_shell(in_dir + args + long_name + (args == "merge " ? " file:x.db" : ""));
    EXPECT_EQ(o.code, 2) << args << o.out;
    EXPECT_NE(o.out.find(long_name + ": a file name of 248 bytes, too long for the NAME-journal"),
              std::string::npos)
        << args << o.out;
  }
  EXPECT_EQ(databases(), before);  // nothing made
  EXPECT_EQ(run_cyclo("run " + study + " -j 1 --db " + dir + std::string(247, 'a')).code, 0);
}
