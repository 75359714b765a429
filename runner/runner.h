// The study runner (ninja's Plan/Builder/Status, for simulations): works out which jobs of
// a study are still to do, simulates them on OpenMP threads, and hands each finished job
// to one writer that stores it in its own transaction, so an interrupted run loses at
// most the jobs in flight and the next run resumes.
#pragma once

#include <atomic>
#include <optional>
#include <string>

#include "db/results.h"
#include "runner/study.h"

namespace cyclo {

struct RunOptions {
  int threads = 1;
  bool retry_failed = false;  // run failed jobs again
  bool rerun_stale = false;   // run jobs stored by another cyclo commit again
  bool replace = false;       // re-link a study whose definition changed
  bool dry_run = false;       // say what would run, run nothing
  std::optional<long long> job_timeout;  // [s] wall clock per job
  int shard = 0, shards = 1;             // run only jobs with index % shards == shard
};

struct RunSummary {
  long long jobs = 0;       // unique jobs of the study (of this shard)
  long long repeats = 0;    // sweep entries that repeat another job
  long long already = 0;    // done or diverged before this run
  long long stale = 0;      // of those, computed by another commit
  long long series_missing = 0;  // of those, without the time series the study asks for
  long long to_run = 0;
  long long done = 0, diverged = 0, failed = 0;  // this run
  long long failed_before = 0;  // failed earlier and not retried
  bool interrupted = false;
};

// Set by the SIGINT/SIGTERM handler that run_study installs; jobs in flight are abandoned.
extern std::atomic<bool> g_interrupted;

RunSummary run_study(const Study& study, ResultsDb& db, const RunOptions& options);

}  // namespace cyclo
