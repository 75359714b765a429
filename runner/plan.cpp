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
    : study_(study), options_(options), sequence_(study), writer_(study.base) {}

bool Plan::next(size_t batch, const Linker& link, std::vector<PlannedJob>& out) {
  if (done_) return false;
  std::vector<JobLink> links;
  std::vector<PlannedJob> jobs;
  std::vector<Case> cases;
  Job job;
  std::string identity;
  while (links.size() < batch) {
    if (!sequence_.next(job)) {
      done_ = true;
      break;
    }
    if (job.index % options_.shards != options_.shard) continue;
    JobLink& l = links.emplace_back();
    l.index = job.index;
    writer_.write(job.value, identity, l.case_diff);
    l.id = job_hash(job.value, identity);
    l.parameters = job_parameters(study_, job.value);
    jobs.push_back({job.index, l.id, job.block, job.local, 0, {}});
    cases.push_back(job.value);
  }
  counts_.repeats = sequence_.repeats();
  if (links.empty()) return !done_;
  const std::vector<JobState> states = link(links);
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Decision d = decide(states[i], options_, recorded_channels(cases[i]));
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
