// golden_engine JOBS GOLDEN: runs the jobs that golden_jobs wrote with the engine
// alone and compares every row of the golden file (status, series hash, each metric) with
// its own. The rows hold floats in shortest round-trip form, so the same text means the same
// bits: exit 0 when every row is the same, 1 naming the first job and quantity that differ.
// The engine alone needs neither YAML nor SQLite, so this program cross-builds (the aarch64
// preset) and runs under qemu-aarch64; the rows come from the engine's own run_analysis() and
// metric_names(), so the check follows any change of either.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <string_view>
#include <sstream>
#include <thread>
#include <vector>

#include "engine/metrics.h"
#include "engine/simulate.h"
#include "engine/static.h"
#include "tests/golden/case_text.h"

namespace {

using namespace cyclo;

struct Job {
  std::string id;
  long long index = 0;
  Case value;
};

// (job id, quantity) -> value, the golden file's columns.
using Rows = std::map<std::pair<std::string, std::string>, std::string>;

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<Job> read_jobs(const std::string& path) {
  std::vector<Job> jobs;
  std::map<std::string, std::string, std::less<>> values;
  auto finish = [&] {
    if (!jobs.empty()) jobs.back().value = golden::case_from_text(values);
    values.clear();
  };
  std::istringstream in(read_text(path));
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    const size_t space = line.find(' ');
    if (space == std::string::npos)
      throw std::runtime_error(path + ": expected KEY VALUE, got " + line);
    if (line.starts_with("job ")) {
      finish();
      const size_t second = line.find(' ', 4);
      jobs.push_back({line.substr(4, second - 4), std::stoll(line.substr(second + 1)), {}});
    } else {
      values[line.substr(0, space)] = line.substr(space + 1);
    }
  }
  finish();
  return jobs;
}

// The golden file's rows, in file order.
std::vector<std::pair<std::pair<std::string, std::string>, std::string>> read_golden(
    const std::string& path) {
  std::vector<std::pair<std::pair<std::string, std::string>, std::string>> rows;
  std::istringstream in(read_text(path));
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#' || line == "job,index,quantity,value") continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    if (f.size() != 4)
      throw std::runtime_error(path + ": expected job,index,quantity,value, got " + line);
    if (f[0] == "ensemble") continue;  // statistics of the members (repro --statistical)
    // series_sha256: the name of series_fingerprint before its method was named.
    rows.push_back({{f[0], f[2] == "series_sha256" ? "series_fingerprint" : f[2]}, f[3]});
  }
  return rows;
}

// The rows of one job as `cyclo repro --golden` writes them (runner/job.cpp's statuses).
void run(const Job& job, Rows& out) {
  auto row = [&](const std::string& quantity, std::string value) {
    out[{job.id, quantity}] = std::move(value);
  };
  try {
    const SimulationResult r = run_analysis(*build_model(job.value));  // dynamic or static
    row("status", r.termination == Termination::completed  ? "done"
                  : r.termination == Termination::diverged ? "diverged"
                                                           : "failed");
    row("series_fingerprint", r.series_fingerprint);
    const auto table = metric_table();
    for (size_t i = 0; i < table.size(); ++i) {
      // A later definition than the first is named with its version, as repro writes it.
      const std::string name = table[i].version > 1
                                   ? fmt::format("{}@{}", table[i].name, table[i].version)
                                   : std::string(table[i].name);
      row(name, r.metrics[i] ? fmt::format("{}", *r.metrics[i]) : "NULL");
    }
  } catch (const std::exception& e) {
    row("status", "failed");
    fmt::print(stderr, "job {}: {}\n", job.index, e.what());
  }
}

const char* platform() {
#if defined(__aarch64__)
  return "aarch64";
#elif defined(__x86_64__)
  return "x86-64";
#else
  return "this architecture";
#endif
}

}  // namespace

int main(int argc, char** argv) {
  // --first-members: only the jobs of solver.perturbation 0, one per design point (under
  // qemu each job costs about 30 times its native time; the members take the same code).
  const bool first_members = argc == 4 && std::string_view(argv[3]) == "--first-members";
  if (argc != 3 && !first_members) {
    fmt::print(stderr, "usage: golden_engine JOBS GOLDEN [--first-members]\n");
    return 2;
  }
  std::vector<Job> jobs;
  std::vector<std::pair<std::pair<std::string, std::string>, std::string>> golden;
  try {
    jobs = read_jobs(argv[1]);
    golden = read_golden(argv[2]);
  } catch (const std::exception& e) {
    fmt::print(stderr, "golden_engine: {}\n", e.what());
    return 2;
  }
  if (first_members) {
    std::set<std::string> left_out;
    std::erase_if(jobs, [&](const Job& j) {
      return j.value.solver.perturbation != 0 && left_out.insert(j.id).second;
    });
    std::erase_if(golden, [&](const auto& row) { return left_out.count(row.first.first) > 0; });
    fmt::print("golden_engine: {} jobs of perturbation 0 ({} members left out)\n", jobs.size(),
               left_out.size());
  }
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());  // jobs at a time

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Rows> rows(jobs.size());
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < jobs.size();) run(jobs[i], rows[i]);
    });
  for (auto& t : pool) t.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Rows now;
  std::map<std::string, long long> index;
  for (size_t i = 0; i < jobs.size(); ++i) {
    now.merge(rows[i]);
    index[jobs[i].id] = jobs[i].index;
  }

  // Every golden row in file order, then the rows the golden file does not have.
  std::vector<std::string> diffs;
  auto differ = [&](const std::string& job, const std::string& quantity, const std::string& want,
                    const std::string& got) {
    const auto it = index.find(job);
    diffs.push_back(fmt::format("job {} ({}) {}: golden {}, {} {}",
                                it == index.end() ? "?" : std::to_string(it->second),
                                job.substr(0, 16), quantity, want, platform(), got));
  };
  for (const auto& [key, value] : golden) {
    const auto it = now.find(key);
    if (it == now.end())
      differ(key.first, key.second, value, "has no such row");
    else if (it->second != value)
      differ(key.first, key.second, value, it->second);
    if (it != now.end()) now.erase(it);
  }
  for (const auto& [key, value] : now) differ(key.first, key.second, "has no such row", value);

  const std::string build = fmt::format("{}, {}", platform(), __VERSION__);
  if (diffs.empty()) {
    fmt::print(
        "golden_engine: OK — {} jobs bit-identical to {} ({} rows; {}; {:.1f} s on {} threads)\n",
        jobs.size(), argv[2], golden.size(), build, seconds, threads);
    return 0;
  }
  fmt::print("golden_engine: DRIFT — first difference: {}\n", diffs.front());
  for (const auto& d : diffs) fmt::print("  {}\n", d);
  fmt::print("golden_engine: {} rows of {} differ ({})\n", diffs.size(), argv[2], build);
  return 1;
}
