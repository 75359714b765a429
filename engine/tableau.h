// Explicit Runge-Kutta methods as Butcher tableaux fed to one generic step routine (as
// MuJoCo's RK4_A / RK4_B): rk2 (Heun, the paper's), rk2_midpoint, rk4 and the embedded
// Dormand-Prince 5(4) pair. A system gives its derivative per stage and is told the stage
// index, so it can keep that stage's forces for the b-weighted averages of MODEL.md §6.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>

#include "engine/case.h"

namespace cyclo {

struct Tableau {
  static constexpr int kMaxStages = 7;
  int stages = 0;
  int order = 0;                                               // of the solution weights b
  std::array<std::array<double, kMaxStages>, kMaxStages> a{};  // a[i][j], j < i
  std::array<double, kMaxStages> b{};                          // solution weights
  std::array<double, kMaxStages> b_error{};  // b - b_hat of the embedded pair; 0 if none
  std::array<double, kMaxStages> c{};
  bool embedded = false;  // has an error estimate (adaptive step)
  bool fsal = false;      // last stage is evaluated at the new solution: next step's first
};
const Tableau& tableau(Integrator integrator);

// A first-order system dy/dt = f(t, y). derivative() may keep per-stage results: stage is
// 0..stages-1; with fsal, the caller reuses the last stage as stage 0 of the next step.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual void derivative(int stage, double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) = 0;
};

// Scratch of one RK integration, sized once for n unknowns.
struct RkWorkspace {
  explicit RkWorkspace(int n = 0);
  std::array<Eigen::VectorXd, Tableau::kMaxStages> k;  // (stages, n) stage derivatives
  Eigen::VectorXd y_stage;                             // (n)
  Eigen::VectorXd error;                               // (n) local error estimate
};

// One step from (t, y) of size h into y_new. k[0] must already hold f(t, y) (evaluated by
// the caller with stage 0, or carried over from the last stage by fsal). Stages 1.. are
// evaluated here. With an embedded pair, ws.error holds the local error estimate.
void rk_step(const Tableau& tab, OdeSystem& system, double t, double h, const Eigen::VectorXd& y,
             Eigen::VectorXd& y_new, RkWorkspace& ws);

// One attempt of size h. Fixed-step tableaux always accept. Embedded pairs accept when the
// error norm is <= 1 (a non-finite norm rejects) and propose the next size, bounded to
// [dt_min, dt_max]; a rejection at dt_min is the caller's divergence.
struct StepAttempt {
  bool accepted = true;
  double error = 0.0;   // error norm, 0 without an estimate
  double h_next = 0.0;  // [s]
};
struct StepControl {
  double rtol = 1e-6, atol = 1e-9;
  double dt_min = 1e-8, dt_max = 1e-4;  // [s]
};
StepAttempt attempt_step(const Tableau& tab, OdeSystem& system, double t, double h,
                         const Eigen::VectorXd& y, Eigen::VectorXd& y_new, RkWorkspace& ws,
                         const StepControl& control);

// Hairer's error norm: rms of error_i / (atol + rtol max(|y_i|, |y_new_i|)).
double error_norm(const Eigen::VectorXd& error, const Eigen::VectorXd& y,
                  const Eigen::VectorXd& y_new, double rtol, double atol);

// The next step size after an error norm `err` (<= 1 accepted), for a pair of order p:
// h * clamp(0.9 err^(-1/p), 0.2, 5), using cyclo::dm::pow.
double next_step_size(double h, double err, int order);

}  // namespace cyclo
