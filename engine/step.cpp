#include "engine/step.h"

#include <cmath>

namespace cyclo {

namespace {

// The gearbox as the integrator sees it: each stage's evaluation kept in its own slot.
class GearboxSystem : public OdeSystem {
 public:
  GearboxSystem(const Model& m, const ContactHistory& history, Workspace& ws, Evaluation* stages)
      : m_(m), history_(history), ws_(ws), stages_(stages) {}
  void derivative(int stage, double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) override {
    evaluate(m_, history_, t, y, ws_, stages_[stage], dydt);
  }

 private:
  const Model& m_;
  const ContactHistory& history_;
  Workspace& ws_;
  Evaluation* stages_;
};

}  // namespace

State::State(const Model& m)
    : y(m.initial_state),
      h_trial(m.options.solver.dt),
      history(m),
      ws(m),
      stages_(m.tableau->stages, Evaluation(m)),
      at_end_(m),
      end_(&stages_[0]),
      rk_(static_cast<int>(m.initial_state.size())),
      y_new_(m.initial_state.size()) {
  const SolverOptions& so = m.options.solver;
  fixed_steps_ = std::max(1L, static_cast<long>(std::ceil(so.t_end / so.dt - 1e-9)));
  for (Evaluation& e : stages_) stage_list_.push_back(&e);
  weights_ = std::span(m.tableau->b).first(m.tableau->stages);
  evaluate(m, history, t, y, ws, stages_[0], rk_.k[0]);
  update_history(m, stages_[0], history);
}

StepOutcome step(const Model& m, State& s) {
  const Tableau& tab = *m.tableau;
  const SolverOptions& so = m.options.solver;
  const int n = tab.stages;
  // The evaluation at the current state becomes this step's stage 0.
  if (s.moved_) {
    if (tab.fsal) {
      std::swap(s.stages_[0], s.stages_[n - 1]);
      s.rk_.k[0].swap(s.rk_.k[n - 1]);
    } else {
      std::swap(s.stages_[0], s.at_end_);
    }
    s.moved_ = false;
  }
  const bool single = so.state_precision == Precision::single;
  double t_next, h;
  if (single) {  // a float time variable; the tableau's step stays dt (MODEL.md §10)
    if (s.t >= so.t_end) return StepOutcome::finished;
    t_next = static_cast<float>(s.t + so.dt);
    h = so.dt;
  } else if (!tab.embedded) {
    if (s.steps >= s.fixed_steps_) return StepOutcome::finished;
    t_next = s.steps + 1 == s.fixed_steps_ ? so.t_end : static_cast<double>(s.steps + 1) * so.dt;
    h = t_next - s.t;
  } else {
    if (s.t >= so.t_end) return StepOutcome::finished;
    t_next = s.h_trial >= so.t_end - s.t ? so.t_end : s.t + s.h_trial;
    h = t_next - s.t;
  }
  GearboxSystem system(m, s.history, s.ws, s.stages_.data());
  const StepControl control{so.rtol, so.atol, so.dt_min, so.dt_max};
  const StepAttempt a = attempt_step(tab, system, s.t, h, s.y, s.y_new_, s.rk_, control);
  s.error = a.error;
  if (!a.accepted) {
    ++s.rejected;
    if (h <= so.dt_min) return StepOutcome::too_small;
    s.h_trial = a.h_next;
    return StepOutcome::rejected;
  }
  s.h_trial = a.h_next;
  // Drift control first, then the rounding: the state is then a float one on (as near as
  // float allows) the constraints at the float time.
  const bool projected = so.drift_control == DriftControl::projection;
  if (projected) project(m, t_next, s.y_new_, s.ws);
  if (single)
    for (Eigen::Index i = 0; i < s.y_new_.size(); ++i) s.y_new_[i] = static_cast<float>(s.y_new_[i]);
  // The evaluation at the new state: the last stage of an FSAL tableau (again when the
  // state was moved; its weight b is 0), else a new one.
  s.end_ = &s.stages_[n - 1];
  if (tab.fsal && projected)
    evaluate(m, s.history, t_next, s.y_new_, s.ws, s.stages_[n - 1], s.rk_.k[n - 1]);
  if (!tab.fsal) {
    evaluate(m, s.history, t_next, s.y_new_, s.ws, s.at_end_, s.rk_.k[0]);
    s.end_ = &s.at_end_;
  }
  s.y.swap(s.y_new_);
  s.t = t_next;
  s.h = h;
  ++s.steps;
  s.moved_ = true;
  update_history(m, *s.end_, s.history);
  return StepOutcome::accepted;
}

}  // namespace cyclo
