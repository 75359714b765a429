// cyclo slurm STUDY [--tasks N | --jobs-per-task K] [--partition P] [--time T]
//                   [--cpus-per-task C] [--db OUT.db] [--out-dir DIR] [-o FILE] [--submit]
//                   [--set K=V]...
// Writes a Slurm job array that runs the study as N shards (task I: `cyclo run --shard I/N`
// into node-local scratch, then copied to DIR) and a merge job that depends on the array
// (`cyclo merge OUT.db DIR/results.shard-*-of-N.db`); --submit submits both.
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "db/sqlite.h"
#include "runner/build_info.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/text.h"
#include "runner/output_file.h"
#include "runner/study.h"

namespace cyclo {

namespace {

namespace fs = std::filesystem;

// Slurm's default MaxArraySize is 1001 (indices 0-1000): by default at most this many tasks.
constexpr long long kDefaultMaxTasks = 1000;

struct SlurmArgs {
  std::string study, db, out_dir, output, partition, time;
  std::vector<std::string> sets;
  long long tasks = 0, jobs_per_task = 0;
  int cpus = 1;
  bool submit = false;
};

// Everything the two scripts say, resolved and checked.
struct Plan {
  std::string name;  // the study's
  long long jobs = 0, tasks = 0;
  int cpus = 1;
  std::string exe, study, db, out_dir, partition, time;
  std::vector<std::string> sets;
  std::string array_file, merge_file;  // where the scripts go ("" = standard output)
};

// A word for the shell: as it is when it is plainly safe, else in single quotes.
std::string sh(const std::string& s) {
  const bool plain = !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || std::strchr("_./=:,+@%-", c) != nullptr;
  });
  if (plain) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string shard_file(const Plan& p, const std::string& index) {
  return fmt::format("results.shard-{}-of-{}.db", index, p.tasks);
}

// The merge script's name beside the array script's: run.sbatch -> run.merge.sbatch.
std::string merge_file_for(const std::string& array_file) {
  const fs::path p(array_file);
  if (!p.has_extension()) return array_file + ".merge";
  return (p.parent_path() / (p.stem().string() + ".merge" + p.extension().string())).string();
}

// The directives both scripts share (the array's --array comes before them).
std::string common_directives(const Plan& p, int cpus, const std::string& log) {
  std::string d = fmt::format("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task={}\n", cpus);
  if (!p.partition.empty()) d += fmt::format("#SBATCH --partition={}\n", p.partition);
  if (!p.time.empty()) d += fmt::format("#SBATCH --time={}\n", p.time);
  d += fmt::format("#SBATCH --output={}\n#SBATCH --open-mode=append\n", sh(log));
  return d;
}

std::string written_by() {
  const BuildInfo& b = build_info();
  return fmt::format("cyclo {}, commit {}", b.version, b.commit);
}

std::string array_script(const Plan& p) {
  const std::string self = p.array_file.empty() ? "THIS_SCRIPT" : sh(p.array_file);
  const std::string merge = p.merge_file.empty() ? "MERGE_SCRIPT" : sh(p.merge_file);
  std::string s = "#!/bin/bash\n";
  s += fmt::format(
      "# The cyclo study {}: {} jobs as a Slurm job array of {} task{} (written by {}).\n"
      "#\n"
      "# Task I runs shard I/{} of the study (the jobs whose index mod {} = I) into node-local\n"
      "# scratch ($SLURM_TMPDIR where the site sets it, else $TMPDIR, else /tmp) and copies the\n"
      "# shard database to {}/{} when done. The merge job then merges\n"
      "# the shards into {}. Submit both:\n"
      "#   jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}\n"
      "# (cyclo slurm --submit does that.)\n"
      "#\n"
      "# Requeued or failed tasks are safe: a task resumes from the shard an earlier run of it\n"
      "# copied out (cyclo run does not run again the jobs already done) and cyclo merge merges\n"
      "# by job id (idempotent), so running any task again (sbatch --array=I {}), or the\n"
      "# merge job, is harmless and does only the work still missing.\n"
      "# The cyclo binary, the study and its case file, and {} must be\n"
      "# reachable from the compute nodes at these paths; do not rebuild cyclo before the tasks\n"
      "# have run (a job records the commit that computed it).\n",
      p.name, p.jobs, p.tasks, p.tasks == 1 ? "" : "s", written_by(), p.tasks, p.tasks, p.out_dir,
      shard_file(p, "I"), p.db, self, merge, self, p.out_dir);
  s += fmt::format("#SBATCH --job-name=cyclo-{}\n#SBATCH --array=0-{}\n", p.name, p.tasks - 1);
  s += common_directives(p, p.cpus, p.out_dir + "/slurm-" + p.name + "-%A_%a.out");
  s += "#SBATCH --signal=B:USR1@120\n";
  std::string sets;
  for (const auto& kv : p.sets) sets += " --set " + sh(kv);
  s += fmt::format(R"(
cyclo={}
study={}
out_dir={}
task=${{SLURM_ARRAY_TASK_ID:?not a Slurm array task: submit this script with sbatch}}
shard=results.shard-$task-of-{}.db

scratch=$(mktemp -d "${{SLURM_TMPDIR:-${{TMPDIR:-/tmp}}}}/cyclo-${{SLURM_ARRAY_JOB_ID:-0}}-$task.XXXXXX") || exit 1
trap 'rm -rf "$scratch"' EXIT
echo "cyclo: task $task/{} of array job ${{SLURM_ARRAY_JOB_ID:-?}} on $(hostname): scratch $scratch"

# Resume from the shard an earlier run of this task copied out (a requeue, a rerun).
if [ -f "$out_dir/$shard" ]; then cp "$out_dir/$shard" "$scratch/$shard" || exit 1; fi

# Near the time limit (USR1, see --signal above) or on scancel (TERM), cyclo stops as on
# Ctrl-C, keeping every job that has finished; the shard is copied out all the same.
pid=
stopping=
stop() {{ stopping=1; [ -z "$pid" ] || kill -INT "$pid" 2>/dev/null; }}
trap stop USR1 TERM

"$cyclo" run "$study" --shard "$task/{}" --db "$scratch/$shard" -j "${{SLURM_CPUS_PER_TASK:-{}}}"{} &
pid=$!
wait "$pid"
rc=$?
while [ -n "$stopping" ]; do
  stopping=
  wait "$pid"
  r=$?
  [ "$r" -eq 127 ] || rc=$r
done

if [ -f "$scratch/$shard" ]; then
  if [ -s "$scratch/$shard-wal" ]; then
    # cyclo was killed with the database open: fold its write-ahead log into a clean copy.
    echo "cyclo: the shard was left open: folding its write-ahead log in"
    "$cyclo" merge "$scratch/clean.db" "$scratch/$shard" >/dev/null || exit 1
    rm -f "$scratch/$shard" "$scratch/$shard-wal" "$scratch/$shard-shm"
    mv "$scratch/clean.db" "$scratch/$shard" || exit 1
  fi
  # Whole or not at all: the merge job never sees half a shard.
  tmp="$out_dir/.$shard.${{SLURM_JOB_ID:-$$}}"
  if ! {{ cp "$scratch/$shard" "$tmp" && mv -f "$tmp" "$out_dir/$shard"; }}; then
    rm -f "$tmp"
    echo "cyclo: could not copy $shard to $out_dir" >&2
    exit 1
  fi
  echo "cyclo: shard copied to $out_dir/$shard"
fi
exit "$rc"
)",
                   sh(p.exe), sh(p.study), sh(p.out_dir), p.tasks, p.tasks, p.tasks, p.cpus, sets);
  return s;
}

std::string merge_script(const Plan& p) {
  // A shell word: outside double quotes wherever it is used, as in them $(...) would run.
  const std::string array = p.array_file.empty() ? "ARRAY_SCRIPT" : sh(p.array_file);
  std::string s = "#!/bin/bash\n";
  s += fmt::format(
      "# The merge job of the cyclo study {} (written by {}):\n"
      "# merges the {} shards of its job array from {} into {}.\n"
      "# Submitted with --dependency=afterany:ARRAYJOB, it runs when every task has ended, also\n"
      "# when some failed: it merges the shards there are and names the missing ones. Merging is\n"
      "# by job id and idempotent: after rerunning tasks (sbatch --array=I,J {}),\n"
      "# run this again.\n",
      p.name, written_by(), p.tasks, p.out_dir, p.db, array);
  s += fmt::format("#SBATCH --job-name=cyclo-{}-merge\n", p.name);
  s += common_directives(p, 1, p.out_dir + "/slurm-" + p.name + "-merge-%j.out");
  s += fmt::format(R"(
cyclo={}
out_dir={}
db={}

missing=
for ((i = 0; i < {}; i++)); do
  [ -f "$out_dir/results.shard-$i-of-{}.db" ] || missing+=${{missing:+,}}$i
done
shopt -s nullglob
shards=("$out_dir"/results.shard-*-of-{}.db)
rc=0
if [ ${{#shards[@]}} -gt 0 ]; then "$cyclo" merge "$db" "${{shards[@]}}" || rc=$?; fi
if [ -n "$missing" ]; then
  echo "cyclo: no shard from task(s) $missing: run them again (sbatch --array=$missing "{}"), then this merge job" >&2
  [ "$rc" -ne 0 ] || rc=1
fi
[ -f "$db" ] && "$cyclo" status --db "$db" --study {}
exit "$rc"
)",
                   sh(p.exe), sh(p.out_dir), sh(p.db), p.tasks, p.tasks, p.tasks, array, p.name);
  return s;
}

long long count_jobs(const Study& s) {
  JobSequence seq(s);
  Job job;
  long long n = 0;
  while (seq.next(job)) ++n;
  return n;
}

// How many array tasks: --tasks, or ceil(jobs / --jobs-per-task), or one per job up to 1000.
long long task_count(const SlurmArgs& a, long long jobs) {
  if (a.tasks > 0 && a.jobs_per_task > 0)
    throw InputError("--tasks and --jobs-per-task are alternatives: give one of them");
  long long n = a.tasks > 0           ? a.tasks
                : a.jobs_per_task > 0 ? (jobs + a.jobs_per_task - 1) / a.jobs_per_task
                                      : std::min(jobs, kDefaultMaxTasks);
  if (n > jobs) {
    spdlog::warn("--tasks {}: the study has only {} jobs, so {} tasks", n, jobs, jobs);
    n = jobs;
  }
  if (n > kDefaultMaxTasks)
    spdlog::warn(
        "{} tasks: more than Slurm's default MaxArraySize (1001) allows; sbatch refuses the "
        "array unless the site has raised it (fewer tasks: --tasks {})",
        n, kDefaultMaxTasks);
  return n;
}

void check_time(const std::string& t) {
  // MINUTES, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS, or no limit.
  auto valid = [](std::string_view v) {
    if (v == "UNLIMITED" || v == "INFINITE" || v == "unlimited" || v == "infinite") return true;
    const size_t dash = v.find('-');
    if (dash != std::string_view::npos && !is_word(v.substr(0, dash), "")) return false;
    const std::string_view clock = dash == std::string_view::npos ? v : v.substr(dash + 1);
    int fields = 0;
    for (size_t start = 0;; ++fields) {
      const size_t colon = clock.find(':', start);
      const std::string_view part = clock.substr(start, colon - start);
      if (part.empty() || part.find_first_not_of("0123456789") != std::string_view::npos) return false;
      if (colon == std::string_view::npos) break;
      start = colon + 1;
    }
    return fields < 3;
  };
  if (!t.empty() && !valid(t))
    throw InputError(fmt::format(
        "--time {}: expected a Slurm time limit: MINUTES, MM:SS, HH:MM:SS, D-HH, D-HH:MM, "
        "D-HH:MM:SS or UNLIMITED",
        t));
}

void check_partition(const std::string& p) {
  if (!p.empty() && !is_word(p, "_.,-"))
    throw InputError(
        fmt::format("--partition {}: expected a partition name (or names, with commas)", p));
}

// A value written into a script's comments and #SBATCH lines, where no quoting holds a
// line break: control characters are refused (a newline in --db once made the rest of it
// a command of the merge script). Everything else is quoted (sh) where the shell reads it.
void refuse_control_characters(std::string_view what, const std::string& value) {
  if (std::none_of(value.begin(), value.end(),
                   [](unsigned char c) { return c < 0x20 || c == 0x7f; }))
    return;
  throw InputError(fmt::format("{} {:?}: a control character (a line break, a tab...) cannot be "
                               "written into a Slurm script; rename it",
                               what, value));
}

std::string absolute(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::absolute(fs::path(path), ec);
  if (ec) throw InputError(fmt::format("{}: cannot make the path absolute: {}", path, ec.message()));
  return p.lexically_normal().string();
}

Plan make_plan(const SlurmArgs& a) {
  check_time(a.time);
  check_partition(a.partition);
  const Study s = load_study(a.study, a.sets);
  Plan p;
  p.name = s.name;
  p.jobs = count_jobs(s);
  if (p.jobs == 0) throw InputError(fmt::format("{}: the study has no jobs", a.study));
  p.tasks = task_count(a, p.jobs);
  p.cpus = a.cpus;
  p.partition = a.partition;
  p.time = a.time;
  p.sets = a.sets;
  std::error_code ec;
  p.exe = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec || p.exe.empty())
    throw InputError("cannot find the path of the cyclo binary (/proc/self/exe): " + ec.message());
  p.study = absolute(a.study);
  p.db = absolute(!a.db.empty() ? a.db : !s.db_path.empty() ? s.db_path : "results.db");
  try {
    sql::require_file_name(p.db);  // refused now, not by the merge job
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  p.out_dir = !a.out_dir.empty() ? absolute(a.out_dir) : fs::path(p.db).parent_path().string();
  const std::string db_name = fs::path(p.db).filename().string();
  const fs::file_status db_status = fs::status(p.db, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw InputError(fmt::format("cannot access {}: {}", p.db, ec.message()));
  if (db_name.empty() || fs::is_directory(db_status))
    throw InputError(fmt::format("--db {}: a directory; expected the merged database's file", p.db));
  if (fs::path(p.db).parent_path() == fs::path(p.out_dir) && db_name.starts_with("results.shard-") &&
      db_name.find("-of-") != std::string::npos && db_name.ends_with(".db"))
    throw InputError(fmt::format(
        "--db {}: that is the name of a shard; name the merged database otherwise", p.db));
  if (!a.output.empty() && a.output != "-") {
    p.array_file = absolute(a.output);
    p.merge_file = merge_file_for(p.array_file);
  } else if (a.submit) {
    p.array_file = p.out_dir + "/" + p.name + ".sbatch";
    p.merge_file = p.out_dir + "/" + p.name + ".merge.sbatch";
  }
  refuse_control_characters("the cyclo binary", p.exe);
  refuse_control_characters("the study", p.study);
  refuse_control_characters(!a.db.empty() ? "--db" : "the database", p.db);
  refuse_control_characters("--out-dir", p.out_dir);
  refuse_control_characters("-o", p.array_file);
  return p;
}

// Runs `command` through the shell; returns its exit status and standard output.
std::pair<int, std::string> capture(const std::string& command) {
  // The shell and sbatch get the default SIGPIPE back (cyclo ignores it: runner/cli.cpp).
  const auto sigpipe = std::signal(SIGPIPE, SIG_DFL);
  FILE* f = popen(command.c_str(), "r");
  std::signal(SIGPIPE, sigpipe);
  if (!f) throw InputError("cannot run " + command);
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) out.append(buf.data(), n);
  const int status = pclose(f);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128, out};
}

// sbatch --parsable ARGS: the job id it prints ("id" or "id;cluster").
std::string sbatch(const std::string& args) {
  const std::string command = "sbatch --parsable " + args;
  const auto [code, out] = capture(command);
  const std::string id = out.substr(0, out.find_first_of(";\n"));
  if (code != 0 || id.empty() || !std::all_of(id.begin(), id.end(), ::isdigit))
    throw InputError(
        fmt::format("{} failed (exit {}{}); is Slurm installed here (and SLURM_CONF "
                    "set, where the site needs it)?",
                    command, code, out.empty() ? "" : ", output: " + out));
  return id;
}

int run_slurm(const SlurmArgs& a) {
  const Plan p = make_plan(a);
  const std::string array = array_script(p), merge = merge_script(p);
  std::error_code ec;
  fs::create_directories(p.out_dir, ec);  // Slurm opens the task logs there before a task runs
  if (ec) throw InputError(fmt::format("--out-dir {}: {}", p.out_dir, ec.message()));
  if (p.array_file.empty()) {
    // Both scripts on standard output: the array script ends with `exit`, so that piping it
    // all to sbatch submits the array alone.
    write_output("", array +
                         "\n# ---- the merge job: save it as a file of its own, submit it "
                         "after the array (see above) ----\n" +
                         merge);
    return kExitOk;
  }
  write_output(p.array_file, array);
  write_output(p.merge_file, merge);
  if (!a.submit) {
    fmt::print(
        "wrote {} (a job array of {} task{} for {} jobs) and {} (its merge job); submit with:\n"
        "  jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}\n",
        p.array_file, p.tasks, p.tasks == 1 ? "" : "s", p.jobs, p.merge_file, sh(p.array_file),
        sh(p.merge_file));
    return kExitOk;
  }
  const std::string array_id = sbatch(sh(p.array_file));
  std::string merge_id;
  try {
    merge_id = sbatch("--dependency=afterany:" + array_id + " " + sh(p.merge_file));
  } catch (const InputError& e) {
    throw InputError(
        fmt::format("array job {} is submitted, but not its merge job: {}\nsubmit "
                    "it with: sbatch --dependency=afterany:{} {}",
                    array_id, e.what(), array_id, sh(p.merge_file)));
  }
  fmt::print(
      "submitted array job {} ({} tasks for {} jobs, shards into {}) and merge job {} "
      "(afterany:{}, into {})\nscripts: {} {}\n",
      array_id, p.tasks, p.jobs, p.out_dir, merge_id, array_id, p.db, p.array_file, p.merge_file);
  return kExitOk;
}

}  // namespace

void setup_slurm(CLI::App& sub, Action& action) {
  auto a = std::make_shared<SlurmArgs>();
  sub.add_option("study", a->study, "Study file (YAML), e.g. studies/demo.yaml")->required();
  sub.add_option("--tasks", a->tasks,
                 "Array tasks, i.e. shards (default: one per job, at most 1000)")
      ->check(integer_in(1, 1'000'000));
  sub.add_option("--jobs-per-task", a->jobs_per_task,
                 "Jobs per array task instead: ceil(jobs / K) tasks")
      ->check(integer_in(1, 1'000'000'000));
  sub.add_option("--partition", a->partition, "Slurm partition (default: the cluster's default)");
  sub.add_option("--time", a->time,
                 "Time limit of each task, as Slurm writes it: 30, 2:00:00, 1-12");
  sub.add_option("--cpus-per-task", a->cpus,
                 "CPUs per task = simulations at a time in it (default 1)")
      ->check(integer_in(1, 1024));
  sub.add_option("--db", a->db, "The merged database (default: the study's db:, else results.db)")
      ->type_name("FILE")
      ->check(database_name());
  sub.add_option("--out-dir", a->out_dir, "Where the shards and logs go (default: beside --db)")
      ->type_name("DIR");
  sub.add_option(
         "-o,--output", a->output,
         "Write the array script to FILE, its merge job beside (run.sbatch: run.merge.sbatch)")
      ->type_name("FILE");
  sub.add_flag("--submit", a->submit,
               "Submit both with sbatch, print the job ids (scripts kept in the out-dir or -o)");
  sub.add_option("--set", a->sets, "Override a case value for every job: KEY=VALUE")
      ->type_name("KEY=VALUE");
  sub.footer(
      "Task I runs `cyclo run STUDY --shard I/N` into node-local scratch and copies its shard to\n"
      "the out-dir; the merge job (--dependency=afterany) runs `cyclo merge`. Rerunning a task or\n"
      "the merge is harmless: runs resume, merges are idempotent. Exit code 2: bad input.");
  sub.callback([&action, a] { action = [a] { return run_slurm(*a); }; });
}

}  // namespace cyclo
