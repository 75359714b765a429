// One transient simulation of the gearbox (paper sections 2-6, MODEL.md §4-9): the public
// face of the engine for the runner and the command line.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "engine/case.h"

namespace cyclo {

struct Model;  // built once from a case, read-only while it runs (engine/model.h)
std::shared_ptr<const Model> build_model(const Case& c);

// The metric names, in the order a result lists them (they become SQLite metric names).
std::span<const std::string_view> metric_names();

// Receives the recorded time series: columns() once, then row() for t = 0 and every
// `every`-th step (and the last one). Channel names and units: docs in README.
class SeriesSink {
 public:
  virtual ~SeriesSink() = default;
  virtual void columns(std::span<const std::string> names) = 0;
  virtual void row(std::span<const double> values) = 0;
};

struct RunControl {
  int every = 10;                                   // decimation of rows sent to sink [steps]
  SeriesSink* sink = nullptr;                       // none: only metrics
  const std::atomic<bool>* stop = nullptr;          // set by another thread to abandon the run
  std::optional<std::chrono::steady_clock::time_point> deadline;  // wall-clock limit
  // Called now and then with the simulated time [s]; for progress lines.
  std::function<void(double t)> progress;
};

enum class Termination {
  completed,  // reached t_end
  diverged,   // non-convergence (MODEL.md §6): a result, not an error
  stopped,    // RunControl::stop was set
  timed_out,  // RunControl::deadline passed
};

struct SimulationResult {
  Termination termination = Termination::completed;
  double end_time = 0.0;                        // [s] last recorded time (= convergence time)
  std::string failure_reason;                   // empty unless diverged/stopped/timed out
  std::vector<std::optional<double>> metrics;   // one per metric_names(); nullopt = undefined
  std::string series_sha256;                    // hex SHA-256 of every value of every step
  double wall_time = 0.0;                       // [s], provenance, not a metric
  std::optional<double> metric(std::string_view name) const;
};

SimulationResult simulate(const Model& model, const RunControl& control = {});

}  // namespace cyclo
