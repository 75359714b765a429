#include "runner/runner.h"

#include <omp.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <deque>
#include <fmt/format.h>
#include <map>
#include <mutex>
#include <numeric>
#include <thread>

#include "engine/simulate.h"
#include "runner/errors.h"
#include "runner/job.h"
#include "runner/progress.h"
#include "runner/text.h"

namespace cyclo {

std::atomic<bool> g_interrupted{false};

namespace {

// Ctrl-C, or SIGTERM (Slurm's scancel, a time limit): stop as cleanly as possible.
extern "C" void on_interrupt(int sig) {
  g_interrupted = true;
  std::signal(sig, SIG_DFL);  // a second one ends the process at once
}

struct Todo {
  std::string id;
  Case value;
  std::optional<TimeseriesRequest> series;  // when not the study's own request
  bool series_only = false;                 // a finished job run again for its time series
};

// Channel names per (sleeves, pins): a resumed study asks for them once per finished job.
class ChannelNames {
 public:
  const std::vector<std::string>& of(const Case& c) {
    auto& names = cache_[{c.gearbox.sleeves, c.gearbox.output.pins}];
    if (names.empty()) names = channel_names(c);
    return names;
  }

 private:
  std::map<std::pair<int, int>, std::vector<std::string>> cache_;
};

bool has(const std::vector<std::string>& list, const std::string& name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

// The time series is not part of a job's identity, and the database keeps one per job, so
// jobs shared by studies share it. A stored series serves a request when it is at least as
// fine (its `every` divides the request's) and holds the channels asked for that the job
// records (a study sweeping the sleeve count asks for sleeves some jobs lack).
bool serves(const JobState& stored, const TimeseriesRequest& want, const std::vector<std::string>& names) {
  if (want.every == 0) return true;
  if (stored.series_every == 0 || want.every % stored.series_every != 0) return false;
  const auto& asked = want.channels.empty() ? names : want.channels;
  return std::all_of(asked.begin(), asked.end(), [&](const std::string& n) {
    return !has(names, n) || has(stored.series_columns, n);
  });
}

// What a finished job running again stores: the stored series and the request together
// (the finer sampling of the two, their channels), so that no study's series is lost.
TimeseriesRequest joined(const JobState& stored, const TimeseriesRequest& want) {
  if (stored.series_every == 0) return want;
  TimeseriesRequest r;
  r.every = want.every == 0 ? stored.series_every : std::gcd(stored.series_every, want.every);
  if (want.every != 0 && want.channels.empty()) return r;  // every channel
  r.channels = want.channels;
  for (const auto& n : stored.series_columns)
    if (n != "t" && !has(r.channels, n)) r.channels.push_back(n);
  return r;
}

// The single writer: results arrive from the simulating threads, each is stored in its own
// transaction, in the order the jobs finished.
class Writer {
 public:
  Writer(ResultsDb& db, const Provenance& p) : db_(db), provenance_(p), thread_([this] { loop(); }) {}
  ~Writer() { finish(); }

  void push(JobResult r) {
    {
      std::lock_guard lock(mutex_);
      queue_.push_back(std::move(r));
    }
    ready_.notify_one();
  }
  // Stores what is queued and stops; rethrows a storage error.
  void finish() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    ready_.notify_one();
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  void loop() {
    for (;;) {
      std::unique_lock lock(mutex_);
      ready_.wait(lock, [&] { return closed_ || !queue_.empty(); });
      if (queue_.empty()) return;
      JobResult r = std::move(queue_.front());
      queue_.pop_front();
      lock.unlock();
      try {
        if (!error_ && !db_.store(r, provenance_))
          spdlog::warn("job {}: run again for its time series, it gave other results than the "
                       "stored ones (another cyclo commit?): series not stored; --rerun-stale "
                       "recomputes the job",
                       r.id.substr(0, 16));
      } catch (...) {
        error_ = std::current_exception();
      }
    }
  }

  ResultsDb& db_;
  Provenance provenance_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<JobResult> queue_;
  bool closed_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

// Refuses a stored study of the same name with another definition, showing what differs.
void check_definition(const StudyRecord& stored, const StudyRecord& now, bool replace) {
  if (stored.definition_sha256 == now.definition_sha256 || replace) return;
  std::string diff;
  auto compare = [&](const char* what, const std::string& a, const std::string& b) {
    if (a == b) return;
    diff += fmt::format("  {} differs:\n{}", what, line_diff(a, b));
  };
  compare("the study file", stored.yaml_text, now.yaml_text);
  compare("the --set overrides", stored.sets_json + "\n", now.sets_json + "\n");
  compare("the case file", stored.case_text, now.case_text);
  throw InputError(fmt::format(
      "study '{}' is stored in the database with another definition:\n{}"
      "Give the study a new name, or run with --replace to link the name to the new jobs "
      "(every stored result is kept).",
      now.name, diff));
}

}  // namespace

RunSummary run_study(const Study& study, ResultsDb& db, const RunOptions& options) {
  RunSummary sum;
  const std::string commit = current_provenance(options.threads).commit;

  // Expand: every unique job (validated), with its id; this shard's only.
  std::vector<StudyJob> links;
  std::vector<Todo> all;
  JobSequence seq(study);
  Job job;
  while (seq.next(job)) {
    if (job.index % options.shards != options.shard) continue;
    std::string json = case_json(job.value);
    StudyJob link{job.index, job_hash(json), std::move(json), job_parameters(study, job.value)};
    all.push_back({link.id, job.value, study.timeseries});
    links.push_back(std::move(link));
  }
  sum.jobs = static_cast<long long>(links.size());
  sum.repeats = seq.repeats();

  StudyRecord record{study.name, study.description, study.yaml_text, study.sets_json(),
                     study.case_text, study.definition_sha256(), study.swept_names()};
  for (auto name : metric_names()) record.metrics.emplace_back(name);
  if (auto stored = db.study(study.name)) check_definition(*stored, record, options.replace);

  std::vector<std::string> ids;
  for (const auto& l : links) ids.push_back(l.id);
  const auto states = db.job_states(ids);
  std::vector<Todo> todo;
  ChannelNames names;
  for (auto& t : all) {
    auto it = states.find(t.id);
    const JobStatus s = it == states.end() ? JobStatus::pending : it->second.status;
    const bool result = s == JobStatus::done || s == JobStatus::diverged;
    const bool stale = result && it->second.commit != commit;
    sum.already += result;
    sum.stale += stale;
    sum.failed_before += s == JobStatus::failed && !options.retry_failed;
    if (result) {
      const bool rerun = stale && options.rerun_stale;
      t.series_only = !rerun && !serves(it->second, study.timeseries, names.of(t.value));
      sum.series_missing += t.series_only;
      if (!rerun && !t.series_only) continue;
      t.series = joined(it->second, study.timeseries);
    } else if (s == JobStatus::failed && !options.retry_failed) {
      continue;
    }
    todo.push_back(std::move(t));
  }
  sum.to_run = static_cast<long long>(todo.size());
  if (options.rerun_stale) sum.already -= sum.stale;
  if (options.dry_run) return sum;
  db.put_study(record, links, options.replace);
  if (todo.empty()) return sum;

  g_interrupted = false;
  auto previous_int = std::signal(SIGINT, on_interrupt);
  auto previous_term = std::signal(SIGTERM, on_interrupt);
  Writer writer(db, current_provenance(options.threads));
  Progress progress(sum.to_run);
  std::atomic<size_t> next{0};
  std::atomic<long long> done{0}, diverged{0}, failed{0};
  std::mutex progress_mutex;

#pragma omp parallel num_threads(options.threads)
  {
    JobControl control{&g_interrupted, options.job_timeout, omp_get_thread_num()};
    for (;;) {
      const size_t i = next++;
      if (i >= todo.size() || g_interrupted) break;
      std::optional<JobResult> r =
          execute_job(todo[i].id, todo[i].value, todo[i].series.value_or(study.timeseries), control);
      if (!r) break;  // abandoned after Ctrl-C
      r->series_only = todo[i].series_only;
      (r->status == JobStatus::done ? done : r->status == JobStatus::diverged ? diverged : failed)++;
      if (r->status == JobStatus::failed)
        spdlog::warn("job {} failed: {}", r->id.substr(0, 16), r->failure_reason);
      writer.push(std::move(*r));
      std::lock_guard lock(progress_mutex);
      progress.update(done, diverged, failed);
    }
  }
  progress.finish();
  writer.finish();
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  sum.done = done, sum.diverged = diverged, sum.failed = failed;
  sum.interrupted = g_interrupted;
  return sum;
}

}  // namespace cyclo
