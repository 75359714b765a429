// cyclo simulate CASE [--set K=V]... [-o DIR] [--quiet]: one simulation, its time series
// and metrics.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>

#include "db/json.h"
#include "engine/simulate.h"
#include "engine/static.h"
#include "runner/case_file.h"
#include "runner/commands.h"
#include "runner/errors.h"
#include "runner/output_file.h"

namespace cyclo {

namespace {

struct SimulateArgs {
  std::string case_path;
  std::vector<std::string> sets;
  std::string out_dir = "out";
  bool quiet = false;
};

// Streams rows to DIR/timeseries.csv as they come (a long run's series need not fit in
// memory), numbers in shortest round-trip form, into the temporary file of an OutputFile;
// a failed write (a full disk) stops the run.
class CsvSeries : public SeriesSink {
 public:
  CsvSeries(OutputFile& out, std::atomic<bool>& stop) : out_(out), stop_(stop) {}
  void columns(std::span<const std::string> names) override {
    out_.write(fmt::format("{}\n", fmt::join(names, ",")));
  }
  void row(std::span<const double> values) override {
    buf_.clear();
    for (size_t i = 0; i < values.size(); ++i) {
      if (i) buf_.push_back(',');
      fmt::format_to(std::back_inserter(buf_), "{}", values[i]);
    }
    buf_.push_back('\n');
    out_.write(std::string_view(buf_.data(), buf_.size()));
    if (out_.failed()) stop_ = true;
  }

 private:
  OutputFile& out_;
  std::atomic<bool>& stop_;
  fmt::memory_buffer buf_;
};

std::string json_number(std::optional<double> v) { return v ? fmt::format("{}", *v) : "null"; }

const char* termination_name(Termination t) {
  switch (t) {
    case Termination::completed: return "completed";
    case Termination::diverged: return "diverged";
    case Termination::stopped: return "stopped";
    case Termination::timed_out: return "timed_out";
  }
  return "";
}

int run_simulate(const SimulateArgs& a) {
  const Case c = load_case(a.case_path, a.sets);
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create the directory: {}", a.out_dir, ec.message()));
  // Both files are written beside their old versions and put in place together at the end:
  // a failed run leaves the previous pair whole.
  OutputFile csv_file(a.out_dir + "/timeseries.csv"), json_file(a.out_dir + "/metrics.json");
  std::atomic<bool> write_failed = false;
  CsvSeries csv(csv_file, write_failed);

  RunControl control;
  control.every = c.output.every;
  control.sink = &csv;
  control.stop = &write_failed;
  const auto start = std::chrono::steady_clock::now();
  const bool show = !a.quiet && isatty(STDERR_FILENO);
  bool drawn = false;
  if (show)
    control.progress = [&](double t) {
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (wall < 1.0 || t <= 0) return;
      const double rate = t / wall;  // simulated seconds per wall second
      fmt::print(stderr, "\rsimulate: t = {:.4f} of {} s ({:.0f}%), {:.3f} s/s, ETA {:.1f} s\033[K",
                 t, c.solver.t_end, 100 * t / c.solver.t_end, rate, (c.solver.t_end - t) / rate);
      std::fflush(stderr);
      drawn = true;
    };
  const SimulationResult r = run_analysis(*build_model(c), control);  // dynamic or static
  if (drawn) fmt::print(stderr, "\n");
  if (write_failed) csv_file.close();  // throws, naming the file and why

  const auto names = metric_names();
  std::string json = "{\n  \"metrics\": {\n";
  for (size_t i = 0; i < names.size(); ++i)
    json += fmt::format("    \"{}\": {}{}\n", names[i], json_number(r.metrics[i]),
                        i + 1 < names.size() ? "," : "");
  json += fmt::format(
      "  }},\n  \"termination\": \"{}\",\n  \"failure_reason\": {},\n  \"end_time\": {},\n"
      "  \"wall_time\": {},\n  \"series_fingerprint\": \"{}\",\n  \"job\": \"{}\",\n  \"case\": {}\n}}\n",
      termination_name(r.termination),
      r.failure_reason.empty() ? "null" : json_quote(r.failure_reason), r.end_time, r.wall_time,
      r.series_fingerprint, job_hash(c), case_json(c, false));
  json_file.write(json);
  csv_file.close();
  json_file.close();
  csv_file.commit();
  json_file.commit();

  std::string table;
  for (size_t i = 0; i < names.size(); ++i)
    table += fmt::format("  {:<26} {}\n", names[i], r.metrics[i] ? fmt::format("{:.6g}", *r.metrics[i]) : "null");
  fmt::print("{}: {} at t = {} s{}{} ({:.2f} s wall)\n{}", a.case_path, termination_name(r.termination),
             r.end_time, r.failure_reason.empty() ? "" : ": ", r.failure_reason, r.wall_time, table);
  fmt::print("wrote {}/timeseries.csv and {}/metrics.json\n", a.out_dir, a.out_dir);
  return kExitOk;
}

}  // namespace

void setup_simulate(CLI::App& sub, Action& action) {
  auto a = std::make_shared<SimulateArgs>();
  sub.add_option("case", a->case_path, "Case file (YAML), e.g. studies/cases/paper.yaml")->required();
  sub.add_option("--set", a->sets, "Override a case value: KEY=VALUE (dotted key, YAML value)")
      ->type_name("KEY=VALUE");
  sub.add_option("-o,--output", a->out_dir, "Directory for timeseries.csv and metrics.json (default out)");
  sub.add_flag("-q,--quiet", a->quiet, "No progress line on stderr");
  sub.footer(
      "Exit 0 when the run ended, converged or diverged (divergence is a result, reported\n"
      "with its time and reason); 2 on bad input. Rows every output.every steps.");
  sub.callback([&action, a] { action = [a] { return run_simulate(*a); }; });
}

}  // namespace cyclo
