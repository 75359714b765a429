// Scale-out: the job-array and merge scripts `cyclo slurm` writes, and shards without Slurm
// (plain `cyclo run --shard I/N`, and the generated scripts run by bash as Slurm would),
// merged and compared with the same study run in one piece. The real cluster is
// tests/slurm/integration.sh (label slow).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "db/sqlite.h"
#include "tests/command.h"

namespace fs = std::filesystem;

namespace {

using cyclo::test::Output;
using cyclo::test::shell_quote;

std::string read(const fs::path& p) { return cyclo::test::read_text(p.string()); }

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const std::string kSmall = std::string(CYCLO_SOURCE_DIR) + "/studies/slurm_small.yaml";

class Slurm : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cyclo-slurm-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  Output cyclo(const std::string& args) {
    return cyclo::test::run_shell(std::string(CYCLO_EXE) + " " + args, (dir_ / "stderr.txt").string());
  }
  Output bash(const std::string& env, const fs::path& script) {
    return cyclo::test::run_shell(
        "env -u SLURM_TMPDIR -u SLURM_CPUS_PER_TASK " + env + " bash " + shell_quote(script.string()),
        (dir_ / "stderr.txt").string());
  }
  // The array script (before the merge script that follows it on standard output).
  static std::string array_part(const std::string& out) {
    return out.substr(0, out.find("\n# ---- the merge job"));
  }
  static std::string merge_part(const std::string& out) {
    const size_t at = out.find("\n# ---- the merge job");
    return at == std::string::npos ? "" : out.substr(at);
  }
  // A study of `n` jobs beside the paper case.
  std::string big_study(int n) {
    const fs::path p = dir_ / "big.yaml";
    std::ofstream(p) << "study: big\ncase: " << CYCLO_SOURCE_DIR
                     << "/studies/cases/paper.yaml\nsweep:\n  - grid: {contact.damping: "
                        "{linspace: [100, 400, "
                     << n << "]}}\n";
    return p.string();
  }

  fs::path dir_;
};

// Every row of the tables that hold results, as text; REAL values in hexadecimal (%a), so
// that equal rows are bit-identical. Run-specific columns (times, host, thread, provenance)
// are left out: they differ between two runs of the same job.
std::vector<std::string> results(const fs::path& db) {
  cyclo::sql::Connection c(db.string(), cyclo::sql::Open::read_only);
  std::vector<std::string> rows;
  for (const char* q :
       {"SELECT 'job', j.hash, coalesce(b.case_json, ''), j.case_diff, j.status, j.failure_reason, "
        "j.end_time, j.series_fingerprint FROM jobs j LEFT JOIN cases b ON b.id = j.base",
        "SELECT 'study_job', s.name, sj.idx, j.hash, sj.p0, sj.p1, sj.p2 FROM study_jobs sj JOIN "
        "studies s ON s.id = sj.study JOIN jobs j ON j.id = sj.job",
        "SELECT 'metric', * FROM jobs",
        "SELECT 'study', name, yaml_text, sets_json, case_text, definition_sha256 FROM studies"}) {
    auto s = c.prepare(q);
    while (s.step()) {
      std::string row;
      for (int i = 0; i < s.columns(); ++i) {
        // Integer keys differ between two files, times and hosts between two runs: the
        // metric columns m_* of a job (beside its hash) are what must be equal.
        const std::string name = s.column_name(i);
        if (name == "job" || (s.column_name(0) == "'metric'" && i > 0 && name != "hash" &&
                              !name.starts_with("m_")))
          continue;
        if (i) row += " | ";
        if (s.is_null(i))
          row += "NULL";
        else if (s.type(i) == SQLITE_FLOAT) {
          char buf[64];
          std::snprintf(buf, sizeof buf, "%a", s.real(i));
          row += buf;
        } else
          row += s.text(i);
      }
      rows.push_back(row);
    }
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

long long count(const fs::path& db, const std::string& query) {
  cyclo::sql::Connection c(db.string(), cyclo::sql::Open::read_only);
  auto s = c.prepare(query);
  s.step();
  return s.integer(0);
}

}  // namespace

TEST_F(Slurm, ArrayScriptRunsShardIntoScratchThenCopiesItOut) {
  const Output o = cyclo("slurm " + kSmall + " --tasks 3 --db " + (dir_ / "merged.db").string());
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string a = array_part(o.out);
  const std::string exe = fs::canonical(CYCLO_EXE).string();
  EXPECT_EQ(a.rfind("#!/bin/bash\n", 0), 0u);
  EXPECT_TRUE(has(a, "#SBATCH --array=0-2\n")) << a;
  EXPECT_TRUE(has(a, "#SBATCH --job-name=cyclo-slurm_small\n")) << a;
  EXPECT_TRUE(has(a, "#SBATCH --cpus-per-task=1\n")) << a;
  EXPECT_TRUE(has(a, "\ncyclo=" + exe + "\n")) << a;              // absolute, the running binary
  EXPECT_TRUE(has(a, "\nstudy=" + kSmall + "\n")) << a;           // absolute
  EXPECT_TRUE(has(a, "\nout_dir=" + dir_.string() + "\n")) << a;  // default: beside --db
  EXPECT_TRUE(has(a, "task=${SLURM_ARRAY_TASK_ID:?")) << a;
  EXPECT_TRUE(has(a, "shard=results.shard-$task-of-3.db\n")) << a;
  EXPECT_TRUE(has(a,
                  "\"$cyclo\" run \"$study\" --shard \"$task/3\" --db \"$scratch/$shard\" -j "
                  "\"${SLURM_CPUS_PER_TASK:-1}\" &\n"))
      << a;
  // Scratch: $SLURM_TMPDIR, else $TMPDIR, else /tmp; removed at the end.
  EXPECT_TRUE(has(a, "mktemp -d \"${SLURM_TMPDIR:-${TMPDIR:-/tmp}}/cyclo-")) << a;
  EXPECT_TRUE(has(a, "trap 'rm -rf \"$scratch\"' EXIT")) << a;
  // Resume from an earlier copy, then copy out whole (via a temporary and a rename).
  EXPECT_TRUE(has(a, "cp \"$out_dir/$shard\" \"$scratch/$shard\"")) << a;
  EXPECT_TRUE(has(a, "mv -f \"$tmp\" \"$out_dir/$shard\"")) << a;
  EXPECT_TRUE(has(a, "Requeued or failed tasks are safe")) << a;
  EXPECT_TRUE(has(a, "#SBATCH --output=" + dir_.string() + "/slurm-slurm_small-%A_%a.out")) << a;
  EXPECT_TRUE(has(a, "exit \"$rc\"\n")) << a;
  EXPECT_FALSE(has(a, "--partition")) << a;
  EXPECT_FALSE(has(a, "--time")) << a;
  EXPECT_FALSE(has(a, "--set")) << a;

  const std::string m = merge_part(o.out);
  EXPECT_TRUE(has(m, "#!/bin/bash\n")) << m;
  EXPECT_TRUE(has(m, "#SBATCH --job-name=cyclo-slurm_small-merge\n")) << m;
  EXPECT_FALSE(has(m, "#SBATCH --array")) << m;
  EXPECT_TRUE(has(m, "--dependency=afterany:ARRAYJOB")) << m;
  EXPECT_TRUE(has(m, "\ndb=" + (dir_ / "merged.db").string() + "\n")) << m;
  EXPECT_TRUE(has(m, "shards=(\"$out_dir\"/results.shard-*-of-3.db)")) << m;
  EXPECT_TRUE(has(m, "\"$cyclo\" merge \"$db\" \"${shards[@]}\"")) << m;
  EXPECT_TRUE(has(m, "for ((i = 0; i < 3; i++))")) << m;
}

TEST_F(Slurm, OptionsBecomeDirectivesAndFilesWithTheSubmitCommand) {
  const fs::path file = dir_ / "run.sbatch";
  const Output o = cyclo("slurm " + kSmall +
                         " --tasks 2 --partition short --time 1:30:00 --cpus-per-task 4"
                         " --set solver.dt=2e-5 --set 'metrics.window=[0.015, 0.02]'"
                         " --db " +
                         (dir_ / "m.db").string() + " --out-dir " + (dir_ / "shards").string() +
                         " -o " + file.string());
  ASSERT_EQ(o.code, 0) << o.err;
  const fs::path merge = dir_ / "run.merge.sbatch";
  EXPECT_TRUE(has(o.out, "jid=$(sbatch --parsable " + file.string() +
                             ") && sbatch --dependency=afterany:$jid " + merge.string()))
      << o.out;
  EXPECT_TRUE(fs::is_directory(dir_ / "shards"));  // Slurm writes the task logs there
  const std::string a = read(file), m = read(merge);
  EXPECT_TRUE(has(a, "#SBATCH --array=0-1\n")) << a;
  EXPECT_TRUE(has(a, "#SBATCH --partition=short\n#SBATCH --time=1:30:00\n")) << a;
  EXPECT_TRUE(has(a, "#SBATCH --cpus-per-task=4\n")) << a;
  EXPECT_TRUE(has(a,
                  "-j \"${SLURM_CPUS_PER_TASK:-4}\" --set solver.dt=2e-5 --set "
                  "'metrics.window=[0.015, 0.02]' &\n"))
      << a;
  EXPECT_TRUE(has(a, "\nout_dir=" + (dir_ / "shards").string() + "\n")) << a;
  EXPECT_TRUE(has(a, "sbatch --array=I " + file.string())) << a;
  EXPECT_FALSE(has(a, "the merge job: save it")) << a;  // the files hold one script each
  EXPECT_TRUE(has(m, "#SBATCH --partition=short\n#SBATCH --time=1:30:00\n")) << m;
  EXPECT_TRUE(has(m, "#SBATCH --cpus-per-task=1\n")) << m;
  EXPECT_TRUE(has(m, "results.shard-*-of-2.db")) << m;
  EXPECT_TRUE(has(m, "sbatch --array=$missing \"" + file.string() + "\"), then")) << m;
}

TEST_F(Slurm, TasksOrJobsPerTaskRoundUp) {
  struct Case {
    std::string args, array;
  } cases[] = {
      {"", "0-5"},  // one task per job
      {"--tasks 1", "0-0"},
      {"--tasks 4", "0-3"},
      {"--jobs-per-task 1", "0-5"},
      {"--jobs-per-task 2", "0-2"},
      {"--jobs-per-task 4", "0-1"},  // ceil(6 / 4)
      {"--jobs-per-task 5", "0-1"},
      {"--jobs-per-task 6", "0-0"},
      {"--jobs-per-task 100", "0-0"},
  };
  for (const auto& c : cases) {
    const Output o = cyclo("slurm " + kSmall + " " + c.args);
    ASSERT_EQ(o.code, 0) << c.args << ": " << o.err;
    EXPECT_TRUE(has(o.out, "#SBATCH --array=" + c.array + "\n")) << c.args;
  }
  // More tasks than jobs: one per job, with a warning.
  const Output o = cyclo("slurm " + kSmall + " --tasks 10");
  EXPECT_EQ(o.code, 0);
  EXPECT_TRUE(has(o.out, "#SBATCH --array=0-5\n"));
  EXPECT_TRUE(has(o.out, "results.shard-$task-of-6.db"));
  EXPECT_TRUE(has(o.err, "only 6 jobs")) << o.err;
}

TEST_F(Slurm, DefaultIsAtMost1000Tasks) {
  const std::string study = big_study(1500);
  Output o = cyclo("slurm " + study);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(has(o.out, "#SBATCH --array=0-999\n"));
  EXPECT_TRUE(has(o.out, "1500 jobs as a Slurm job array of 1000 tasks"));
  EXPECT_TRUE(has(o.out, "--shard \"$task/1000\""));
  EXPECT_EQ(o.err, "");
  // Asked for explicitly, more are written, with a warning about MaxArraySize.
  o = cyclo("slurm " + study + " --jobs-per-task 1");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(has(o.out, "#SBATCH --array=0-1499\n"));
  EXPECT_TRUE(has(o.err, "MaxArraySize")) << o.err;
  o = cyclo("slurm " + study + " --jobs-per-task 3");
  EXPECT_TRUE(has(o.out, "#SBATCH --array=0-499\n"));
}

TEST_F(Slurm, BadInputIsExit2AndWritesNothing) {
  const std::string file = (dir_ / "run.sbatch").string();
  const std::string db = " --db " + (dir_ / "out/m.db").string() + " -o " + file;
  Output o = cyclo("slurm " + kSmall + " --tasks 2 --jobs-per-task 3" + db);
  EXPECT_EQ(o.code, 2);
  EXPECT_TRUE(has(o.err, "--tasks and --jobs-per-task are alternatives")) << o.err;
  EXPECT_EQ(cyclo("slurm " + kSmall + " --set profile.point=600" + db).code, 2);
  EXPECT_EQ(cyclo("slurm /nonexistent.yaml" + db).code, 2);
  o = cyclo("slurm " + kSmall + " --time 'an hour'" + db);
  EXPECT_EQ(o.code, 2);
  EXPECT_TRUE(has(o.err, "--time an hour: expected a Slurm time limit")) << o.err;
  EXPECT_EQ(cyclo("slurm " + kSmall + " --partition 'a;b'" + db).code, 2);
  EXPECT_EQ(cyclo("slurm " + kSmall + " --tasks 0" + db).code, 2);
  EXPECT_EQ(cyclo("slurm " + kSmall + " --cpus-per-task 0" + db).code, 2);
  EXPECT_EQ(cyclo("slurm " + kSmall + " --db " + (dir_ / "results.shard-0-of-6.db").string()).code,
            2);
  EXPECT_FALSE(fs::exists(file));
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

// The brief's check of shards without Slurm: 3 shards with plain `cyclo run --shard I/3`,
// one of them twice, merged twice, equal to the study run in one piece.
TEST_F(Slurm, ShardsMergedEqualTheStudyRunWhole) {
  const fs::path whole = dir_ / "whole.db";
  Output o = cyclo("run " + kSmall + " -j 2 --db " + whole.string());
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  ASSERT_EQ(count(whole, "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 6);

  std::vector<std::string> shards;
  for (int i = 0; i < 3; ++i) {
    shards.push_back((dir_ / ("results.shard-" + std::to_string(i) + "-of-3.db")).string());
    o = cyclo("run " + kSmall + " -j 1 --shard " + std::to_string(i) + "/3 --db " + shards[i]);
    ASSERT_EQ(o.code, 0) << o.out << o.err;
    EXPECT_TRUE(has(o.out, "(shard " + std::to_string(i) + "/3): 2 jobs")) << o.out;
    EXPECT_EQ(count(shards[i], "SELECT COUNT(*) FROM jobs WHERE status = 'done'"), 2);
  }
  // Shard I holds exactly the jobs whose index mod 3 = I.
  EXPECT_EQ(count(shards[1],
                  "SELECT COUNT(*) FROM study_jobs s JOIN jobs j ON j.id = s.job "
                  "WHERE s.idx % 3 = 1 AND j.status = 'done'"),
            2);
  // A shard run again adds nothing.
  const auto before = results(shards[1]);
  o = cyclo("run " + kSmall + " -j 1 --shard 1/3 --db " + shards[1]);
  EXPECT_EQ(o.code, 0);
  EXPECT_TRUE(has(o.out, "2 already stored; nothing to run")) << o.out;
  EXPECT_EQ(results(shards[1]), before);

  const fs::path merged = dir_ / "merged.db";
  const std::string merge =
      "merge " + merged.string() + " " + shards[0] + " " + shards[1] + " " + shards[2];
  o = cyclo(merge);
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  const auto once = results(merged);
  o = cyclo(merge);
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_TRUE(has(o.out, "jobs 0 added, 0 replaced")) << o.out;
  EXPECT_EQ(results(merged), once);  // a second merge changes nothing

  EXPECT_EQ(results(merged), results(whole));
  EXPECT_EQ(count(merged, "SELECT COUNT(*) FROM jobs WHERE m_torque_out_mean IS NOT NULL"), 6);
}

// The generated scripts themselves, run by bash with the variables Slurm sets: every task,
// one twice, then the merge job; the result equals the study run whole.
TEST_F(Slurm, GeneratedScriptsRunAsSlurmWouldRunThem) {
  const fs::path file = dir_ / "run.sbatch", merge = dir_ / "run.merge.sbatch";
  const fs::path out = dir_ / "shards", db = dir_ / "merged.db";
  Output o = cyclo("slurm " + kSmall + " --tasks 3 --cpus-per-task 2 --db " + db.string() +
                   " --out-dir " + out.string() + " -o " + file.string());
  ASSERT_EQ(o.code, 0) << o.err;
  const fs::path scratch = dir_ / "scratch", tmp = dir_ / "tmp";
  fs::create_directories(scratch);
  fs::create_directories(tmp);

  // The merge job before any task: merges nothing and names every missing shard.
  o = bash("", merge);
  EXPECT_EQ(o.code, 1);
  EXPECT_TRUE(has(o.err, "no shard from task(s) 0,1,2")) << o.err;

  for (int i = 0; i < 3; ++i) {
    // Task 2 finds no $SLURM_TMPDIR and uses $TMPDIR.
    const std::string where = i < 2 ? "SLURM_TMPDIR=" + scratch.string() : "TMPDIR=" + tmp.string();
    o = bash("SLURM_ARRAY_JOB_ID=77 SLURM_JOB_ID=7" + std::to_string(i) +
                 " SLURM_ARRAY_TASK_ID=" + std::to_string(i) + " " + where,
             file);
    ASSERT_EQ(o.code, 0) << o.out << o.err;
    EXPECT_TRUE(has(o.out, "(shard " + std::to_string(i) + "/3): 2 jobs, 0 already stored; ran 2"))
        << o.out;
    EXPECT_TRUE(has(o.out, "scratch " + (i < 2 ? scratch : tmp).string() + "/cyclo-77-")) << o.out;
    EXPECT_TRUE(fs::exists(out / ("results.shard-" + std::to_string(i) + "-of-3.db")));
  }
  EXPECT_TRUE(fs::is_empty(scratch));  // scratch removed
  EXPECT_TRUE(fs::is_empty(tmp));
  // A task run again (a requeue) resumes from its copied shard: nothing to run.
  o = bash("SLURM_ARRAY_JOB_ID=78 SLURM_ARRAY_TASK_ID=1 SLURM_TMPDIR=" + scratch.string(), file);
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_TRUE(has(o.out, "2 already stored; nothing to run")) << o.out;
  // No stray files beside the shards: only the three and no temporaries.
  int files = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.rfind("results.shard-", 0), 0u) << name;
    ++files;
  }
  EXPECT_EQ(files, 3);

  o = bash("SLURM_JOB_ID=80", merge);
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_TRUE(has(o.out, "jobs 6 added")) << o.out;
  o = bash("SLURM_JOB_ID=81", merge);  // again: harmless
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_TRUE(has(o.out, "jobs 0 added, 0 replaced, 6 kept")) << o.out;

  const fs::path whole = dir_ / "whole.db";
  o = cyclo("run " + kSmall + " -j 2 --db " + whole.string());
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_EQ(results(db), results(whole));
}

// Names with quotes, $(...), backticks, ; and & reach the scripts quoted where the shell
// reads them (and as comments elsewhere): both scripts pass bash -n, and running them, and
// --submit through a stub sbatch, runs nothing injected. Every injection here would create
// a file named injected-N in the working directory. A line break cannot be quoted in a
// comment or an #SBATCH line: it is refused (a --db with one once made the rest of it a
// command of the merge script).
TEST_F(Slurm, HostileNamesInjectNothing) {
  const std::string hostile =
      "x'y \"z\" $(touch injected-1) `touch injected-2`; touch injected-3 & #";
  const fs::path dir = dir_ / hostile;
  fs::create_directories(dir / "cases");
  // The cyclo binary, the study, --db, --out-dir and -o all under that name.
  const fs::path exe = dir / "cyclo";
  fs::copy_file(CYCLO_EXE, exe);
  fs::copy_file(fs::path(CYCLO_SOURCE_DIR) / "studies/cases/paper.yaml", dir / "cases/paper.yaml");
  fs::copy_file(kSmall, dir / "study.yaml");
  const fs::path file = dir / "run.sbatch", merge = dir / "run.merge.sbatch";
  const fs::path out = dir / "shards", db = dir / "m.db";
  const std::string set =
      " --set " + shell_quote("profile.curvature=analytic # '; touch injected-4; $(touch injected-5)");
  const std::string in_dir = "cd " + shell_quote(dir_.string()) + " && ";
  const std::string slurm = in_dir + shell_quote(exe.string()) + " slurm " +
                            shell_quote((dir / "study.yaml").string()) + " --tasks 3 --db " +
                            shell_quote(db.string()) + " --out-dir " + shell_quote(out.string()) +
                            set;
  Output o = cyclo::test::run_shell(slurm + " -o " + shell_quote(file.string()),
                                    (dir_ / "stderr.txt").string());
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string a = read(file);
  EXPECT_TRUE(has(a, "\ncyclo=" + shell_quote(exe.string()) + "\n")) << a;
  EXPECT_TRUE(has(a, " --set 'profile.curvature=analytic # '\\''; touch injected-4; $(touch "
                     "injected-5)' &\n"))
      << a;
  for (const fs::path& script : {file, merge}) {
    o = cyclo::test::run_shell("bash -n " + shell_quote(script.string()));
    EXPECT_EQ(o.code, 0) << script << o.out;
  }

  auto injected = [&] {
    std::vector<std::string> found;
    for (const auto& e : fs::recursive_directory_iterator(dir_))
      if (e.path().filename().string().starts_with("injected")) found.push_back(e.path().string());
    return found;
  };
  const fs::path scratch = dir_ / "scratch";
  fs::create_directories(scratch);
  auto run_bash = [&](const std::string& env, const fs::path& script) {
    return cyclo::test::run_shell(in_dir + "env -u SLURM_TMPDIR -u SLURM_CPUS_PER_TASK " + env +
                                      " bash " + shell_quote(script.string()),
                                  (dir_ / "stderr.txt").string());
  };
  o = run_bash("", merge);  // no shard yet: names them all
  EXPECT_EQ(o.code, 1);
  // The array script's name, in its message, reaches echo as one plain word.
  EXPECT_TRUE(has(o.err, "no shard from task(s) 0,1,2: run them again (sbatch --array=0,1,2 " +
                             file.string() + "), then this merge job\n"))
      << o.err;
  o = run_bash("SLURM_ARRAY_TASK_ID=0 SLURM_TMPDIR=" + shell_quote(scratch.string()), file);
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_TRUE(has(o.out, "(shard 0/3): 2 jobs, 0 already stored; ran 2")) << o.out;
  o = run_bash("", merge);  // merges shard 0, names 1 and 2
  EXPECT_EQ(o.code, 1) << o.out << o.err;
  EXPECT_TRUE(has(o.out, "jobs 2 added")) << o.out;
  EXPECT_TRUE(has(o.err, "no shard from task(s) 1,2")) << o.err;
  // The --set reached cyclo as written: the jobs use analytic curvature.
  EXPECT_EQ(count(db, "SELECT COUNT(*) FROM jobs j JOIN cases c ON c.id = j.base WHERE "
                      "json_extract(json_patch(c.case_json, j.case_diff), "
                      "'$.profile.curvature') = 'analytic'"),
            2);

  // --submit: sbatch (a stub on PATH that records its arguments) gets each path as one word.
  const fs::path bin = dir_ / "bin", args = dir_ / "sbatch-args.txt";
  fs::create_directories(bin);
  std::ofstream(bin / "sbatch") << "#!/bin/sh\nprintf '%s\\n' \"$@\" >> " << shell_quote(args.string())
                                << "\necho 4242\n";
  fs::permissions(bin / "sbatch", fs::perms::owner_all);
  o = cyclo::test::run_shell("export PATH=" + shell_quote(bin.string()) + ":\"$PATH\" && " + slurm + " --submit",
                             (dir_ / "stderr.txt").string());
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(read(args), "--parsable\n" + (out / "slurm_small.sbatch").string() +
                            "\n--parsable\n--dependency=afterany:4242\n" +
                            (out / "slurm_small.merge.sbatch").string() + "\n");
  EXPECT_EQ(injected(), std::vector<std::string>{});

  // A control character in a name, a partition or a time limit is refused; nothing is written.
  const fs::path broken = dir_ / "line\nbreak";
  fs::create_directories(broken);
  fs::copy_file(dir / "study.yaml", broken / "study.yaml");
  fs::create_directory_symlink(dir / "cases", broken / "cases");
  const std::string quiet = " --tasks 3 -o " + shell_quote((dir_ / "bad.sbatch").string());
  const std::string study = shell_quote((dir / "study.yaml").string());
  const std::pair<std::string, std::string> refused[] = {
      {"slurm " + study + " --db " + shell_quote((broken / "m.db").string()) + quiet,
       "--db \"" + dir_.string() + "/line\\nbreak/m.db\": a control character"},
      {"slurm " + study + " --db " + shell_quote(db.string()) + " --out-dir " +
           shell_quote(broken.string()) + quiet,
       "--out-dir \"" + dir_.string() + "/line\\nbreak\": a control character"},
      {"slurm " + shell_quote((broken / "study.yaml").string()) + quiet,
       "the study \"" + dir_.string() + "/line\\nbreak/study.yaml\": a control character"},
      {"slurm " + study + " --tasks 3 -o " + shell_quote((broken / "run.sbatch").string()),
       "-o \"" + dir_.string() + "/line\\nbreak/run.sbatch\": a control character"},
      {"slurm " + study + " --partition " + shell_quote("a\nb") + quiet, "--partition a\nb: expected a partition name"},
      {"slurm " + study + " --partition " + shell_quote("a$(touch injected-6)") + quiet,
       "expected a partition name"},
      {"slurm " + study + " --time " + shell_quote("1:00\n") + quiet, "expected a Slurm time limit"},
      {"slurm " + study + " --time " + shell_quote("1:00$(touch injected-7)") + quiet,
       "expected a Slurm time limit"},
  };
  for (const auto& [args, message] : refused) {
    o = cyclo::test::run_shell(in_dir + CYCLO_EXE + " " + args, (dir_ / "stderr.txt").string());
    EXPECT_EQ(o.code, 2) << args;
    EXPECT_TRUE(has(o.err, message)) << args << "\n" << o.err;
  }
  EXPECT_FALSE(fs::exists(dir_ / "bad.sbatch"));
  EXPECT_FALSE(fs::exists(broken / "run.sbatch"));
  EXPECT_EQ(injected(), std::vector<std::string>{});
}
