// Benchmark of the study runner (figures go into the README):
//   - expand: walking the unique jobs of a 10^6-job study (what `cyclo expand` does);
//   - throughput of a 4-job study at -j 1 and -j 2;
//   - runner and database overhead: wall time of the study beyond its jobs' own time.
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "db/sqlite.h"
#include "runner/runner.h"
#include "runner/study.h"

using namespace cyclo;
namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string write_study(const fs::path& dir, const std::string& name, const std::string& sweep) {
  const fs::path p = dir / (name + ".yaml");
  std::ofstream(p) << "study: " << name << "\ncase: " << CYCLO_SOURCE_DIR
                   << "/studies/cases/paper.yaml\nsweep:\n" << sweep;
  return p.string();
}

}  // namespace

int main() {
  const fs::path dir = fs::temp_directory_path() / "cyclo-bench-runner";
  fs::remove_all(dir);
  fs::create_directories(dir);

  {
    const Study s = load_study(write_study(dir, "million",
                                           "  - grid: {contact.damping: {linspace: [100, 500, 1000]},\n"
                                           "           profile.fd_step: {logspace: [1.0e-4, 1.0, 1000]}}\n"));
    const auto t0 = std::chrono::steady_clock::now();
    JobSequence seq(s);
    Job j;
    long long n = 0;
    while (seq.next(j)) ++n;
    std::printf("expand: %lld jobs walked (validated, repeats removed) in %.2f s\n", n, seconds_since(t0));
  }

  const std::string four = write_study(dir, "four", "  - grid: {contact.damping: [200, 250, 300, 350]}\n");
  double wall[3] = {0, 0, 0};
  for (int threads : {1, 2}) {
    const std::string db_path = (dir / ("four-" + std::to_string(threads) + ".db")).string();
    const Study s = load_study(four, std::vector<std::string>{});
    ResultsDb db(db_path, true);
    RunOptions o;
    o.threads = threads;
    const auto t0 = std::chrono::steady_clock::now();
    run_study(s, db, o);
    wall[threads] = seconds_since(t0);
    // The jobs' own time, as the runner measured each one.
    auto q = db.connection().prepare("SELECT SUM(wall_time) FROM jobs");
    q.step();
    const double jobs = q.real(0);
    std::printf("4 jobs of the paper case (0.5 s) at -j %d: %.2f s wall, %.2f s in the jobs", threads, wall[threads], jobs);
    if (threads == 1) std::printf(", runner + database overhead %.2f%%", 100 * (wall[1] - jobs) / jobs);
    std::printf("\n");
  }
  std::printf("throughput -j 2 / -j 1: %.2fx (2 cores: at most 2)\n", wall[1] / wall[2]);
  fs::remove_all(dir);
}
