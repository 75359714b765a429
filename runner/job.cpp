#include "runner/job.h"

#include <unistd.h>

#include <ctime>
#include <fmt/format.h>

#include "engine/metrics.h"
#include "engine/simulate.h"
#include "engine/static.h"
#include "runner/build_info.h"

namespace cyclo {

namespace {

// Keeps the requested channels of every `every`-th row for the database.
class StoredSeries : public SeriesSink {
 public:
  StoredSeries(const TimeseriesRequest& req, JobResult& out) : req_(req), out_(out) {}
  void columns(std::span<const std::string> names) override {
    for (size_t i = 0; i < names.size(); ++i)
      if (i == 0 || req_.channels.empty() ||
          std::find(req_.channels.begin(), req_.channels.end(), names[i]) != req_.channels.end()) {
        keep_.push_back(i);
        out_.columns.push_back(names[i]);
      }
  }
  void row(std::span<const double> values) override {
    for (size_t i : keep_) out_.rows.push_back(values[i]);
  }

 private:
  const TimeseriesRequest& req_;
  JobResult& out_;
  std::vector<size_t> keep_;
};

}  // namespace

std::string host_name() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

std::string utc_now() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

const WriterDefinitions& engine_definitions() {
  static const WriterDefinitions defs = [] {
    WriterDefinitions w;
    auto record = [](const MetricDefinition& d) {
      return MetricDefinitionRecord{std::string(d.name), d.version, std::string(d.label),
                                    std::string(d.unit), std::string(d.meaning)};
    };
    for (const MetricDefinition& d : metric_table()) w.metrics.push_back(record(d));
    for (const MetricDefinition& d : retired_metric_definitions()) w.retired.push_back(record(d));
    const SeriesFingerprint f = series_fingerprint_method();
    w.fingerprint = {std::string(f.name), std::string(f.algorithm), std::string(f.covers)};
    return w;
  }();
  return defs;
}

Provenance current_provenance(int threads) {
  const BuildInfo& b = build_info();
  Provenance p;
  p.version = b.version;
  p.commit = b.commit.substr(0, b.commit.find("-dirty"));
  p.dirty = b.commit.ends_with("-dirty");
  p.compiler = b.compiler;
  p.flags = b.flags;
  p.build_type = b.build_type;
  p.eigen = b.eigen;
  p.sqlite = b.sqlite;
  p.yaml_cpp = b.yaml_cpp;
  p.host = host_name();
  p.threads = threads;
  return p;
}

std::optional<JobResult> execute_job(const std::string& id, const Case& c,
                                     const TimeseriesRequest& series, const JobControl& control) {
  JobResult r;
  r.id = id;
  r.host = host_name();
  r.thread = control.thread;
  r.started = utc_now();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    const auto model = build_model(c);
    StoredSeries sink(series, r);
    RunControl rc;
    rc.stop = control.stop;
    if (control.timeout_seconds) rc.deadline = t0 + std::chrono::seconds(*control.timeout_seconds);
    if (series.every > 0) {
      rc.every = series.every;
      rc.sink = &sink;
      r.every = series.every;
    }
    const SimulationResult s = run_analysis(*model, rc);  // dynamic or static
    if (s.termination == Termination::stopped) return std::nullopt;
    r.end_time = s.end_time;
    r.series_fingerprint = s.series_fingerprint;
    const auto table = metric_table();
    for (size_t i = 0; i < table.size(); ++i)
      r.metrics.push_back({std::string(table[i].name), table[i].version, s.metrics[i]});
    switch (s.termination) {
      case Termination::completed:
        r.status = JobStatus::done;
        break;
      case Termination::diverged:
        r.status = JobStatus::diverged;
        r.failure_reason = s.failure_reason;
        break;
      default:
        r.status = JobStatus::failed;
        r.failure_reason = "timeout: " + s.failure_reason;
        r.metrics.clear();
        r.columns.clear(), r.rows.clear(), r.every = 0;
        break;
    }
  } catch (const std::exception& e) {
    const std::string started = r.started;
    r = JobResult{};
    r.id = id;
    r.status = JobStatus::failed;
    r.failure_reason = e.what();
    r.host = host_name();
    r.thread = control.thread;
    r.started = started;
  }
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.finished = utc_now();
  return r;
}

}  // namespace cyclo
