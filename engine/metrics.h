// The metrics of a run (MODEL.md §6-7): numbers over the steady-state window, accumulated
// from every accepted step (never from decimated rows; dopri5 weights by step length).
//
// Design note. One table, metric_table(), is the only list of metrics: each entry has its
// name (a SQLite column of the results database), axis label, unit, meaning (the README's
// metric table, checked by a test), definition version and the function that computes it
// from what the accumulator gathered. metric_names(), the order of
// SimulationResult::metrics, the database's metric definitions and the plot labels all
// come from it, so a metric cannot be named in one place and computed in another. A
// definition that changes gets a new version: the database then marks values stored under
// the old one as stale instead of mixing the two.
#pragma once

#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace cyclo {

struct Model;
struct Evaluation;
class Recorder;

// Weighted mean and variance (West's update), extremes and mean square of a channel.
struct Statistic {
  double weight = 0.0, mean = 0.0, m2 = 0.0, square = 0.0;
  double min = 0.0, max = 0.0;
  void add(double w, double x);
  double std() const;  // population standard deviation (weights = step lengths)
  double rms() const;
};

// What the accumulator gathers over the window (and over the whole run), read by the
// metric functions of the table.
struct MetricInputs {
  bool converged = false;
  double end_time = 0.0;          // [s]
  long steps = 0, rejected_steps = 0;
  int rows = 0;                   // accepted steps in the window
  Statistic torque_out, torque_in, power_in, power_out, housing;
  // Shaft angles at the window's first step's start (t0) and at its last step's end (t1).
  double phi_in0 = 0.0, phi_out0 = 0.0, phi_in1 = 0.0, phi_out1 = 0.0;  // [rad]
  double peak_elastic = 0.0, peak_dissipated = 0.0, peak_damping = 0.0, peak_force_ext = 0.0, peak_force_int = 0.0,
         peak_penetration_ext = 0.0, peak_penetration_int = 0.0;
  double stiffness_min = 0.0, stiffness_max = 0.0;
  long contacts = 0, bounded = 0;  // contact evaluations in the window, with R or R* bounded
  // Trapezoid integrals of the recorded powers over the window [J].
  double work_in = 0.0, work_out = 0.0, dissipated = 0.0;
  double first_kinetic = 0.0, first_elastic = 0.0, last_kinetic = 0.0, last_elastic = 0.0;
  double constraint_violation = 0.0;  // over the whole run
};

struct MetricDefinition {
  std::string_view name;     // e.g. torque_out_p2p
  std::string_view label;    // axis label, e.g. "Output torque, peak to peak"
  std::string_view unit;     // e.g. "N m"; "" for a pure number
  std::string_view meaning;  // one line, as the README's metric table says it
  int version;               // of the definition; a changed definition gets the next one
  std::optional<double> (*value)(const MetricInputs&);  // nullopt = undefined (NULL)
};

// Every metric, in the order of SimulationResult::metrics.
std::span<const MetricDefinition> metric_table();
// Definitions no longer computed, kept so that a database can say what its older values
// meant (name, label, unit, meaning, version; value is null).
std::span<const MetricDefinition> retired_metric_definitions();

// Accumulates the metrics row by row (the row layout of engine/recording.h).
class MetricsAccumulator {
 public:
  MetricsAccumulator(const Model& m, const Recorder& r);
  // A row of a step of length h (0 for the row at t = 0) and the evaluation at its state.
  void add(std::span<const double> row, double h, const Evaluation& at_end,
           double constraint_violation);
  // The values of metric_table(), in its order.
  std::vector<std::optional<double>> finish(bool converged, double end_time, long steps,
                                            long rejected_steps);

 private:
  const Model& m_;
  const Recorder& r_;
  double window_begin_, window_end_;
  MetricInputs in_;
  double last_phi_in_ = 0.0, last_phi_out_ = 0.0;  // of the last row added
  double last_t_ = 0.0, last_power_in_ = 0.0, last_power_out_ = 0.0, last_power_dissipated_ = 0.0;
};

}  // namespace cyclo
