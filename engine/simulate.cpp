// The run loop: integrate from the conjugate assembly at rest to t_end, record every step,
// accumulate the metrics, stop at non-convergence (MODEL.md §6).
//
// Design note. One accepted step is: the tableau's stages (stage 0 is the evaluation at
// the step's start, already at hand), the evaluation at the new state (for an FSAL tableau
// the last stage is that evaluation), then the row: stage averages from the stages, end
// values from the new state's evaluation, which becomes the next step's stage 0. Contact
// history is updated only here, from accepted states. Everything the loop touches is
// allocated before the first step.
#include "engine/simulate.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/detmath.h"
#include "engine/model.h"
#include "engine/recording.h"
#include "engine/sha256.h"
#include "engine/tableau.h"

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
  static constexpr std::string_view kNames[] = {"converged",
                                                "convergence_time",
                                                "speed_ratio",
                                                "torque_out_mean",
                                                "torque_out_std",
                                                "torque_out_min",
                                                "torque_out_max",
                                                "torque_out_p2p",
                                                "torque_out_rms",
                                                "torque_in_mean",
                                                "torque_in_std",
                                                "torque_in_p2p",
                                                "efficiency",
                                                "housing_moment_mean",
                                                "energy_elastic_peak",
                                                "energy_dissipated_peak",
                                                "energy_balance_error",
                                                "force_ext_peak",
                                                "force_int_peak",
                                                "penetration_ext_peak",
                                                "penetration_int_peak",
                                                "stiffness_min",
                                                "stiffness_max",
                                                "radius_bounded_share",
                                                "constraint_violation_max",
                                                "steps",
                                                "rejected_steps"};
  return kNames;
}

std::optional<double> SimulationResult::metric(std::string_view name) const {
  const auto names = metric_names();
  for (size_t i = 0; i < names.size() && i < metrics.size(); ++i)
    if (names[i] == name) return metrics[i];
  return std::nullopt;
}

namespace {

// The gearbox as the integrator sees it: each stage's evaluation kept in its own slot.
class GearboxSystem : public OdeSystem {
 public:
  GearboxSystem(const Model& m, const ContactHistory& history, Workspace& ws,
                std::vector<Evaluation>& stages)
      : m_(m), history_(history), ws_(ws), stages_(stages) {}
  void derivative(int stage, double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) override {
    evaluate(m_, history_, t, y, ws_, stages_[stage], dydt);
  }
  void evaluate_into(Evaluation& out, double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) {
    evaluate(m_, history_, t, y, ws_, out, dydt);
  }

 private:
  const Model& m_;
  const ContactHistory& history_;
  Workspace& ws_;
  std::vector<Evaluation>& stages_;
};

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

// The first sign of non-convergence in a step's row and state, in MODEL.md §6's order.
std::string failure(const Model& m, const Recorder& rec, std::span<const std::string> names,
                    const Eigen::VectorXd& y, const Evaluation& end) {
  const std::span<const double> row = rec.row();
  for (size_t i = 0; i < row.size(); ++i)
    if (!std::isfinite(row[i])) return "non-finite " + names[i];
  if (!y.allFinite()) return "non-finite state";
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

SimulationResult simulate(const Model& m, const RunControl& control) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Tableau& tab = *m.tableau;
  const SolverOptions& so = m.options.solver;
  const int s = tab.stages;

  // Everything the steps use, allocated once.
  ContactHistory history(m);
  Workspace ws(m);
  std::vector<Evaluation> stages(s, Evaluation(m));
  Evaluation at_end(m);  // the new state's evaluation (non-FSAL tableaux)
  std::vector<const Evaluation*> stage_list(s);
  for (int i = 0; i < s; ++i) stage_list[i] = &stages[i];
  GearboxSystem system(m, history, ws, stages);
  const int n = static_cast<int>(m.initial_state.size());
  RkWorkspace rk(n);
  Eigen::VectorXd y = m.initial_state, y_new(n);
  Recorder rec(m);
  MetricsAccumulator metrics(m, rec);
  Sha256 sha;
  const std::vector<std::string> names = channel_names(m);
  const int every = std::max(1, control.every);
  if (control.sink) control.sink->columns(names);

  SimulationResult result;
  auto emit = [&] {
    const std::span<const double> row = rec.row();
    sha.update(row.data(), row.size() * sizeof(double));
  };

  double t = 0.0;
  system.derivative(0, t, y, rk.k[0]);
  update_history(m, stages[0], history);
  rec.start(y, stages[0]);
  emit();
  if (control.sink) control.sink->row(rec.row());
  std::string reason = failure(m, rec, names, y, stages[0]);
  if (!reason.empty()) {
    result.termination = Termination::diverged;
    reason += " at t = 0 s";
  }
  metrics.add(rec.row(), 0.0, stages[0], constraint_violation(m, t, y, ws));

  const StepControl step_control{so.rtol, so.atol, so.dt_min, so.dt_max};
  const long fixed_steps = std::max(1L, static_cast<long>(std::ceil(so.t_end / so.dt - 1e-9)));
  long steps = 0, rejected = 0, attempts = 0, last_sent = 0;
  double h = so.dt;  // dopri5: the next trial step
  while (reason.empty()) {
    // The step: fixed steps end at n dt (the last one at t_end), adaptive ones where h says.
    double t_next;
    if (!tab.embedded) {
      if (steps >= fixed_steps) break;
      t_next = steps + 1 == fixed_steps ? so.t_end : static_cast<double>(steps + 1) * so.dt;
    } else {
      if (t >= so.t_end) break;
      t_next = h >= so.t_end - t ? so.t_end : t + h;
    }
    const double h_step = t_next - t;
    if ((++attempts & 255) == 0) {
      if (control.stop && control.stop->load(std::memory_order_relaxed)) {
        result.termination = Termination::stopped;
        reason = format("stopped at t = %.6g s", t);
        break;
      }
      if (control.deadline && std::chrono::steady_clock::now() > *control.deadline) {
        result.termination = Termination::timed_out;
        reason = format("deadline passed at t = %.6g s", t);
        break;
      }
    }

    const StepAttempt a = attempt_step(tab, system, t, h_step, y, y_new, rk, step_control);
    if (!a.accepted) {
      ++rejected;
      if (h_step <= so.dt_min) {
        result.termination = Termination::diverged;
        reason = format("step size at dt_min = %.3g s with error norm %.3g > 1 at t = %.6g s",
                        so.dt_min, a.error, t);
        break;
      }
      h = a.h_next;
      continue;
    }
    h = a.h_next;

    // The evaluation at the new state: the last stage of an FSAL tableau, else a new one.
    Evaluation* end = &stages[s - 1];
    if (!tab.fsal) {
      system.evaluate_into(at_end, t_next, y_new, rk.k[0]);
      end = &at_end;
    }
    y.swap(y_new);
    t = t_next;
    ++steps;
    rec.step(t, h_step, y, stage_list, std::span(tab.b).first(s), *end);
    emit();
    reason = failure(m, rec, names, y, *end);
    if (!reason.empty()) {
      result.termination = Termination::diverged;
      reason += format(" at t = %.6g s", t);
      break;
    }
    metrics.add(rec.row(), h_step, *end, constraint_violation(m, t, y, ws));
    if (control.sink && steps % every == 0) {
      control.sink->row(rec.row());
      last_sent = steps;
    }
    update_history(m, *end, history);
    // The new state's evaluation is the next step's stage 0.
    if (tab.fsal) {
      std::swap(stages[0], stages[s - 1]);
      rk.k[0].swap(rk.k[s - 1]);
    } else {
      std::swap(stages[0], at_end);
    }
    if (control.progress && steps % 4096 == 0) control.progress(t);
  }
  if (control.sink && last_sent != steps) control.sink->row(rec.row());
  if (control.progress) control.progress(t);

  result.end_time = t;
  result.failure_reason = reason;
  result.metrics = metrics.finish(result.termination == Termination::completed, t, steps, rejected);
  result.series_sha256 = sha.hex();
  result.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace cyclo
