// The plan of a run (ninja's Plan): from a study and the states the database holds, which
// jobs to run and why.
//
// Design note. decide() is the whole policy, a pure function of one job's stored state
// and the run's options: resume (a stored result is not run again), --retry-failed,
// --rerun-stale, and the time series a study asks for (a job keeps one series, shared by
// the studies that hold it). Plan walks the study lazily in batches: each batch of jobs is
// handed to a linker (the database links them to the study and returns their states) and
// comes back decided. What it keeps per job is the study's repeat check (JobSequence) and,
// in PlannedJob, a few dozen bytes: the case itself is made again from its place in the
// sweep when the job is dispatched.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "db/results.h"
#include "runner/case_file.h"
#include "runner/study.h"

namespace cyclo {

struct PlanOptions {
  bool retry_failed = false;  // run failed jobs again
  bool rerun_stale = false;   // recompute results of another commit or of older metrics
  std::string commit;         // this cyclo's commit
  TimeseriesRequest series;   // what the study asks for
  int shard = 0, shards = 1;  // the jobs with index % shards == shard
};

enum class Todo {
  skip,         // nothing to do
  run,          // simulate and store the result
  series_only,  // a stored result run again for the time series the study asks for
};

struct Decision {
  Todo action = Todo::skip;
  std::optional<TimeseriesRequest> series;  // what the run stores, when not the study's request
  bool replaces_result = false;  // recomputes a stored result (--rerun-stale)
  // What the job was, for the run's summary.
  bool result = false;          // a stored result (done or diverged)
  bool stale = false;           // of those, computed by another commit
  bool stale_metrics = false;   // of those, with metrics of other definitions
  bool failed_before = false;   // failed, and not retried
  bool series_missing = false;  // a result without the series this study asks for
  bool series_refused = false;  // its series was too large to store: not tried again
};

// The policy. `channels` are the names the job records.
Decision decide(const JobState& stored, const PlanOptions& options,
                const std::vector<std::string>& channels);

// A stored series serves a request when it is at least as fine (its `every` divides the
// request's) and holds the channels asked for that the job records.
bool serves(int every, const std::vector<std::string>& columns, const TimeseriesRequest& want,
            const std::vector<std::string>& channels);
// What a job that is run again stores: its stored series and the request together (the
// finer sampling of the two, their channels), so that no study's series is lost.
TimeseriesRequest joined(int every, const std::vector<std::string>& columns,
                         const TimeseriesRequest& want);

// A job of the plan, as the executor gets it.
struct PlannedJob {
  long long index = 0;  // in the study
  std::string id;       // job hash
  int block = 0;        // where the sweep makes it (JobSequence::job_at)
  long long local = 0;
  long long version = 0;  // of the stored state it was decided from (claims check it)
  Decision decision;
};

// Links a batch of jobs to the study (in the database, or nowhere for a dry run) and
// returns their states, in order.
using Linker = std::function<std::vector<JobState>(const std::vector<JobLink>&)>;

struct PlanCounts {
  long long jobs = 0, repeats = 0, already = 0, stale = 0, stale_metrics = 0,
            series_missing = 0, series_refused = 0, failed_before = 0, to_run = 0;
};

class Plan {
 public:
  Plan(const Study& study, const PlanOptions& options);
  // The base case's identity JSON (the database keeps it once; jobs keep their difference).
  const std::string& base_json() const { return writer_.base_identity(); }
  // Walks up to `batch` more jobs of the study (of this shard), links them, and appends
  // those to run to `out`. False when the study is walked to its end. Throws InputError for
  // a job that fails validation.
  bool next(size_t batch, const Linker& link, std::vector<PlannedJob>& out);
  const PlanCounts& counts() const { return counts_; }
  // The case of a planned job.
  Case job_case(const PlannedJob& j) const { return sequence_.job_at(j.block, j.local); }
  const Study& study() const { return study_; }

 private:
  const Study& study_;
  PlanOptions options_;
  JobSequence sequence_;
  CaseJsonWriter writer_;
  PlanCounts counts_;
  bool done_ = false;
  std::vector<Job> walked_;  // next()'s batch, kept between calls
};

// The channel names a case records (cached per sleeve and pin count).
const std::vector<std::string>& recorded_channels(const Case& c);

}  // namespace cyclo
