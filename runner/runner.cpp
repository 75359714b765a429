#include "runner/runner.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <fmt/format.h>
#include <mutex>
#include <thread>

#include "engine/metrics.h"
#include "runner/boundary.h"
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

// The finished jobs of a run: counted by status, a failure said, each stored, and the
// progress line kept up to date (from the workers and the planner).
class Tally {
 public:
  void set_total(long long jobs) {
    std::lock_guard lock(mutex_);
    progress_.set_total(jobs);
  }
  void add(JobResult&& r, Store& store) {
    (r.status == JobStatus::done       ? done_
     : r.status == JobStatus::diverged ? diverged_
                                       : failed_)++;
    if (r.status == JobStatus::failed)
      spdlog::warn("job {} failed: {}", r.id.substr(0, 16), r.failure_reason);
    store.push(std::move(r));
    std::lock_guard lock(mutex_);
    progress_.update(done_, diverged_, failed_);
  }
  void finish() { progress_.finish(); }
  void count(RunSummary& sum) const {
    sum.done = done_, sum.diverged = diverged_, sum.failed = failed_;
  }

 private:
  Progress progress_{0};
  std::mutex mutex_;  // of progress_
  std::atomic<long long> done_{0}, diverged_{0}, failed_{0};
};

// What the store says at the end of a run.
void count_store(const Store& store, RunSummary& sum) {
  const StoreCounts sc = store.counts();
  sum.kept_results = sc.kept_results;
  sum.series_not_stored = sc.series_not_stored;
  sum.lost = sc.lost;
  sum.relinked = store.relinked();
  sum.storage_error = store.error();
}

// Between the planner and the workers: planned jobs queue here, and a worker claims each
// one as it takes it. A job another live process is simulating is left to it; if this
// study wants a time series of it, it waits at the back until that process is done, and
// is then planned again from what that process stored.
class Dispatcher : public TaskSource {
 public:
  using CaseOf = std::function<Case(const PlannedJob&)>;
  Dispatcher(CaseOf case_of, const PlanOptions& options, Store& store, std::atomic<bool>& stop)
      : case_of_(std::move(case_of)), options_(options), store_(store), stop_(stop) {}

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
    const Case c = case_of_(j);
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

  CaseOf case_of_;
  const PlanOptions& options_;
  Store& store_;
  std::atomic<bool>& stop_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<PlannedJob> queue_, deferred_;
  bool planned_all_ = false;
  std::atomic<long long> elsewhere_{0};
};

// Every job of the study validated before anything runs: bad input is refused whole. A
// boundary study's design points are validated at both ends of its range.
long long validate_all(const Study& study) {
  JobSequence seq(study);
  Job job;
  while (seq.next(job))
    if (const auto& b = study.boundary)
      for (const double x : {b->low, b->high}) {
        Case c = job.value;
        assign_number(c, b->key, x);
        if (const auto problems = validate(c); !problems.empty())
          throw InputError(fmt::format("{}{}: {} (at design point {} with {} = {})",
                                       b->origin.prefix(), problems[0].key, problems[0].message,
                                       job.index, case_keys()[static_cast<size_t>(b->key)], x));
      }
  return seq.unique();
}

// A boundary study (runner/boundary.h) in rounds: each round plans the next evaluations of
// every unfinished design point, links them, runs those not stored on the executor, waits
// until they are stored and reads the criterion back from the database for the next round.
// A dry run replays what is stored and counts what the first missing evaluations would
// run.
void run_boundary(const Study& study, ResultsDb& db, const RunOptions& options,
                  const PlanOptions& po, const StudyRecord& record, std::atomic<bool>& stop,
                  RunSummary& sum) {
  const BoundarySpec& spec = *study.boundary;
  const long long per_point = spec.max_jobs();  // member k of evaluation e: e * M + k
  const int members = spec.members;
  const std::string key = case_keys()[static_cast<size_t>(spec.key)];
  // b_<study> shows neither the searched key nor the members' perturbation.
  std::vector<std::string> hidden = {key};
  if (members > 1) hidden.push_back("solver.perturbation");
  const std::string metric_version = [&] {
    for (const auto& d : metric_table())
      if (d.name == spec.metric) return std::to_string(d.version);
    return std::string();
  }();
  struct Point {
    long long index;  // the design point's index in the study
    Case value;
    BoundarySearch search;
    bool waiting = false;  // its next evaluation is not stored yet (dry run: not run)
  };
  std::vector<Point> points;
  long long all_points = 0;
  {
    JobSequence seq(study);
    Job job;
    while (seq.next(job)) {
      ++all_points;
      if (job.index % po.shards == po.shard)
        points.push_back({job.index, job.value, BoundarySearch(spec)});
    }
  }
  CaseJsonWriter writer(study.base, study.swept);
  std::optional<Store> store;
  long long study_id = -1;
  if (!options.dry_run) {
    study_id = db.put_study(record, options.replace);
    store.emplace(db, current_provenance(options.threads), stop);
  }
  Tally tally;
  PlanCounts& counts = sum.plan;
  auto rows = [&] {
    std::vector<BoundaryRow> out;
    for (const Point& p : points) {
      const BoundarySearch& s = p.search;
      if (s.evaluations() == 0 && !s.finished()) continue;
      BoundaryRow r{p.index, p.index * per_point, std::nullopt, std::nullopt, s.holds_low(),
                    s.holds_high(), s.evaluations(), outcome_name(s.outcome()), s.note(),
                    s.finished()};
      r.jobs = static_cast<long long>(s.evaluations()) * members;
      if (s.evaluations() > 0) r.low = s.low(), r.high = s.high();
      out.push_back(std::move(r));
    }
    return out;
  };

  std::exception_ptr error;
  try {
    for (;;) {
      // The round's jobs, in the order of the design points: each evaluation's members
      // together.
      struct Evaluation {
        Point* point;
        std::string id;
        Case value;
      };
      std::vector<Evaluation> round;
      std::vector<JobLink> links;
      for (Point& p : points) {
        if (p.search.finished() || (p.waiting && options.dry_run)) continue;
        int e = p.search.evaluations();
        for (const double x : p.search.next()) {
          Case c = p.value;
          assign_number(c, spec.key, x);
          if (const auto problems = validate(c); !problems.empty()) {
            p.search.fail(fmt::format("{} = {}: {}: {}", key, x, problems[0].key,
                                      problems[0].message));
            break;
          }
          for (int k = 0; k < members; ++k) {
            if (members > 1) c.solver.perturbation = k;
            std::string identity, diff;
            writer.write(c, identity, diff);
            JobLink l{p.index * per_point + e * members + k, writer.job_hash(c, identity), diff,
                      job_parameters(study, c)};
            round.push_back({&p, l.id, c});
            links.push_back(std::move(l));
          }
          ++e;
        }
      }
      if (round.empty()) break;
      const std::vector<JobState> states = options.dry_run
                                               ? db.job_states(links)
                                               : store->link(study_id, links, writer.base_identity());

      std::vector<PlannedJob> planned;
      for (size_t i = 0; i < round.size(); ++i) {
        const Decision d = decide(states[i], po, recorded_channels(round[i].value));
        ++counts.jobs;
        counts.already += d.result && !d.replaces_result;
        counts.stale += d.stale;
        counts.stale_metrics += d.stale_metrics;
        counts.series_missing += d.series_missing;
        counts.series_refused += d.series_refused;
        counts.failed_before += d.failed_before;
        if (d.action == Todo::skip) continue;
        ++counts.to_run;
        planned.push_back({links[i].index, round[i].id, 0, static_cast<long long>(i),
                           states[i].version, d});
      }
      if (!options.dry_run && !planned.empty()) {
        {  // at most: the runs so far and every evaluation the points may still need
          long long later = 0;
          for (const Point& p : points)
            if (!p.search.finished())
              later += (spec.max_evaluations() - p.search.evaluations() -
                        static_cast<long long>(p.search.next().size())) *
                       members;
          tally.set_total(counts.to_run + later);
        }
        Dispatcher dispatcher(
            [&round](const PlannedJob& j) { return round[static_cast<size_t>(j.local)].value; },
            po, *store, stop);
        dispatcher.add(planned);
        dispatcher.planned_all();
        OpenMpExecutor executor(options.threads);
        executor.run(
            dispatcher, [&](JobResult&& r) { tally.add(std::move(r), *store); }, stop,
            {options.job_timeout});
        sum.elsewhere += dispatcher.elsewhere();
        store->flush();
      }
      if (stop) break;

      // The stored criterion, in the order of the evaluations: a point takes its results
      // up to the first evaluation with a member not stored (another process holds it:
      // the next round plans it again).
      // (A dry run reads every job's: the study may not be stored yet.)
      const Outcomes stored = options.dry_run ? db.outcomes() : store->outcomes(study.name);
      bool progressed = false;
      for (Point& p : points) p.waiting = false;
      for (size_t first = 0; first < round.size(); first += members) {
        Point& p = *round[first].point;
        if (p.waiting || p.search.finished()) continue;
        std::vector<std::optional<double>> values;
        for (size_t i = first; i < first + members; ++i) {
          auto it = stored.find(round[i].id);
          if (it == stored.end()) break;
          const JobOutcome& o = it->second;
          auto v = o.metrics.find(spec.metric);
          auto version = o.versions.find(spec.metric);
          const bool current = v != o.metrics.end() && version != o.versions.end() &&
                               std::to_string(version->second) == metric_version;
          values.push_back(current ? v->second : std::nullopt);
        }
        if (values.size() == static_cast<size_t>(members)) {
          p.search.record(values);
          progressed = true;
          continue;
        }
        p.waiting = true;
        for (size_t i = first; i < first + members; ++i) {
          const std::optional<JobState> s =
              options.dry_run ? db.job_state(round[i].id) : store->state(round[i].id);
          if (!s || s->status != JobStatus::failed) continue;
          const long long j = links[i].index - p.index * per_point;
          p.search.fail(fmt::format(
              "evaluation {}{} at {} = {} failed (job {}); "
              "--retry-failed runs it again",
              j / members, members > 1 ? fmt::format(" (member {})", j % members) : "", key,
              key_number(round[i].value, spec.key).value_or(0), round[i].id.substr(0, 16)));
          p.waiting = false;
          progressed = true;
          break;
        }
      }
      if (!options.dry_run) store->put_boundaries(study_id, hidden, per_point, rows());
      // Nothing stored by this round: another process is running its jobs.
      if (!progressed && !options.dry_run)
        for (int i = 0; i < 10 && !stop; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (store && !stop) {
      store->put_boundaries(study_id, hidden, per_point, rows());
      const bool all_finished = std::all_of(points.begin(), points.end(),
                                            [](const Point& p) { return p.search.finished(); });
      if (all_finished && po.shards == 1)
        sum.unlinked = store->unlink_from(study_id, all_points * per_point);
    }
  } catch (const StorageError&) {
    // the store keeps the error and has set stop
  } catch (...) {
    error = std::current_exception();
    stop = true;
  }
  tally.finish();
  for (const Point& p : points) ++sum.boundaries[outcome_name(p.search.outcome())];
  if (store) {
    store->finish();
    count_store(*store, sum);
  }
  if (error) std::rethrow_exception(error);
  tally.count(sum);
  sum.interrupted = stop && !sum.storage_error;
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
  if (study.boundary) {
    run_boundary(study, db, options, po, record, stop, sum);
    return sum;
  }

  if (options.dry_run) {
    const Linker lookup = [&](const std::vector<JobLink>& links) { return db.job_states(links); };
    std::vector<PlannedJob> planned;
    while (plan.next(4096, lookup, planned)) planned.clear();
    sum.plan = plan.counts();
    return sum;
  }

  const long long study_id = db.put_study(record, options.replace);
  Store store(db, current_provenance(options.threads), stop);
  Dispatcher dispatcher([&plan](const PlannedJob& j) { return plan.job_case(j); }, po, store,
                        stop);
  Tally tally;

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
        tally.set_total(plan.counts().to_run);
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
        dispatcher, [&](JobResult&& r) { tally.add(std::move(r), store); }, stop,
        {options.job_timeout});
  } catch (const StorageError&) {
  } catch (...) {
    executor_error = std::current_exception();
    stop = true;
  }
  planner.join();
  tally.finish();
  store.finish();
  if (planner_error) std::rethrow_exception(planner_error);
  if (executor_error) std::rethrow_exception(executor_error);

  sum.plan = plan.counts();
  tally.count(sum);
  sum.elsewhere = dispatcher.elsewhere();
  count_store(store, sum);
  sum.interrupted = stop && !sum.storage_error;
  return sum;
}

}  // namespace cyclo
