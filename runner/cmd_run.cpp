// cyclo run STUDY [--db FILE] [-j N] [--set K=V]... [--retry-failed] [--rerun-stale]
//                 [--replace] [--dry-run] [--job-timeout S] [--shard I/N]
#include <omp.h>
#include <csignal>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <filesystem>
#include <fmt/format.h>

#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/job.h"
#include "runner/runner.h"

namespace cyclo {

namespace {

constexpr long long kTenYears = 10LL * 365 * 24 * 3600;  // [s] no job timeout is longer

struct RunArgs {
  std::string study, db, shard;
  std::vector<std::string> sets;
  int threads = 0;
  long long job_timeout = 0;
  RunOptions options;
};

// "I/N" with 0 <= I < N <= 10^6 (a study has at most --max-jobs jobs).
void parse_shard(const std::string& text, RunOptions& o) {
  int i = -1, n = 0;
  const char* end = text.data() + text.size();
  const auto a = std::from_chars(text.data(), end, i);
  const bool slash = a.ec == std::errc() && a.ptr != end && *a.ptr == '/';
  const auto b = slash ? std::from_chars(a.ptr + 1, end, n) : a;
  if (!slash || b.ec != std::errc() || b.ptr != end || n < 1 || n > 1'000'000 || i < 0 || i >= n)
    throw InputError(
        fmt::format("--shard {}: expected I/N with 0 <= I < N <= 1000000, e.g. 0/4", text));
  o.shard = i, o.shards = n;
}

// Ctrl-C, or SIGTERM (Slurm's scancel, a time limit): stop as cleanly as possible.
std::atomic<bool> g_stop{false};
extern "C" void on_interrupt(int sig) {
  g_stop = true;
  std::signal(sig, SIG_DFL);  // a second one ends the process at once
}

// The SIGINT and SIGTERM handlers for the time of a run.
class InterruptHandlers {
 public:
  InterruptHandlers()
      : int_(std::signal(SIGINT, on_interrupt)), term_(std::signal(SIGTERM, on_interrupt)) {}
  ~InterruptHandlers() {
    std::signal(SIGINT, int_);
    std::signal(SIGTERM, term_);
  }

 private:
  void (*int_)(int);
  void (*term_)(int);
};

int run_run(RunArgs& a) {
  RunOptions& o = a.options;
  if (!a.shard.empty()) parse_shard(a.shard, o);
  o.threads = a.threads > 0 ? a.threads : omp_get_num_procs();
  if (a.job_timeout > 0) o.job_timeout = a.job_timeout;
  const Study s = load_study(a.study, a.sets);
  std::string db_path = !a.db.empty() ? a.db : !s.db_path.empty() ? s.db_path : "results.db";
  if (a.db.empty() && o.shards > 1)
    db_path = fmt::format("results.shard-{}-of-{}.db", o.shard, o.shards);

  RunSummary r;
  try {
    // A dry run writes nothing: a database that does not exist yet, or an empty file (which
    // a run takes as a new database), holds no jobs.
    // Only a file that plainly does not exist counts as absent: one that cannot be looked at
    // (a directory on the way not searchable) is an error.
    sql::require_file_name(db_path);  // also for a dry run, as the run would
    bool absent = false;
    if (o.dry_run) {
      std::error_code ec;
      const auto st = std::filesystem::status(db_path, ec);
      if (ec && ec != std::errc::no_such_file_or_directory)
        throw InputError(fmt::format("cannot access {}: {}", db_path, ec.message()));
      absent = !std::filesystem::exists(st) ||
               (std::filesystem::is_regular_file(st) && std::filesystem::file_size(db_path, ec) == 0 && !ec);
    }
    std::unique_ptr<ResultsDb> db =
        absent ? ResultsDb::in_memory(engine_definitions())
               : std::make_unique<ResultsDb>(db_path, o.dry_run ? Access::read_only : Access::create,
                                             engine_definitions());
    g_stop = false;
    InterruptHandlers handlers;
    r = run_study(s, *db, o, g_stop);
  } catch (const sql::Error& e) {
    if (!sql::is_storage_error(e.code)) throw InputError(e.what());
    spdlog::error("storage error: {}", e.what());  // e.g. a full disk as the file is made
    return kExitStorage;
  }
  const PlanCounts& p = r.plan;
  const std::string where = o.shards > 1 ? fmt::format(" (shard {}/{})", o.shard, o.shards) : "";
  fmt::print("study {}{}: {} jobs", s.name, where, p.jobs);
  if (p.repeats) fmt::print(" ({} repeated sweep entries)", p.repeats);
  fmt::print(", {} already stored", p.already);
  if (p.stale)
    fmt::print(" ({} computed by another cyclo commit{})", p.stale,
               o.rerun_stale ? ", run again" : "; --rerun-stale runs them again");
  if (p.stale_metrics)
    fmt::print(" ({} with metrics of older definitions{})", p.stale_metrics,
               o.rerun_stale ? ", run again" : ", marked stale_metrics; --rerun-stale recomputes them");
  if (p.series_missing)
    fmt::print(" ({} without this study's time series, run again to store it)", p.series_missing);
  if (p.series_refused)
    fmt::print(" ({} whose time series was too large to store; --retry-failed tries again)",
               p.series_refused);
  if (p.failed_before) fmt::print(", {} failed before (--retry-failed)", p.failed_before);
  if (o.dry_run) {
    fmt::print("; would run {} with {} threads into {}{}\n", p.to_run, o.threads, db_path,
               s.boundary && p.to_run ? " (and the evaluations that follow from them)" : "");
    return kExitOk;
  }
  if (r.relinked)
    spdlog::warn("study {}: {} of its jobs now expand to other jobs than the stored links (this "
                 "cyclo makes the same definition into other cases, e.g. sweep values are now "
                 "the decimals written); the links follow, every stored result is kept",
                 s.name, r.relinked);
  if (r.unlinked)
    spdlog::warn("study {}: {} links beyond its {} jobs removed (their results are kept)", s.name,
                 r.unlinked, p.jobs);
  // A boundary study's design points by outcome (b_<study> has them one by one).
  auto print_boundaries = [&] {
    if (!s.boundary) return;
    std::string outcomes;
    for (const auto& [outcome, n] : r.boundaries)
      outcomes += fmt::format("{}{} {}", outcomes.empty() ? "" : ", ", n, outcome);
    fmt::print("boundary along {}, design points: {} (view {})\n",
               case_keys()[static_cast<size_t>(s.boundary->key)], outcomes,
               boundary_view_name(s.name));
  };
  if (p.to_run == 0 && !r.storage_error) {
    fmt::print("; nothing to run ({})\n", db_path);
    print_boundaries();
    return p.failed_before ? kExitFailedJobs : kExitOk;
  }
  fmt::print("; ran {}: {} done, {} diverged, {} failed", r.done + r.diverged + r.failed, r.done,
             r.diverged, r.failed);
  if (r.elsewhere) fmt::print(", {} left to another cyclo running them", r.elsewhere);
  fmt::print(" -> {}\n", db_path);
  print_boundaries();
  if (r.kept_results)
    spdlog::warn("{} results of this run were not stored: a result of the same job was stored "
                 "already (by another process), and a stored result is never replaced",
                 r.kept_results);
  if (r.storage_error) {
    spdlog::error("storage error, the run stopped: {}", *r.storage_error);
    spdlog::error("every job stored before is kept; {} finished job{} could not be stored and "
                  "the jobs in flight stay pending: run the same command again when the cause "
                  "is mended",
                  r.lost, r.lost == 1 ? "" : "s");
    return kExitStorage;
  }
  if (r.interrupted) {
    spdlog::warn("interrupted: {} jobs not run; run the same command again to resume",
                 p.to_run - r.done - r.diverged - r.failed);
    return kExitInterrupted;
  }
  return r.failed || p.failed_before ? kExitFailedJobs : kExitOk;
}

}  // namespace

void setup_run(CLI::App& sub, Action& action) {
  auto a = std::make_shared<RunArgs>();
  sub.add_option("study", a->study, "Study file (YAML), e.g. studies/demo.yaml")->required();
  sub.add_option("--db", a->db, "Results database (default: the study's db:, else results.db)")
      ->check(database_name());
  sub.add_option("-j,--jobs", a->threads, "Simulations at a time (default: the number of cores)")
      ->check(integer_in(1, 1024));
  sub.add_option("--set", a->sets, "Override a case value for every job: KEY=VALUE (recorded "
                                   "with the study; a swept key is refused)")
      ->type_name("KEY=VALUE");
  sub.add_flag("--retry-failed", a->options.retry_failed, "Run failed jobs again");
  sub.add_flag("--rerun-stale", a->options.rerun_stale,
               "Run again the jobs stored by another cyclo commit");
  sub.add_flag("--replace", a->options.replace,
               "Link the study name to its changed definition (stored results are kept)");
  sub.add_flag("--dry-run", a->options.dry_run, "Say what would run; run and write nothing");
  sub.add_option("--job-timeout", a->job_timeout,
                 "Wall-clock limit per job in seconds; a job over it fails as 'timeout'")
      ->check(integer_in(1, kTenYears));
  sub.add_option("--shard", a->shard,
                 "Run only shard I of N (job index mod N = I), by default into "
                 "results.shard-I-of-N.db")
      ->type_name("I/N");
  sub.footer(
      "Resumes by default: jobs already done in the database are not run again. Several runs\n"
      "on one database share its jobs (each job is simulated once).\n"
      "Exit codes: 0 every job done or diverged, 3 some failed, 2 bad input, 4 storage error\n"
      "(the run stopped; every stored job is kept), 130 Ctrl-C.");
  sub.callback([&action, a] { action = [a] { return run_run(*a); }; });
}

}  // namespace cyclo
