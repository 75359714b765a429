// The paper's numerics as options (MODEL.md §6, §10): the state and time held in float
// between steps, drift control by projection (alone and with the float state), and the
// energy of the damping term alone. Short runs of the paper case; the 100 s drift figure is
// tests/bench/drift.cpp's, the window's metrics with and without projection test_drift's.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/model.h"
#include "engine/recording.h"
#include "engine/simulate.h"
#include "engine/step.h"

namespace cyclo {
namespace {

Case short_case(double t_end) {
  Case c;
  c.solver.t_end = t_end;
  c.metrics.window = {0.5 * t_end, t_end};
  return c;
}

bool is_float(double v) { return static_cast<double>(static_cast<float>(v)) == v; }

double metric(const SimulationResult& r, const char* name) {
  const std::optional<double> v = r.metric(name);
  EXPECT_TRUE(v.has_value()) << name;
  return v.value_or(NAN);
}

// Half the spacing of the floats next to |x|: the largest error of rounding x to float.
double half_float_ulp(double x) {
  const float f = static_cast<float>(std::abs(x));
  return 0.5 * (std::nextafter(f, INFINITY) - f);
}

// ---- solver.state_precision: single -----------------------------------------------------

TEST(StatePrecision, StateAndTimeAfterEveryStepAreFloats) {
  const Case c = [] {
    Case c = short_case(0.002);
    c.solver.state_precision = Precision::single;
    return c;
  }();
  const auto model = build_model(c);
  State s(*model);
  float t = 0.0f;  // the float time variable of MODEL.md §10: t_n = float(t_(n-1) + dt)
  long steps = 0;
  double t_before_last = 0.0;
  while (step(*model, s) == StepOutcome::accepted) {
    t_before_last = t;
    t = static_cast<float>(static_cast<double>(t) + 1e-5);
    ++steps;
    ASSERT_EQ(s.t, t) << steps;
    ASSERT_EQ(s.h, 1e-5) << steps;  // the tableau's step stays dt
    for (Eigen::Index i = 0; i < s.y.size(); ++i) ASSERT_TRUE(is_float(s.y[i])) << steps << " " << i;
  }
  // The end test on the float time: the last step is the first to reach t_end.
  EXPECT_LT(t_before_last, 0.002);
  EXPECT_GE(s.t, 0.002);
  EXPECT_EQ(s.steps, steps);

  // In double the same run leaves the float grid at once.
  const auto plain = build_model(short_case(0.002));
  State d(*plain);
  ASSERT_EQ(step(*plain, d), StepOutcome::accepted);
  int floats = 0;
  for (Eigen::Index i = 0; i < d.y.size(); ++i) floats += is_float(d.y[i]) && d.y[i] != 0.0;
  EXPECT_LT(floats, d.y.size() / 2);
}

TEST(StatePrecision, IsRefusedWithDopri5) {
  Case c;
  c.solver.state_precision = Precision::single;
  EXPECT_TRUE(validate(c).empty());
  c.solver.integrator = Integrator::dopri5;
  const std::vector<CaseProblem> problems = validate(c);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].key, "solver.state_precision");
  EXPECT_NE(problems[0].message.find("dopri5"), std::string::npos) << problems[0].message;
}

// Time is a float: at t_end = 100 s its spacing is 7.6e-6 s, and a step below half that
// would leave it where it is.
TEST(StatePrecision, NeedsAStepTheFloatTimeCanTake) {
  Case c;
  c.solver.state_precision = Precision::single;
  c.solver.t_end = 100.0;
  EXPECT_TRUE(validate(c).empty());  // dt = 1e-5 s
  c.solver.dt = 5e-6;
  const std::vector<CaseProblem> problems = validate(c);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].key, "solver.dt");
  EXPECT_NE(problems[0].message.find("7.63e-06"), std::string::npos) << problems[0].message;
  c.solver.state_precision = Precision::double_;
  EXPECT_TRUE(validate(c).empty());
}

// The float state's rounding (1e-7 rad of a 1 rad input angle at every step, against RK2's
// 1e-12 in double) lets the acceleration-level driver drift far faster.
TEST(StatePrecision, DriftGrowsFarFasterThanInDouble) {
  Case c = short_case(0.05);
  const SimulationResult plain = simulate(*build_model(c));
  c.solver.state_precision = Precision::single;
  const SimulationResult single = simulate(*build_model(c));
  ASSERT_EQ(single.termination, Termination::completed) << single.failure_reason;
  const double d = metric(plain, "constraint_violation_max");
  const double f = metric(single, "constraint_violation_max");
  std::printf("constraint_violation_max at 0.05 s: double %.3g, float state %.3g\n", d, f);
  EXPECT_GT(f, 100 * d);
}

// ---- solver.drift_control: projection ---------------------------------------------------

TEST(DriftControl, ProjectionPutsEveryAcceptedStateOnTheConstraints) {
  Case c = short_case(0.02);
  c.solver.drift_control = DriftControl::projection;
  const auto model = build_model(c);
  const Model& m = *model;
  State s(m);
  Workspace ws(m);
  const int nq = m.mechanism.coordinates();
  double worst = 0.0, speed_error = 0.0;
  while (step(m, s) == StepOutcome::accepted) {
    worst = std::max(worst, constraint_violation(m, s.t, s.y, ws));
    const DriverMotion drive = drive_motion(m.options.drive, s.t);
    speed_error = std::max(speed_error, std::abs(s.y[nq + 3 * Model::kInput + 2] - drive.speed));
  }
  // Positions: to rounding of the coordinates (0.064 m, an ulp 1.4e-17; angles about 0.1
  // rad); the input speed: the driver's to rounding of 20 rad/s.
  EXPECT_LT(worst, 1e-15);
  EXPECT_LT(speed_error, 1e-13);
  // Without it the same 0.02 s drift by orders of magnitude more.
  const SimulationResult plain = simulate(*build_model(short_case(0.02)));
  EXPECT_GT(metric(plain, "constraint_violation_max"), 1e3 * worst);
}

// dopri5's last stage is the next step's first (FSAL): after a projection it is evaluated
// again, at the projected state.
TEST(DriftControl, Dopri5EvaluatesTheProjectedState) {
  Case c = short_case(0.005);
  c.solver.integrator = Integrator::dopri5;
  c.solver.drift_control = DriftControl::projection;
  const auto model = build_model(c);
  const Model& m = *model;
  State s(m);
  Workspace ws(m);
  Evaluation fresh(m);
  Eigen::VectorXd dydt(s.y.size());
  long accepted = 0;
  for (StepOutcome o; (o = step(m, s)) != StepOutcome::finished;) {
    ASSERT_NE(o, StepOutcome::too_small);
    if (o != StepOutcome::accepted) continue;
    ++accepted;
    ASSERT_LT(constraint_violation(m, s.t, s.y, ws), 1e-15) << s.t;
    evaluate(m, s.history, s.t, s.y, ws, fresh, dydt);
    for (int p = 0; p < m.pairs(); ++p)
      ASSERT_EQ(s.current().penetration[p], fresh.penetration[p]) << p << " at " << s.t;
  }
  EXPECT_GT(accepted, 100);
}

// MODEL.md §10: with the float state, project first, then round: the input angle is the
// driver's at the float time rounded to float, the other joints hold to float resolution.
TEST(DriftControl, WithTheFloatStateProjectsThenRounds) {
  Case c = short_case(0.02);
  c.solver.state_precision = Precision::single;
  c.solver.drift_control = DriftControl::projection;
  const auto model = build_model(c);
  const Model& m = *model;
  State s(m);
  Workspace ws(m);
  double worst = 0.0;
  long steps = 0;
  while (step(m, s) == StepOutcome::accepted) {
    ++steps;
    ASSERT_TRUE(is_float(s.t));
    for (Eigen::Index i = 0; i < s.y.size(); ++i) ASSERT_TRUE(is_float(s.y[i])) << steps;
    const double angle = drive_motion(m.options.drive, s.t).angle;
    const double phi = s.y[3 * Model::kInput + 2];
    ASSERT_LE(std::abs(phi - angle), half_float_ulp(angle)) << steps;
    worst = std::max(worst, constraint_violation(m, s.t, s.y, ws));
  }
  EXPECT_GE(steps, 2000);
  // The revolute joints: coordinates of 0.064 m rounded to float move by 1.9e-9 m at most,
  // the input angle (below 0.5 rad here) by 1.5e-8 rad.
  EXPECT_LT(worst, 1.6e-8);
  // Unprojected, the float state drifts well beyond its own rounding.
  c.solver.drift_control = DriftControl::none;
  const SimulationResult unprojected = simulate(*build_model(c));
  EXPECT_GT(metric(unprojected, "constraint_violation_max"), 10 * worst);
}

// ---- the damping term's energies (MODEL.md §6) -----------------------------------------

// Each pair's damping energy is the trapezoid integral of its stage-averaged damping power
// over every step, restarting at 0 when its contact starts, as dissipated_* is.
TEST(DampingEnergy, PerPairIsTheTrapezoidOfItsDampingPower) {
  const auto model = build_model(short_case(0.01));
  const Model& m = *model;
  State s(m);
  Recorder rec(m);
  rec.start(s.y, s.current());
  std::vector<double> energy(m.pairs(), 0.0), last_power(m.pairs(), 0.0);
  std::vector<char> in_contact(m.pairs(), 0);
  long contacts = 0, compared = 0;
  while (step(m, s) == StepOutcome::accepted) {
    rec.step(s.t, s.h, s.y, s.stages(), s.weights(), s.current());
    const std::span<const double> row = rec.row();
    double power_damping = 0.0, power_dissipated = 0.0;
    for (int p = 0; p < m.pairs(); ++p) {
      double power = 0.0;
      for (size_t i = 0; i < s.stages().size(); ++i) {
        power += s.weights()[i] * s.stages()[i]->damping[p];
        power_dissipated += s.weights()[i] * s.stages()[i]->dissipation[p];
      }
      power_damping += power;
      if (s.current().contact[p]) {
        contacts += !in_contact[p];
        energy[p] = (in_contact[p] ? energy[p] : 0.0) + 0.5 * (last_power[p] + power) * s.h;
      } else {
        energy[p] = 0.0;
      }
      last_power[p] = power;
      in_contact[p] = s.current().contact[p];
      const double recorded = row[rec.pair_column(p, kDamping)];
      ASSERT_NEAR(recorded, energy[p], 1e-12 * energy[p]) << p << " at " << s.t;
      compared += energy[p] > 0.0;
      // The damping term is part of what the pair dissipates, friction the rest.
      ASSERT_LE(recorded, row[rec.pair_column(p, kDissipated)] * (1 + 1e-12)) << p;
    }
    ASSERT_NEAR(row[kPowerDamping], power_damping, 1e-12 * std::abs(row[kPowerDissipated]));
    ASSERT_NEAR(row[kPowerDissipated], power_dissipated, 1e-12 * std::abs(power_dissipated));
    ASSERT_GE(row[kPowerDamping], 0.0);
    ASSERT_LE(row[kPowerDamping], row[kPowerDissipated] * (1 + 1e-12));
  }
  EXPECT_GT(contacts, 20);
  EXPECT_GT(compared, 10000);
}

struct Rows : SeriesSink {
  void columns(std::span<const std::string> n) override { names.assign(n.begin(), n.end()); }
  void row(std::span<const double> v) override { rows.emplace_back(v.begin(), v.end()); }
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
};

// Without friction all that is dissipated is the damping term's; without damping none of it.
TEST(DampingEnergy, DampingPlusFrictionIsTheDissipation) {
  auto run = [](double mu, double damping) {
    Case c = short_case(0.01);
    c.contact.friction.mu = mu;
    c.contact.damping = damping;
    Rows sink;
    RunControl control;
    control.every = 1;
    control.sink = &sink;
    simulate(*build_model(c), control);
    return sink;
  };
  // Frictionless, the run ends at 4.7 ms with a contact force above failure.force (a
  // divergence is a result): its rows up to there.
  const Rows frictionless = run(0.0, 300.0);
  EXPECT_GT(frictionless.rows.size(), 300u);
  const Recorder rec(*build_model(short_case(0.01)));
  double total = 0.0;
  for (const auto& row : frictionless.rows) {
    ASSERT_NEAR(row[kPowerDamping], row[kPowerDissipated], 1e-12 * std::abs(row[kPowerDissipated]));
    for (int p = 0; p < 2 * (16 + 8); ++p)
      ASSERT_NEAR(row[rec.pair_column(p, kDamping)], row[rec.pair_column(p, kDissipated)],
                  1e-12 * row[rec.pair_column(p, kDissipated)]);
    total += row[kPowerDamping];
  }
  EXPECT_GT(total, 0.0);
  const Rows undamped = run(0.05, 0.0);
  EXPECT_EQ(undamped.rows.size(), 1001u);  // t = 0 and 1000 steps: it completes
  double friction = 0.0;
  for (const auto& row : undamped.rows) {
    ASSERT_EQ(row[kPowerDamping], 0.0);
    for (int p = 0; p < 2 * (16 + 8); ++p) ASSERT_EQ(row[rec.pair_column(p, kDamping)], 0.0);
    friction += row[kPowerDissipated];
  }
  EXPECT_GT(friction, 0.0);
}

// With the IMPACT ramp over d_max = 1e-4 m and micrometre penetrations only 0.2-0.5% of C
// acts; with d_max = 1e-9 m all of it (MODEL.md §6): after the drive's ramp the per-contact
// damping energy is hundreds of times larger (during the ramp, at low speed, far less).
// d_max = 0 is refused.
TEST(DampingEnergy, AllOfCActsWithATinyDampingDepth) {
  Case c;
  c.solver.t_end = 0.3;
  c.metrics.window = {0.25, 0.3};
  const double ramped = metric(simulate(*build_model(c)), "energy_damping_peak");
  c.contact.damping_depth = 1e-9;
  const SimulationResult full = simulate(*build_model(c));
  ASSERT_EQ(full.termination, Termination::completed) << full.failure_reason;
  const double all = metric(full, "energy_damping_peak");
  std::printf("energy_damping_peak: d_max = 1e-4 m %.3g J, 1e-9 m %.3g J (x %.0f)\n", ramped, all,
              all / ramped);
  EXPECT_GT(ramped, 0.0);
  EXPECT_GE(all, 100 * ramped);
  // The peak is a per-contact value: below the energy_dissipated_peak, which adds friction.
  EXPECT_LE(all, metric(full, "energy_dissipated_peak"));
  c.contact.damping_depth = 0.0;
  const std::vector<CaseProblem> problems = validate(c);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].key, "contact.damping_depth");
}

}  // namespace
}  // namespace cyclo
