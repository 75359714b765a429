// Time to store one job's result (the engine's metrics, 2 swept parameters, no time series)
// in a results database on a real file in WAL mode: `bench_db_store [jobs] [directory]`.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "db/results.h"
#include "engine/metrics.h"
#include "engine/sha256.h"
#include "runner/job.h"

namespace {

using namespace cyclo;

std::vector<JobLink> make_jobs(int n) {
  std::vector<JobLink> jobs;
  for (int i = 0; i < n; ++i) {
    const std::string json = fmt::format("{{\"profile\":{{\"fd_step\":{},\"points\":{}}}}}", i, i);
    jobs.push_back({i,
                    sha256_hex(json),
                    json,
                    {{"profile.fd_step", fmt::format("{}", 1e-4 * (i + 1))},
                     {"profile.points", fmt::format("{}", 1000 + i)}}});
  }
  return jobs;
}

JobResult make_result(const JobLink& job) {
  JobResult r;
  r.id = job.id;
  r.end_time = 0.5;
  r.started = "2026-01-01T00:00:00Z", r.finished = "2026-01-01T00:00:07Z";
  r.wall_time = 7.0;
  r.host = "bench";
  r.series_fingerprint = sha256_hex(job.id);
  int k = 0;
  for (const MetricDefinition& d : metric_table())
    r.metrics.push_back({std::string(d.name), d.version, 0.1 * k++ + 1e-9 * job.index});
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::max(1, std::atoi(argv[1])) : 2000;
  const std::filesystem::path dir = argc > 2 ? argv[2] : std::filesystem::temp_directory_path();
  const std::string path = (dir / "cyclo-bench-db-store.db").string();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);

  const std::vector<JobLink> jobs = make_jobs(n);
  std::vector<JobResult> results;
  for (const auto& j : jobs) results.push_back(make_result(j));
  Provenance provenance;
  provenance.version = "0.1.0", provenance.commit = "abc1234", provenance.host = "bench";

  std::vector<double> us;
  std::clock_t cpu = 0;  // the wall times include waiting for a shared machine's cores
  {
    ResultsDb db(path, Access::create, engine_definitions());
    const long long study = db.put_study(
        {"bench", "", "study: bench\n", "[]", "", "sha", {"profile.fd_step", "profile.points"}, "{}"},
        false);
    db.link_jobs(study, jobs, "{}");
    const std::clock_t cpu_start = std::clock();
    for (const JobResult& r : results) {
      const auto start = std::chrono::steady_clock::now();
      db.store(r, provenance, Holder{"bench", 1});
      us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
              .count());
    }
    cpu = std::clock() - cpu_start;
  }
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);

  std::sort(us.begin(), us.end());
  double sum = 0;
  for (double u : us) sum += u;
  std::printf(
      "ResultsDb::store, %d jobs x (%zu metrics, 2 parameters), WAL, synchronous=NORMAL, %s\n", n,
      metric_table().size(), dir.c_str());
  std::printf("per job [us]: mean %.1f, median %.1f, p99 %.1f, max %.1f\n", sum / n,
              us[us.size() / 2], us[us.size() * 99 / 100], us.back());
  std::printf("per job [us]: CPU %.1f\n", 1e6 * static_cast<double>(cpu) / CLOCKS_PER_SEC / n);
}
