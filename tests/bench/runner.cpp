// Benchmark of the study runner (figures go into the README):
//   - expand: walking the unique jobs of a 10^6-job study (what `cyclo expand` does);
//   - throughput of a 4-job study at -j 1 and -j 2: the median over interleaved rounds, since
//     a shared VM's speed drifts by more than the effect measured;
//   - the machine's own ceiling in the same rounds: a pure arithmetic loop, twice on one
//     thread vs once on each of two threads. A VM's two vCPUs rarely give 2x (shared
//     physical core, clock drop with both busy), and -j 2 cannot beat what they give;
//   - runner and database overhead: wall time of the study beyond its jobs' own time.
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <spdlog/spdlog.h>

#include "db/sqlite.h"
#include "runner/job.h"
#include "runner/runner.h"
#include "runner/study.h"

using namespace cyclo;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

long peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string write_study(const fs::path& dir, const std::string& name, const std::string& sweep) {
  const fs::path p = dir / (name + ".yaml");
  std::ofstream(p) << "study: " << name << "\ncase: " << CYCLO_SOURCE_DIR
                   << "/studies/cases/paper.yaml\nsweep:\n" << sweep;
  return p.string();
}

// Four independent chains of multiplications: arithmetic only, no memory traffic, no sharing.
volatile double g_sink;
void spin() {
  volatile double seed = 1.0000001;
  const double y = seed;
  double a = 1, b = 1, c = 1, d = 1;
  for (long i = 0; i < 300'000'000; ++i) {
    a *= y;
    b *= y;
    c *= y;
    d *= y;
  }
  g_sink = a + b + c + d;
}

struct StudyTimes {
  double wall, jobs;  // [s] the study, and the sum of its jobs' own wall times
};

StudyTimes run_four(const std::string& study, const fs::path& db_path, int threads) {
  fs::remove(db_path);
  const Study s = load_study(study, std::vector<std::string>{});
  ResultsDb db(db_path.string(), Access::create, engine_definitions());
  RunOptions o;
  o.threads = threads;
  std::atomic<bool> stop{false};
  const auto t0 = Clock::now();
  run_study(s, db, o, stop);
  const double wall = seconds_since(t0);
  auto q = db.connection().prepare("SELECT SUM(wall_time) FROM jobs");
  q.step();
  return {wall, q.real(0)};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int main() {
  spdlog::set_level(spdlog::level::warn);  // no progress lines between the table rows
  const fs::path dir = fs::temp_directory_path() / "cyclo-bench-runner";
  fs::remove_all(dir);
  fs::create_directories(dir);

  {
    const Study s = load_study(write_study(dir, "million",
                                           "  - grid: {contact.damping: {linspace: [100, 500, 1000]},\n"
                                           "           profile.fd_step: {logspace: [1.0e-4, 1.0, 1000]}}\n"));
    const auto t0 = Clock::now();
    JobSequence seq(s);
    Job j;
    long long n = 0;
    while (seq.next(j)) ++n;
    std::printf("expand: %lld jobs walked (validated, repeats removed) in %.2f s, peak memory %ld MB\n", n,
                seconds_since(t0), peak_rss_mb());
  }
  {
    // One generator of 10^6 values: the values are held (one key's value and where it was
    // written each), the jobs are not.
    const auto t0 = Clock::now();
    const Study s = load_study(
        write_study(dir, "axis", "  - grid: {contact.damping: {linspace: [100, 500, 1000000]}}\n"));
    JobSequence seq(s);
    Job j;
    long long n = 0;
    while (seq.next(j)) ++n;
    std::printf("expand: one axis of %lld values in %.2f s, peak memory %ld MB\n", n, seconds_since(t0),
                peak_rss_mb());
  }

  const std::string four = write_study(dir, "four", "  - grid: {contact.damping: [200, 250, 300, 350]}\n");
  constexpr int kRounds = 7;
  std::vector<double> ratio, ceiling, overhead;
  std::printf("round  -j 1 [s]  -j 2 [s]  -j2/-j1  machine ceiling  overhead\n");
  for (int r = 0; r < kRounds; ++r) {
    const StudyTimes a = run_four(four, dir / "four.db", 1);
    const StudyTimes b = run_four(four, dir / "four.db", 2);
    auto t0 = Clock::now();
    spin();
    spin();
    const double serial = seconds_since(t0);
    t0 = Clock::now();
    std::thread other(spin);
    spin();
    other.join();
    const double parallel = seconds_since(t0);

    ratio.push_back(a.wall / b.wall);
    ceiling.push_back(serial / parallel);
    overhead.push_back(100 * (a.wall - a.jobs) / a.jobs);
    std::printf("%5d  %8.3f  %8.3f  %6.2fx  %14.2fx  %7.2f%%\n", r + 1, a.wall, b.wall, ratio.back(),
                ceiling.back(), overhead.back());
  }
  const auto [lo, hi] = std::minmax_element(ratio.begin(), ratio.end());
  std::printf("throughput -j 2 / -j 1: median %.2fx over %d rounds (%.2f-%.2fx)\n", median(ratio), kRounds,
              *lo, *hi);
  std::printf("machine ceiling, two independent arithmetic loops: median %.2fx\n", median(ceiling));
  std::printf("runner + database overhead at -j 1: median %.2f%% of the jobs' own time\n", median(overhead));
  fs::remove_all(dir);
}
