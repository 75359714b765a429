// Wall time of the paper case (RK2, dt = 1e-5 s, 0.5 s): window search at N = 1000, 4000
// and 16000 (median of 3: the cost should hardly depend on N), the exact search (median of
// 3; N does not enter it), brute force at N = 4000 (one run), and the share of the series
// hash. Prints a Markdown table for the README. Then the cost of the exact search against
// the window search as the median of 7 interleaved rounds (a run of each, the ratio of their
// CPU times): the shared machine's speed drifts between the table's rows.
//
//   bench_simulate [--quick]     (--quick: 0.05 s runs, for a smoke test)
//   bench_simulate --runs R [--points N]
//       only the paper case (window search, profile of N points, default 4000): one line,
//       the model's build [s] and the CPU time of each of R runs [s]; tests/bench/compare.sh
//       interleaves it with the same program built from another commit.
#include "engine/simulate.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "engine/series_hash.h"
#include "engine/step.h"

namespace {

double thread_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Timing {
  double build = 0.0;  // [s] build_model, wall
  double wall = 0.0;   // [s] simulate, wall (median)
  double cpu = 0.0;    // [s] simulate, this thread's CPU time (median)
  double steps = 0.0;
  bool completed = false;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Timing measure(int points, cyclo::ContactSearch search, double t_end, int repeats) {
  cyclo::Case c;
  c.profile.points = points;
  c.contact.search = search;
  c.solver.t_end = t_end;
  c.metrics.window = {0.5 * t_end, t_end};
  Timing t;
  const auto b0 = std::chrono::steady_clock::now();
  const auto model = cyclo::build_model(c);
  t.build = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const double c0 = thread_cpu_seconds();
    const cyclo::SimulationResult r = cyclo::simulate(*model);
    cpu.push_back(thread_cpu_seconds() - c0);
    wall.push_back(r.wall_time);
    t.steps = r.metric("steps").value_or(0.0);
    t.completed = r.termination == cyclo::Termination::completed;
  }
  t.wall = median(wall);
  t.cpu = median(cpu);
  return t;
}

// SHA-256 over as many rows of as many doubles as a run hashes, alone.
// The series fingerprint's own cost: XXH3-128 of what simulate() feeds it per row (t, the
// state, each pair's normal force), on a row of the paper case's width.
double hash_seconds(double steps, size_t width) {
  std::vector<double> row(width, 1.25);
  cyclo::SeriesHash hash;
  const double c0 = thread_cpu_seconds();
  for (long i = 0; i <= static_cast<long>(steps); ++i) {
    row[0] = static_cast<double>(i);
    hash.update(row.data(), row.size() * sizeof(double));
  }
  const std::string digest = hash.hex();
  const double s = thread_cpu_seconds() - c0;
  return digest.empty() ? 0.0 : s;
}

}  // namespace

// --runs R [--points N]: "build <s> cpu <s> <s> ...".
int paper_runs(int runs, int points) {
  cyclo::Case c;
  c.profile.points = points;
  const auto b0 = std::chrono::steady_clock::now();
  const auto model = cyclo::build_model(c);
  std::printf("build %.4f cpu", std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count());
  for (int i = 0; i < runs; ++i) {
    const double c0 = thread_cpu_seconds();
    const cyclo::SimulationResult r = cyclo::simulate(*model);
    std::printf(" %.4f%s", thread_cpu_seconds() - c0,
                r.termination == cyclo::Termination::completed ? "" : "(did not complete)");
  }
  std::printf("\n");
  return 0;
}

int main(int argc, char** argv) {
  if (argc > 2 && std::strcmp(argv[1], "--runs") == 0)
    return paper_runs(std::atoi(argv[2]),
                      argc > 4 && std::strcmp(argv[3], "--points") == 0 ? std::atoi(argv[4]) : 4000);
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const double t_end = quick ? 0.05 : 0.5;
  const int repeats = quick ? 1 : 3;
  struct Row {
    int points;
    cyclo::ContactSearch search;
    int repeats;
  };
  const std::vector<Row> rows = {{1000, cyclo::ContactSearch::window, repeats},
                                 {4000, cyclo::ContactSearch::window, repeats},
                                 {16000, cyclo::ContactSearch::window, repeats},
                                 {4000, cyclo::ContactSearch::exact, repeats},
                                 {4000, cyclo::ContactSearch::brute, 1}};
  std::printf("Paper case, RK2, dt = 1e-5 s, t_end = %g s (%s)\n\n", t_end,
              repeats > 1 ? "median of 3" : "one run");
  std::printf(
      "| N     | search | build [s] | simulate wall [s] | simulate CPU [s] | per step [us] |\n");
  std::printf(
      "|-------|--------|-----------|-------------------|------------------|---------------|\n");
  double steps = 0.0, cpu_4000 = 0.0, cpu_exact = 0.0;
  for (const Row& row : rows) {
    const Timing t = measure(row.points, row.search, t_end, row.repeats);
    std::printf("| %5d | %-6s | %9.3f | %17.3f | %16.3f | %13.2f |%s\n", row.points,
                std::string(cyclo::enum_name(row.search)).c_str(), t.build, t.wall,
                t.cpu, 1e6 * t.cpu / t.steps, t.completed ? "" : " (did not complete)");
    std::fflush(stdout);
    if (row.points == 4000 && row.search == cyclo::ContactSearch::window) {
      steps = t.steps;
      cpu_4000 = t.cpu;
    }
    if (row.search == cyclo::ContactSearch::exact) cpu_exact = t.cpu;
  }
  const auto model = cyclo::build_model(cyclo::Case{});
  const size_t width = 1 + cyclo::State(*model).y.size() + static_cast<size_t>(model->pairs());
  const double hash = hash_seconds(steps, width);
  std::printf(
      "\nseries_fingerprint alone: %.3f s CPU for %.0f rows of %zu doubles (%.0f MB, %.0f MB/s),"
      " %.0f%% of the N = 4000 window run\n",
      hash, steps + 1, width, (steps + 1) * width * 8 / 1e6, (steps + 1) * width * 8 / 1e6 / hash,
      100.0 * hash / cpu_4000);
  std::printf("exact / window, the table's medians: %.2f\n", cpu_exact / cpu_4000);

  cyclo::Case c;
  c.solver.t_end = t_end;
  c.metrics.window = {0.5 * t_end, t_end};
  const auto window = cyclo::build_model(c);
  c.contact.search = cyclo::ContactSearch::exact;
  const auto exact = cyclo::build_model(c);
  std::vector<double> ratio;
  for (int round = 0; round < (quick ? 1 : 7); ++round) {
    const double c0 = thread_cpu_seconds();
    cyclo::simulate(*window);
    const double c1 = thread_cpu_seconds();
    cyclo::simulate(*exact);
    ratio.push_back((thread_cpu_seconds() - c1) / (c1 - c0));
  }
  std::sort(ratio.begin(), ratio.end());
  std::printf("exact / window, interleaved rounds: median %.2f (%.2f-%.2f over %zu rounds)\n",
              median(ratio), ratio.front(), ratio.back(), ratio.size());
  return 0;
}
