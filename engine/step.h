// One step of the gearbox's integration, as MuJoCo's mj_step(m, d): everything that changes
// during a run lives in a State, the Model stays read-only.
//
// Design note. A step is the tableau's stages (stage 0, the evaluation at the step's
// start, is already at hand), then the evaluation at the new state (for an FSAL tableau
// the last stage is that evaluation), then the contact history's update from that accepted
// state. After an accepted step the State holds the step's stage evaluations and the
// evaluation at the new state, which the recorder reads (stage averages and end values);
// the next step() makes that evaluation its stage 0. Fixed-step tableaux end step n at
// n dt (the last one at t_end), adaptive ones where the error control says; with
// solver.state_precision: single time is a float variable instead (MODEL.md §10). The
// accepted state is projected (solver.drift_control), then rounded (single), before it is
// evaluated. Nothing here allocates after the State is built.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "engine/model.h"
#include "engine/tableau.h"

namespace cyclo {

enum class StepOutcome {
  accepted,
  rejected,   // an adaptive attempt over the error tolerance: try again (h_trial is smaller)
  too_small,  // rejected at solver.dt_min: the integration cannot go on (a divergence)
  finished,   // t reached solver.t_end: nothing done
};

struct State {
  // At t = 0 in the conjugate assembly (Model::initial_state), evaluated.
  explicit State(const Model& m);

  double t = 0.0;      // [s]
  Eigen::VectorXd y;   // (2 x coordinates) q then v
  long steps = 0;      // accepted
  long rejected = 0;   // rejected attempts (adaptive tableaux)
  double h = 0.0;      // [s] length of the last accepted step, 0 before the first
  double h_trial;      // [s] the next attempt's length (adaptive tableaux)
  double error = 0.0;  // error norm of the last attempt (0 without an estimate)
  ContactHistory history;
  Workspace ws;

  // The evaluation at (t, y).
  const Evaluation& current() const { return moved_ ? *end_ : stages_[0]; }
  // The last accepted step's stage evaluations (stage 0 at its start) and their weights.
  std::span<const Evaluation* const> stages() const { return stage_list_; }
  std::span<const double> weights() const { return weights_; }

 private:
  friend StepOutcome step(const Model& m, State& s);
  std::vector<Evaluation> stages_;          // (stages)
  Evaluation at_end_;                       // the new state's evaluation (non-FSAL tableaux)
  Evaluation* end_;                         // the evaluation at (t, y) after a step
  bool moved_ = false;                      // end_ is not yet the next step's stage 0
  std::vector<const Evaluation*> stage_list_;
  std::span<const double> weights_;
  RkWorkspace rk_;
  Eigen::VectorXd y_new_;
  long fixed_steps_ = 0;  // of a fixed-step tableau
};

StepOutcome step(const Model& m, State& s);

}  // namespace cyclo
