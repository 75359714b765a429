// A run of a study (ninja's Builder): the plan (runner/plan.h) walks the study in a
// planner thread, linking its jobs and queueing those to run; the executor
// (runner/executor.h) runs them on OpenMP threads, claiming each job as it takes it; the
// store (runner/store.h) writes everything. Several `cyclo run` of one database on one
// machine share the work this way: a job claimed by another live process is left to it.
#pragma once

#include <atomic>
#include <map>
#include <optional>
#include <string>

#include "db/results.h"
#include "runner/plan.h"
#include "runner/study.h"

namespace cyclo {

struct RunOptions {
  int threads = 1;
  bool retry_failed = false;  // run failed jobs again
  bool rerun_stale = false;   // recompute jobs of another commit or older metric definitions
  bool replace = false;       // re-link a study whose definition changed
  bool dry_run = false;       // say what would run, run nothing
  std::optional<long long> job_timeout;  // [s] wall clock per job
  int shard = 0, shards = 1;             // run only jobs with index % shards == shard
};

struct RunSummary {
  PlanCounts plan;                    // what the study is and what was to run
  long long done = 0, diverged = 0, failed = 0;  // simulated by this run
  long long elsewhere = 0;        // left to another process that was running them
  long long kept_results = 0;     // failures not stored over a stored result
  long long series_not_stored = 0;
  long long relinked = 0;         // links that moved: the same definition expands differently
  long long unlinked = 0;         // links beyond the study's jobs, removed
  long long lost = 0;             // results not stored (storage error)
  std::map<std::string, long long> boundaries;  // design points by outcome (boundary studies)
  bool interrupted = false;
  std::optional<std::string> storage_error;
};

// Runs (or, dry, plans) the study into `db`. `stop` is set by the caller (Ctrl-C) to
// abandon the jobs in flight; the store sets it on a storage error. Throws InputError for
// bad input (before any job runs).
RunSummary run_study(const Study& study, ResultsDb& db, const RunOptions& options,
                     std::atomic<bool>& stop);

}  // namespace cyclo
