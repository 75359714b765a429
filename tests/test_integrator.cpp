// The Butcher tableaux through the one generic RK routine: orders of convergence on the
// harmonic oscillator, dopri5's error control, FSAL and the tableaux' own conditions.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/tableau.h"

namespace cyclo {
namespace {

// y'' = -w^2 y as (y, y'); exact y = cos(w t).
class Oscillator : public OdeSystem {
 public:
  explicit Oscillator(double w) : w_(w) {}
  void derivative(int stage, double, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) override {
    dydt[0] = y[1];
    dydt[1] = -w_ * w_ * y[0];
    ++calls;
    last_stage = stage;
  }
  double w_;
  int calls = 0;
  int last_stage = -1;
};

// Global error at t = 1 with n fixed steps.
double fixed_step_error(Integrator integrator, int n) {
  const Tableau& tab = tableau(integrator);
  Oscillator sys(2.0);
  Eigen::VectorXd y(2), y_new(2);
  y << 1.0, 0.0;
  RkWorkspace ws(2);
  const double h = 1.0 / n;
  for (int i = 0; i < n; ++i) {
    sys.derivative(0, i * h, y, ws.k[0]);
    rk_step(tab, sys, i * h, h, y, y_new, ws);
    y = y_new;
  }
  return std::hypot(y[0] - std::cos(2.0), y[1] + 2.0 * std::sin(2.0));
}

double observed_order(Integrator integrator, int n) {
  return std::log2(fixed_step_error(integrator, n) / fixed_step_error(integrator, 2 * n));
}

TEST(Tableau, ConsistencyConditions) {
  for (Integrator i :
       {Integrator::rk2, Integrator::rk2_midpoint, Integrator::rk4, Integrator::dopri5}) {
    const Tableau& t = tableau(i);
    double sum_b = 0.0, sum_bc = 0.0;
    for (int s = 0; s < t.stages; ++s) {
      double row = 0.0;
      for (int j = 0; j < s; ++j) row += t.a[s][j];
      EXPECT_NEAR(row, t.c[s], 1e-15) << enum_name(i) << " row " << s;
      sum_b += t.b[s];
      sum_bc += t.b[s] * t.c[s];
    }
    EXPECT_NEAR(sum_b, 1.0, 1e-15);
    EXPECT_NEAR(sum_bc, 0.5, 1e-15);  // second-order condition
  }
  double err_sum = 0.0;
  for (double e : tableau(Integrator::dopri5).b_error) err_sum += e;
  EXPECT_NEAR(err_sum, 0.0, 1e-16);  // both weight sets sum to 1
}

TEST(Tableau, OrdersOfConvergence) {
  EXPECT_NEAR(observed_order(Integrator::rk2, 200), 2.0, 0.05);
  EXPECT_NEAR(observed_order(Integrator::rk2_midpoint, 200), 2.0, 0.05);
  EXPECT_NEAR(observed_order(Integrator::rk4, 50), 4.0, 0.05);
  EXPECT_NEAR(observed_order(Integrator::dopri5, 20), 5.0, 0.2);
}

TEST(Tableau, GenericRoutineEvaluatesEachLaterStageOnce) {
  for (Integrator i : {Integrator::rk2, Integrator::rk4, Integrator::dopri5}) {
    const Tableau& tab = tableau(i);
    Oscillator sys(1.0);
    Eigen::VectorXd y(2), y_new(2);
    y << 1.0, 0.0;
    RkWorkspace ws(2);
    sys.derivative(0, 0.0, y, ws.k[0]);
    sys.calls = 0;
    rk_step(tab, sys, 0.0, 0.1, y, y_new, ws);
    EXPECT_EQ(sys.calls, tab.stages - 1);
    EXPECT_EQ(sys.last_stage, tab.stages - 1);
  }
}

TEST(Tableau, Dopri5LastStageIsTheNewSolution) {
  const Tableau& tab = tableau(Integrator::dopri5);
  ASSERT_TRUE(tab.fsal);
  // The last stage is evaluated at y_new itself, bit for bit, so it is the next first stage.
  class Recorder : public Oscillator {
   public:
    Recorder() : Oscillator(3.0) {}
    void derivative(int stage, double t, const Eigen::VectorXd& y, Eigen::VectorXd& d) override {
      Oscillator::derivative(stage, t, y, d);
      if (stage == 6) at_last = y;
    }
    Eigen::VectorXd at_last;
  } sys;
  Eigen::VectorXd y(2), y_new(2);
  y << 0.3, -1.7;
  RkWorkspace ws(2);
  sys.derivative(0, 0.0, y, ws.k[0]);
  rk_step(tab, sys, 0.0, 0.01, y, y_new, ws);
  EXPECT_EQ(sys.at_last[0], y_new[0]);
  EXPECT_EQ(sys.at_last[1], y_new[1]);
}

// Adaptive integration over [0, 10] of the oscillator with attempt_step: the global error
// follows the tolerance, and there are rejected steps after a too-large first step.
struct AdaptiveRun {
  double error;
  int accepted = 0, rejected = 0;
};
AdaptiveRun adaptive(double rtol) {
  const Tableau& tab = tableau(Integrator::dopri5);
  Oscillator sys(2.0);
  Eigen::VectorXd y(2), y_new(2);
  y << 1.0, 0.0;
  RkWorkspace ws(2);
  StepControl control{rtol, rtol * 1e-3, 1e-10, 1.0};
  double t = 0.0, h = 0.5;
  AdaptiveRun run;
  sys.derivative(0, t, y, ws.k[0]);
  while (t < 10.0) {
    h = std::min(h, 10.0 - t);
    const StepAttempt a = attempt_step(tab, sys, t, h, y, y_new, ws, control);
    if (!a.accepted) {
      ++run.rejected;
      h = a.h_next;
      continue;
    }
    ++run.accepted;
    t += h;
    y = y_new;
    ws.k[0] = ws.k[tab.stages - 1];  // FSAL
    h = a.h_next;
  }
  run.error = std::hypot(y[0] - std::cos(20.0), (y[1] + 2.0 * std::sin(20.0)) / 2.0);
  return run;
}

TEST(Tableau, Dopri5MeetsItsTolerance) {
  const AdaptiveRun loose = adaptive(1e-5), tight = adaptive(1e-9);
  EXPECT_LT(loose.error, 1e-3);
  EXPECT_LT(tight.error, 1e-7);
  EXPECT_LT(tight.error, loose.error * 1e-2);
  EXPECT_GT(tight.accepted, 3 * loose.accepted);
  EXPECT_GE(loose.rejected, 1);  // the first step (0.5 s) is far too long
}

TEST(Tableau, NonFiniteErrorRejects) {
  class Exploding : public OdeSystem {
    void derivative(int stage, double, const Eigen::VectorXd&, Eigen::VectorXd& d) override {
      d.setConstant(stage == 3 ? NAN : 1.0);
    }
  } sys;
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2), y_new(2);
  RkWorkspace ws(2);
  ws.k[0].setConstant(1.0);
  const StepAttempt a =
      attempt_step(tableau(Integrator::dopri5), sys, 0.0, 1e-3, y, y_new, ws, StepControl{});
  EXPECT_FALSE(a.accepted);
  EXPECT_LE(a.h_next, 0.2e-3);
}

}  // namespace
}  // namespace cyclo
