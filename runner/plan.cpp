#include "runner/plan.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "db/json.h"
#include "engine/simulate.h"

namespace cyclo {

namespace {

bool has(const std::vector<std::string>& list, const std::string& name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

}  // namespace

const std::vector<std::string>& recorded_channels(const Case& c) {
  thread_local std::map<std::pair<int, int>, std::vector<std::string>> cache;
  auto& names = cache[{c.gearbox.sleeves, c.gearbox.output.pins}];
  if (names.empty()) names = channel_names(c);
  return names;
}

bool serves(int every, const std::vector<std::string>& columns, const TimeseriesRequest& want,
            const std::vector<std::string>& channels) {
  if (want.every == 0) return true;
  if (every == 0 || want.every % every != 0) return false;
  const auto& asked = want.channels.empty() ? channels : want.channels;
  return std::all_of(asked.begin(), asked.end(), [&](const std::string& n) {
    return !has(channels, n) || has(columns, n);
  });
}

TimeseriesRequest joined(int every, const std::vector<std::string>& columns,
                         const TimeseriesRequest& want) {
  if (every == 0) return want;
  TimeseriesRequest r;
  r.every = want.every == 0 ? every : std::gcd(every, want.every);
  if (want.every != 0 && want.channels.empty()) return r;  // every channel
  r.channels = want.channels;
  for (const auto& n : columns)
    if (n != "t" && !has(r.channels, n)) r.channels.push_back(n);
  return r;
}

Decision decide(const JobState& stored, const PlanOptions& o,
                const std::vector<std::string>& channels) {
  Decision d;
  d.result = is_result(stored.status);
  if (!d.result) {
    d.failed_before = stored.status == JobStatus::failed && !o.retry_failed;
    if (!d.failed_before) d.action = Todo::run;
    return d;
  }
  d.stale = stored.commit != o.commit;
  d.stale_metrics = stored.stale_metrics;
  const std::vector<std::string> columns =
      stored.series_every ? json_strings(stored.series_columns) : std::vector<std::string>{};
  if ((d.stale || d.stale_metrics) && o.rerun_stale) {
    d.action = Todo::run;
    d.replaces_result = true;
    d.series = joined(stored.series_every, columns, o.series);
    return d;
  }
  if (serves(stored.series_every, columns, o.series, channels)) return d;
  if (!stored.series_refused.empty() && !o.retry_failed) {
    d.series_refused = true;
    return d;
  }
  d.series_missing = true;
  d.action = Todo::series_only;
  d.series = joined(stored.series_every, columns, o.series);
  return d;
}

Plan::Plan(const Study& study, const PlanOptions& options)
    : study_(study), options_(options), sequence_(study), writer_(study.base, study.swept) {}

bool Plan::next(size_t batch, const Linker& link, std::vector<PlannedJob>& out) {
  if (done_) return false;
  // The walk finds the repeats in order; the jobs' cases, texts and ids are made on two threads.
  std::vector<Job>& walked = walked_;
  walked.clear();
  while (!done_ && walked.size() < batch) {
    done_ = !sequence_.next(batch - walked.size(), walked);
    std::erase_if(walked, [&](const Job& j) { return j.index % options_.shards != options_.shard; });
  }
  const long n = static_cast<long>(walked.size());
  std::vector<JobLink> links(walked.size());
  std::vector<PlannedJob> jobs(walked.size());
#pragma omp parallel for schedule(static) num_threads(2) if (n >= 1024)
  for (long i = 0; i < n; ++i) {
    thread_local std::string identity;
    const Job& w = walked[static_cast<size_t>(i)];
    JobLink& l = links[static_cast<size_t>(i)];
    l.index = w.index;
    writer_.write(w.value, identity, l.case_diff);
    l.id = writer_.job_hash(w.value, identity);
    l.parameters = job_parameters(study_, w.value);
    jobs[static_cast<size_t>(i)] = {w.index, l.id, w.block, w.local, 0, {}};
  }
  counts_.repeats = sequence_.repeats();
  if (links.empty()) return !done_;
  const std::vector<JobState> states = link(links);
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Decision d = decide(states[i], options_, recorded_channels(walked[i].value));
    ++counts_.jobs;
    counts_.already += d.result && !(d.replaces_result);
    counts_.stale += d.stale;
    counts_.stale_metrics += d.stale_metrics;
    counts_.series_missing += d.series_missing;
    counts_.series_refused += d.series_refused;
    counts_.failed_before += d.failed_before;
    if (d.action == Todo::skip) continue;
    ++counts_.to_run;
    jobs[i].decision = d;
    jobs[i].version = states[i].version;
    out.push_back(std::move(jobs[i]));
  }
  return !done_;
}

}  // namespace cyclo
