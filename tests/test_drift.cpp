// Drift control on the paper case (MODEL.md §10): the recommended setting,
// solver.drift_control: projection, leaves the window's mean metrics where the plain run
// has them, and the float state of the paper's Fortran runs to 1 s only with it (its 1e-9
// over 100 s is measured by tests/bench/drift.cpp). Slow: six runs of 0.5-1 s.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "engine/simulate.h"

namespace cyclo {
namespace {

double metric(const SimulationResult& r, const char* name) {
  const std::optional<double> v = r.metric(name);
  EXPECT_TRUE(v.has_value()) << name;
  return v.value_or(NAN);
}

Case with_end(Case c, double t_end) {
  c.solver.t_end = t_end;
  return c;
}

// The projection moves each state by its drift, a few 1e-12 per step: the trajectory parts
// from the plain one at once (the dynamics is chaotic), but the means over the window agree
// within 0.1% (peaks and peak-to-peak values differ by several percent for any change at
// all; those are for ensembles).
TEST(DriftControl, KeepsTheWindowsMeans) {
  const SimulationResult plain = simulate(*build_model(Case{}));
  Case c;
  c.solver.drift_control = DriftControl::projection;
  const SimulationResult projected = simulate(*build_model(c));
  ASSERT_EQ(projected.termination, Termination::completed) << projected.failure_reason;
  std::printf("cost of the projection: %.2f s against %.2f s wall\n", projected.wall_time,
              plain.wall_time);
  for (const char* name : {"torque_out_mean", "torque_in_mean", "housing_moment_mean",
                           "efficiency", "speed_ratio"}) {
    const double a = metric(plain, name), b = metric(projected, name);
    std::printf("%-20s plain %.9g projection %.9g (%+.2e)\n", name, a, b, b / a - 1);
    EXPECT_NEAR(b, a, 1e-3 * std::abs(a)) << name;
  }
  EXPECT_LT(metric(projected, "constraint_violation_max"), 1e-12);
}

// The paper's numerics: the state in float and the acceleration-level driver without
// stabilisation let the input angle drift until the run diverges before 1 s, in both
// models; the recommended drift control holds them to 1 s.
TEST(DriftControl, TheFloatStateRunsToOneSecondOnlyWithIt) {
  Case uniform = with_end(Case{}, 1.0);
  uniform.solver.state_precision = Precision::single;
  Case parametric = uniform;
  parametric.profile.discretization = Discretization::parametric;
  parametric.profile.curvature = CurvatureMethod::circle3;
  parametric.contact.damping = 200.0;
  for (Case c : {uniform, parametric}) {
    const SimulationResult paper = simulate(*build_model(c));
    std::printf("%s, float state: %s at %.4f s (%s)\n", enum_name(c.profile.discretization).data(),
                paper.termination == Termination::completed ? "completed" : "diverged",
                paper.end_time, paper.failure_reason.c_str());
    EXPECT_EQ(paper.termination, Termination::diverged);
    EXPECT_LT(paper.end_time, 1.0);
    c.solver.drift_control = DriftControl::projection;
    const SimulationResult projected = simulate(*build_model(c));
    EXPECT_EQ(projected.termination, Termination::completed) << projected.failure_reason;
  }
}

}  // namespace
}  // namespace cyclo
