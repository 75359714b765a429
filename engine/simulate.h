// One transient simulation of the gearbox (paper sections 2-6, MODEL.md §4-9): the public
// face of the engine for the runner and the command line.
//
// Recorded channels (one row per step; the sink gets t = 0, every `every`-th step and the
// last one). Moments are about +z, torques signed along their shaft's nominal rotation
// (MODEL.md §7). "avg": the integrator's b-weighted average of the step's stage values;
// "end": the value at the end of the step. A pair not in contact records 0.
//
// | channel              | unit   | kind | meaning                                              |
// |----------------------|--------|------|------------------------------------------------------|
// | t                    | s      |      | end time of the step (0 for the first row)           |
// | phi_in               | rad    | end  | input shaft angle                                    |
// | omega_in             | rad/s  | end  | input shaft speed                                    |
// | phi_out              | rad    | end  | output shaft angle (negative in normal operation)    |
// | omega_out            | rad/s  | end  | output shaft speed (about -omega_in/15)              |
// | torque_in            | N m    | avg  | driver torque on the input shaft, > 0 when driving   |
// | torque_out           | N m    | avg  | moment of the wheels' forces on the internal sleeves |
// |                      |        |      | (at their centres), positive along -z                |
// | housing_moment       | N m    | avg  | moment about +z of the wheels' forces on the         |
// |                      |        |      | external sleeves (at their centres)                  |
// | power_in             | W      | avg  | torque_in * omega_in                                 |
// | power_out            | W      | avg  | torque_out * (-omega_out)                            |
// | power_dissipated     | W      | avg  | damping work rate actually applied + friction        |
// | energy_elastic       | J      | end  | sum of the pairs' elastic energies                   |
// | energy_dissipated    | J      |      | running total: trapezoid of power_dissipated         |
// | energy_kinetic       | J      | end  | all bodies, translation and rotation                 |
// | penetration_ext_max  | m      | end  | largest external penetration                         |
// | penetration_int_max  | m      | end  | largest internal penetration                         |
// | force_ext_max        | N      | avg  | largest of force_ext_01..16                          |
// | force_int_max        | N      | avg  | largest of force_int_1..8                            |
// | power_damping        | W      | avg  | the damping term's work rate alone (eq. 21)          |
// | force_ext_01..16     | N      | avg  | magnitude of both wheels' resultant force on         |
// |                      |        |      | external sleeve k (01 at angle 0, counter-clockwise) |
// | force_int_1..8       | N      | avg  | same on internal sleeve j (pin j at 2 pi (j-1)/8)    |
// | fn_w1_01             | N      | avg  | normal force of wheel 1 on external sleeve 01 (sum   |
// |                      |        |      | over points with contact.points: all)                |
// | penetration_w1_01    | m      | end  | penetration delta of the deepest point               |
// | stiffness_w1_01      | N/m^p  | end  | contact stiffness K at the deepest point             |
// | vn_w1_01             | m/s    | end  | normal relative velocity, > 0 separating             |
// | elastic_w1_01        | J      | end  | K/(p+1) delta^(p+1) (eq. 20)                         |
// | dissipated_w1_01     | J      |      | dissipated energy of the current contact (eq. 22),   |
// |                      |        |      | restarting at 0 when the pair comes into contact     |
// | damping_w1_01        | J      |      | the same of the damping term alone (eq. 21)          |
//
// The seven pair channels repeat, grouped by pair, in this order: w1_01..w1_16, w2_01..w2_16
// (external sleeves), then w1_i1..w1_i8, w2_i1..w2_i8 (internal sleeves).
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
// Validates the case (throws std::invalid_argument naming the keys) and builds the model.
std::shared_ptr<const Model> build_model(const Case& c);

// The metric names, in the order a result lists them (they become SQLite metric names).
std::span<const std::string_view> metric_names();

// The recorded channel names, in row order (table above).
std::vector<std::string> channel_names(const Model& model);
// The same from the case alone (they depend only on gearbox.sleeves and
// gearbox.output.pins): no profile is built.
std::vector<std::string> channel_names(const Case& c);

// Receives the recorded time series: columns() once, then row() for t = 0 and every
// `every`-th step (and the last one). Channel names and units: the table above.
class SeriesSink {
 public:
  virtual ~SeriesSink() = default;
  virtual void columns(std::span<const std::string> names) = 0;
  virtual void row(std::span<const double> values) = 0;
};

struct RunControl {
  int every = 10;                           // decimation of rows sent to sink [steps]
  SeriesSink* sink = nullptr;               // none: only metrics
  const std::atomic<bool>* stop = nullptr;  // set by another thread to abandon the run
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
  double end_time = 0.0;                       // [s] last recorded time (= convergence time)
  std::string failure_reason;                  // empty unless diverged/stopped/timed out
  std::vector<std::optional<double>> metrics;  // one per metric_names(); nullopt = undefined
  std::string series_fingerprint;              // of every step (series_fingerprint_method())
  double wall_time = 0.0;                      // [s], provenance, not a metric
  std::optional<double> metric(std::string_view name) const;
};

SimulationResult simulate(const Model& model, const RunControl& control = {});

// How SimulationResult::series_fingerprint is computed: a name that changes whenever the
// method does (the database records it with every fingerprint), the algorithm, and what
// it covers.
struct SeriesFingerprint {
  std::string_view name, algorithm, covers;
};
SeriesFingerprint series_fingerprint_method();

}  // namespace cyclo
