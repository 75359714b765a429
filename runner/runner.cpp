#include "runner/runner.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <fmt/format.h>
#include <mutex>
#include <thread>

#include "engine/metrics.h"
#include "runner/errors.h"
#include "runner/executor.h"
#include "runner/job.h"
#include "runner/progress.h"
#include "runner/store.h"
#include "runner/text.h"

namespace cyclo {

namespace {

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

// Between the planner and the workers: planned jobs queue here, and a worker claims each
// one as it takes it. A job another live process is simulating is left to it; if this
// study wants a time series of it, it waits at the back until that process is done, and
// is then planned again from what that process stored.
class Dispatcher : public TaskSource {
 public:
  Dispatcher(const Plan& plan, const PlanOptions& options, Store& store, std::atomic<bool>& stop)
      : plan_(plan), options_(options), store_(store), stop_(stop) {}

  void add(std::vector<PlannedJob>& jobs) {
    {
      std::lock_guard lock(mutex_);
      for (auto& j : jobs) queue_.push_back(std::move(j));
    }
    ready_.notify_all();
  }
  void planned_all() {
    {
      std::lock_guard lock(mutex_);
      planned_all_ = true;
    }
    ready_.notify_all();
  }
  long long elsewhere() const { return elsewhere_; }

  std::optional<Task> next() override {
    for (;;) {
      PlannedJob j;
      bool waited = false;
      {
        std::unique_lock lock(mutex_);
        // Ctrl-C sets stop_ from a signal handler, which cannot notify: look now and then.
        while (!ready_.wait_for(lock, std::chrono::milliseconds(200),
                                [&] { return stop_ || !queue_.empty() || planned_all_; })) {
        }
        if (stop_) return std::nullopt;
        if (!queue_.empty()) {
          j = std::move(queue_.front());
          queue_.pop_front();
        } else if (!deferred_.empty()) {
          j = std::move(deferred_.front());
          deferred_.pop_front();
          waited = true;
        } else {
          return std::nullopt;
        }
      }
      if (std::optional<Task> t = dispatch(j, waited)) return t;
    }
  }

 private:
  std::optional<Task> dispatch(PlannedJob& j, bool waited) {
    const Case c = plan_.job_case(j);
    for (;;) {
      switch (store_.claim(j.id, j.version)) {
        case ClaimOutcome::claimed: {
          const Decision& d = j.decision;
          return Task{j.id, c, d.series.value_or(options_.series), d.action == Todo::series_only,
                      d.replaces_result};
        }
        case ClaimOutcome::changed: {  // another process stored it since: plan it again
          const std::optional<JobState> s = store_.state(j.id);
          j.decision = decide(s.value_or(JobState{}), options_, recorded_channels(c));
          j.version = s ? s->version : 0;
          if (j.decision.action == Todo::skip) return std::nullopt;
          continue;
        }
        case ClaimOutcome::held:
          if (!waited) ++elsewhere_;
          if (options_.series.every == 0) return std::nullopt;  // its result serves us
          if (waited) {
            std::unique_lock lock(mutex_);
            ready_.wait_for(lock, std::chrono::milliseconds(500), [&] { return stop_.load(); });
          }
          {
            std::lock_guard lock(mutex_);
            deferred_.push_back(std::move(j));
          }
          return std::nullopt;
      }
    }
  }

  const Plan& plan_;
  const PlanOptions& options_;
  Store& store_;
  std::atomic<bool>& stop_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<PlannedJob> queue_, deferred_;
  bool planned_all_ = false;
  std::atomic<long long> elsewhere_{0};
};

// Every job of the study validated before anything runs: bad input is refused whole.
long long validate_all(const Study& study) {
  JobSequence seq(study);
  Job job;
  while (seq.next(job)) {
  }
  return seq.unique();
}

}  // namespace

RunSummary run_study(const Study& study, ResultsDb& db, const RunOptions& options,
                     std::atomic<bool>& stop) {
  RunSummary sum;
  // A dry run validates as it walks (it runs nothing); a run, before its first job.
  const long long unique = options.dry_run ? 0 : validate_all(study);
  PlanOptions po;
  po.retry_failed = options.retry_failed;
  po.rerun_stale = options.rerun_stale;
  po.commit = current_provenance(options.threads).commit;
  po.series = study.timeseries;
  po.shard = options.shard, po.shards = options.shards;
  Plan plan(study, po);

  StudyRecord record{study.name, study.description, study.yaml_text, study.sets_json(),
                     study.case_text, study.definition_sha256(), study.swept_names(),
                     plan.base_json()};
  if (auto stored = db.study(study.name)) check_definition(*stored, record, options.replace);

  if (options.dry_run) {
    const Linker lookup = [&](const std::vector<JobLink>& links) {
      std::vector<JobState> states;
      for (const JobLink& l : links) states.push_back(db.job_state(l.id).value_or(JobState{}));
      return states;
    };
    std::vector<PlannedJob> planned;
    while (plan.next(4096, lookup, planned)) planned.clear();
    sum.plan = plan.counts();
    return sum;
  }

  const long long study_id = db.put_study(record, options.replace);
  Store store(db, current_provenance(options.threads), stop);
  Dispatcher dispatcher(plan, po, store, stop);
  Progress progress(0);
  std::mutex progress_mutex;
  std::atomic<long long> done{0}, diverged{0}, failed{0};

  // The planner: links the study's jobs in batches (small ones first, so that the first
  // job starts at once) and queues those to run.
  std::exception_ptr planner_error;
  std::thread planner([&] {
    try {
      const Linker link = [&](const std::vector<JobLink>& links) {
        return store.link(study_id, links, plan.base_json());
      };
      std::vector<PlannedJob> planned;
      bool more = true;
      for (size_t batch = 64; more && !stop; batch = std::min<size_t>(2 * batch, 4096)) {
        more = plan.next(batch, link, planned);
        {
          std::lock_guard lock(progress_mutex);
          progress.set_total(plan.counts().to_run);
        }
        dispatcher.add(planned);
        planned.clear();
      }
      if (!more) sum.unlinked = store.unlink_from(study_id, unique);
    } catch (const StorageError&) {
      // the store keeps the error and has set stop
    } catch (...) {
      planner_error = std::current_exception();
      stop = true;
    }
    dispatcher.planned_all();
  });

  std::exception_ptr executor_error;
  try {
    OpenMpExecutor executor(options.threads);
    executor.run(
        dispatcher,
        [&](JobResult&& r) {
          (r.status == JobStatus::done       ? done
           : r.status == JobStatus::diverged ? diverged
                                             : failed)++;
          if (r.status == JobStatus::failed)
            spdlog::warn("job {} failed: {}", r.id.substr(0, 16), r.failure_reason);
          store.push(std::move(r));
          std::lock_guard lock(progress_mutex);
          progress.update(done, diverged, failed);
        },
        stop, {options.job_timeout});
  } catch (const StorageError&) {
  } catch (...) {
    executor_error = std::current_exception();
    stop = true;
  }
  planner.join();
  progress.finish();
  store.finish();
  if (planner_error) std::rethrow_exception(planner_error);
  if (executor_error) std::rethrow_exception(executor_error);

  sum.plan = plan.counts();
  sum.done = done, sum.diverged = diverged, sum.failed = failed;
  sum.elsewhere = dispatcher.elsewhere();
  const StoreCounts sc = store.counts();
  sum.kept_results = sc.kept_results;
  sum.series_not_stored = sc.series_not_stored;
  sum.lost = sc.lost;
  sum.relinked = store.relinked();
  sum.storage_error = store.error();
  sum.interrupted = stop && !sum.storage_error;
  return sum;
}

}  // namespace cyclo
