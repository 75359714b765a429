// The run loop: integrate from the conjugate assembly at rest to t_end, record every step,
// accumulate the metrics, stop at non-convergence (MODEL.md §6).
//
// Design note. The loop is engine::step (engine/step.h) and, after each accepted step, the
// row: stage averages from the step's stages, end values from the new state's evaluation.
// Everything the loop touches is allocated before the first step.
#include "engine/simulate.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>

#include "engine/detmath.h"
#include "engine/model.h"
#include "engine/metrics.h"
#include "engine/recording.h"
#include "engine/series_hash.h"
#include "engine/step.h"

namespace cyclo {

std::shared_ptr<const Model> build_model(const Case& c) {
  const std::vector<CaseProblem> problems = validate(c);
  if (!problems.empty()) {
    std::string message = "invalid case:";
    for (const CaseProblem& p : problems) message += " " + p.key + ": " + p.message + ";";
    throw std::invalid_argument(message);
  }
  return std::make_shared<const Model>(c);
}

std::span<const std::string_view> metric_names() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> out;
    for (const MetricDefinition& d : metric_table()) out.push_back(d.name);
    return out;
  }();
  return names;
}

std::optional<double> SimulationResult::metric(std::string_view name) const {
  const auto names = metric_names();
  for (size_t i = 0; i < names.size() && i < metrics.size(); ++i)
    if (names[i] == name) return metrics[i];
  return std::nullopt;
}

namespace {

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

// "wheel 1 sleeve 05" or "wheel 2 sleeve i3", as the channels name the pair.
std::string pair_name(const Model& m, int p) {
  const int n_ext = kWheels * m.sleeves_ext;
  char buf[48];
  if (p < n_ext)
    std::snprintf(buf, sizeof buf, "wheel %d sleeve %02d", p / m.sleeves_ext + 1,
                  p % m.sleeves_ext + 1);
  else
    std::snprintf(buf, sizeof buf, "wheel %d sleeve i%d", (p - n_ext) / m.sleeves_int + 1,
                  (p - n_ext) % m.sleeves_int + 1);
  return buf;
}

// Every value finite: an exponent of all ones (inf, NaN) plus one carries into the sign
// bit. In integers and without an early exit, so that the loop over a row vectorises.
bool all_finite(std::span<const double> values) {
  constexpr std::uint64_t kExponent = 0x7ffULL << 52, kOne = 1ULL << 52;
  std::uint64_t carry = 0;
  for (double v : values) carry |= (std::bit_cast<std::uint64_t>(v) & kExponent) + kOne;
  return (carry >> 63) == 0;
}

// The first sign of non-convergence in a step's row and state, in MODEL.md §6's order.
std::string failure(const Model& m, const Recorder& rec, std::span<const std::string> names,
                    const Eigen::VectorXd& y, const Evaluation& end) {
  const std::span<const double> row = rec.row();
  if (!all_finite(row))
    for (size_t i = 0; i < row.size(); ++i)
      if (!std::isfinite(row[i])) return "non-finite " + names[i];
  if (!all_finite({y.data(), static_cast<size_t>(y.size())})) return "non-finite state";
  const double pen_fail = m.options.failure.penetration;
  for (int p = 0; p < m.pairs(); ++p)
    if (end.penetration[p] > pen_fail)
      return format("penetration %.3g m > %.3g m at ", end.penetration[p], pen_fail) +
             pair_name(m, p);
  const double half_lobe = dm::pi / m.lobes;
  for (int w = 0; w < kWheels; ++w) {
    const double lag = wheel_lag(m, w, y);
    if (std::abs(lag) > half_lobe)
      return format("wheel %.0f is %.3g rad from its conjugate angle (half a lobe is %.3g rad)",
                    w + 1.0, lag, half_lobe);
  }
  const double force_fail = m.options.failure.force;
  for (int p = 0; p < m.pairs(); ++p) {
    const double f = row[rec.pair_column(p, kFn)];
    if (f > force_fail)
      return format("contact force %.3g N > %.3g N at ", f, force_fail) + pair_name(m, p);
  }
  return {};
}

}  // namespace

SeriesFingerprint series_fingerprint_method() {
  return {"xxh3-state-forces-1", "XXH3-128",
          "t, the state y and every pair's stage-averaged normal force of the initial state "
          "and of every accepted step (float64 little-endian); every channel is a function "
          "of these"};
}

SimulationResult simulate(const Model& m, const RunControl& control) {
  const auto wall_start = std::chrono::steady_clock::now();
  // Everything the steps use, allocated once.
  State s(m);
  Recorder rec(m);
  MetricsAccumulator metrics(m, rec);
  SeriesHash fingerprint;
  const std::vector<std::string> names = channel_names(m);
  const int every = std::max(1, control.every);
  if (control.sink) control.sink->columns(names);
  std::vector<double> forces(m.pairs());
  auto emit = [&] {
    const std::span<const double> row = rec.row();
    for (int p = 0; p < m.pairs(); ++p) forces[p] = row[rec.pair_column(p, kFn)];
    fingerprint.update(&s.t, sizeof s.t);
    fingerprint.update(s.y.data(), s.y.size() * sizeof(double));
    fingerprint.update(forces.data(), forces.size() * sizeof(double));
  };

  SimulationResult result;
  if (!m.assembly_problem.empty()) {  // the errors leave no place without penetration
    result.termination = Termination::diverged;
    result.failure_reason = m.assembly_problem + " at t = 0 s";
    result.metrics = metrics.finish(false, 0.0, 0, 0);
    result.series_fingerprint = fingerprint.hex();
    return result;
  }
  rec.start(s.y, s.current());
  emit();
  if (control.sink) control.sink->row(rec.row());
  std::string reason = failure(m, rec, names, s.y, s.current());
  if (!reason.empty()) {
    result.termination = Termination::diverged;
    reason += " at t = 0 s";
  }
  metrics.add(rec.row(), 0.0, s.current(), constraint_violation(m, s.t, s.y, s.ws));

  long attempts = 0, last_sent = 0;
  while (reason.empty()) {
    if ((++attempts & 255) == 0) {
      if (control.stop && control.stop->load(std::memory_order_relaxed)) {
        result.termination = Termination::stopped;
        reason = format("stopped at t = %.6g s", s.t);
        break;
      }
      if (control.deadline && std::chrono::steady_clock::now() > *control.deadline) {
        result.termination = Termination::timed_out;
        reason = format("deadline passed at t = %.6g s", s.t);
        break;
      }
    }
    const StepOutcome outcome = step(m, s);
    if (outcome == StepOutcome::finished) break;
    if (outcome == StepOutcome::rejected) continue;
    if (outcome == StepOutcome::too_small) {
      result.termination = Termination::diverged;
      reason = format("step size at dt_min = %.3g s with error norm %.3g > 1 at t = %.6g s",
                      m.options.solver.dt_min, s.error, s.t);
      break;
    }
    rec.step(s.t, s.h, s.y, s.stages(), s.weights(), s.current());
    emit();
    reason = failure(m, rec, names, s.y, s.current());
    if (!reason.empty()) {
      result.termination = Termination::diverged;
      reason += format(" at t = %.6g s", s.t);
      break;
    }
    metrics.add(rec.row(), s.h, s.current(), constraint_violation(m, s.t, s.y, s.ws));
    if (control.sink && s.steps % every == 0) {
      control.sink->row(rec.row());
      last_sent = s.steps;
    }
    if (control.progress && s.steps % 4096 == 0) control.progress(s.t);
  }
  if (control.sink && last_sent != s.steps) control.sink->row(rec.row());
  if (control.progress) control.progress(s.t);

  result.end_time = s.t;
  result.failure_reason = reason;
  result.metrics =
      metrics.finish(result.termination == Termination::completed, s.t, s.steps, s.rejected);
  result.series_fingerprint = fingerprint.hex();
  result.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace cyclo
