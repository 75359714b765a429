// cyclo run STUDY [--db FILE] [-j N] [--set K=V]... [--retry-failed] [--rerun-stale]
//                 [--replace] [--dry-run] [--job-timeout S] [--shard I/N]
#include <omp.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <filesystem>
#include <fmt/format.h>

#include "db/sqlite.h"
#include "runner/commands.h"
#include "runner/errors.h"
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
    ResultsDb db(db_path, absent       ? sql::Open::memory
                          : o.dry_run ? sql::Open::read_only
                                      : sql::Open::create);
    r = run_study(s, db, o);
  } catch (const sql::Error& e) {
    throw InputError(e.what());
  }
  const std::string where = o.shards > 1 ? fmt::format(" (shard {}/{})", o.shard, o.shards) : "";
  fmt::print("study {}{}: {} jobs", s.name, where, r.jobs);
  if (r.repeats) fmt::print(" ({} repeated sweep entries)", r.repeats);
  fmt::print(", {} already stored", r.already);
  if (r.stale)
    fmt::print(" ({} computed by another cyclo commit{})", r.stale,
               o.rerun_stale ? ", run again" : "; --rerun-stale runs them again");
  if (r.series_missing)
    fmt::print(" ({} without this study's time series, run again to store it)", r.series_missing);
  if (r.failed_before) fmt::print(", {} failed before (--retry-failed)", r.failed_before);
  if (o.dry_run) {
    fmt::print("; would run {} with {} threads into {}\n", r.to_run, o.threads, db_path);
    return kExitOk;
  }
  if (r.to_run == 0) {
    fmt::print("; nothing to run ({})\n", db_path);
    return r.failed_before ? kExitFailedJobs : kExitOk;
  }
  fmt::print("; ran {}: {} done, {} diverged, {} failed -> {}\n",
             r.done + r.diverged + r.failed, r.done, r.diverged, r.failed, db_path);
  if (r.interrupted) {
    spdlog::warn("interrupted: {} jobs not run; run the same command again to resume",
                 r.to_run - r.done - r.diverged - r.failed);
    return kExitInterrupted;
  }
  return r.failed || r.failed_before ? kExitFailedJobs : kExitOk;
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
      "Resumes by default: jobs already done in the database are not run again.\n"
      "Exit codes: 0 every job done or diverged, 3 some failed, 2 bad input, 130 Ctrl-C.");
  sub.callback([&action, a] { action = [a] { return run_run(*a); }; });
}

}  // namespace cyclo
