// Loads and drive speeds as functions of time (engine/time_profile.h): each shape's value,
// rate and integral against quadrature and differences, the driver that follows a speed
// profile, a reversing load, and their validation.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/model.h"
#include "engine/simulate.h"
#include "engine/time_profile.h"
#include "runner/case_file.h"
#include "runner/errors.h"

namespace cyclo {
namespace {

TimeProfile ramp(double t0, double t1, double v0, double v1) {
  TimeProfile p;
  p.shape = TimeProfile::Shape::ramp;
  p.t = {t0, t1}, p.v = {v0, v1};
  return p;
}
TimeProfile sine(double mean, double amplitude, double frequency, double phase) {
  TimeProfile p;
  p.shape = TimeProfile::Shape::sine;
  p.mean = mean, p.amplitude = amplitude, p.frequency = frequency, p.phase = phase;
  return p;
}
TimeProfile table(std::vector<double> t, std::vector<double> v) {
  TimeProfile p;
  p.shape = TimeProfile::Shape::table;
  p.t = std::move(t), p.v = std::move(v);
  return p;
}
TimeProfile steps(std::vector<double> v, std::vector<double> t, double transition) {
  TimeProfile p;
  p.shape = TimeProfile::Shape::steps;
  p.v = std::move(v), p.t = std::move(t), p.transition = transition;
  return p;
}

// The integral is the value's integral (Simpson on a fine grid), the rate its derivative
// (central differences), and the value continuous wherever the profile has no jump.
void check_calculus(const TimeProfile& p, double t_end, bool continuous) {
  // (Simpson's rule across a jump errs by about the jump times the step.)
  const int n = 20000;
  const double h = t_end / n;
  double simpson = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    simpson += w * evaluate(p, i * h).value;
  }
  simpson *= h / 3.0;
  const ProfileValue end = evaluate(p, t_end);
  const double scale = std::abs(end.integral) + std::abs(end.value) * t_end + 1e-12;
  EXPECT_NEAR(end.integral, simpson, continuous ? 1e-6 * scale : 2e-3 * scale);
  for (int i = 1; i < 200; ++i) {
    const double t = t_end * (i + 0.37) / 200, d = 1e-7;
    const double fd = (evaluate(p, t + d).value - evaluate(p, t - d).value) / (2 * d);
    const ProfileValue v = evaluate(p, t);
    EXPECT_NEAR(v.rate, fd, 1e-4 * (std::abs(fd) + std::abs(v.value) + 1.0)) << t;
    const double fi = (evaluate(p, t + d).integral - evaluate(p, t - d).integral) / (2 * d);
    EXPECT_NEAR(fi, v.value, 1e-6 * (std::abs(v.value) + 1.0)) << t;
    if (continuous) {
      EXPECT_NEAR(evaluate(p, t + 1e-9).value, v.value, 1e-5 * (std::abs(v.value) + 1.0)) << t;
    }
  }
}

TEST(TimeProfile, EachShapeIsItsOwnIntegralAndDerivative) {
  check_calculus(TimeProfile(22.0), 0.5, true);
  check_calculus(ramp(0.1, 0.3, 0.0, 500.0), 0.5, true);
  check_calculus(sine(22.0, 5.0, 7.0, 0.3), 0.5, true);
  check_calculus(table({0.0, 0.1, 0.25, 0.4}, {0.0, 300.0, 300.0, -100.0}), 0.5, true);
  check_calculus(steps({22.0, -22.0, 10.0}, {0.1, 0.3}, 0.02), 0.5, true);
  check_calculus(steps({22.0, -22.0}, {0.2}, 0.0), 0.5, false);  // a load may jump
}

TEST(TimeProfile, ValuesAtTheirPoints) {
  EXPECT_EQ(evaluate(ramp(0.1, 0.3, 2.0, 6.0), 0.0).value, 2.0);  // its first value before
  EXPECT_EQ(evaluate(ramp(0.1, 0.3, 2.0, 6.0), 0.2).value, 4.0);
  EXPECT_EQ(evaluate(ramp(0.1, 0.3, 2.0, 6.0), 0.9).value, 6.0);  // its last after
  EXPECT_NEAR(evaluate(ramp(0.1, 0.3, 2.0, 6.0), 0.9).integral, 0.2 + 0.8 + 3.6, 1e-15);
  const TimeProfile s = steps({22.0, -22.0}, {0.2}, 0.01);
  EXPECT_EQ(evaluate(s, 0.2).value, 22.0);
  EXPECT_NEAR(evaluate(s, 0.205).value, 0.0, 1e-12);  // half way: the STEP's midpoint
  EXPECT_NEAR(evaluate(s, 0.21).value, -22.0, 1e-12);
  EXPECT_EQ(evaluate(s, 0.22).value, -22.0);
  EXPECT_EQ(evaluate(s, 0.22).rate, 0.0);
  EXPECT_NEAR(evaluate(sine(1.0, 2.0, 5.0, 0.0), 0.05).value, 1.0 + 2.0 * std::sin(M_PI / 2), 1e-15);
  EXPECT_EQ(evaluate(table({0.1, 0.2}, {5.0, 7.0}), 0.15).value, 6.0);
}

// The input angle and speed a run records every 50 steps (t, phi_in, omega_in).
std::vector<std::vector<double>> driven(const TimeProfile& speed) {
  Case c;
  c.drive.speed_rpm = speed;
  c.solver.t_end = 0.05;
  c.metrics.window = {0.025, 0.05};
  struct Rows : SeriesSink {
    void columns(std::span<const std::string>) override {}
    void row(std::span<const double> v) override { rows.emplace_back(v.begin(), v.begin() + 3); }
    std::vector<std::vector<double>> rows;
  } sink;
  RunControl rc;
  rc.every = 50;
  rc.sink = &sink;
  const SimulationResult r = simulate(*build_model(c), rc);
  EXPECT_EQ(r.termination, Termination::completed) << r.failure_reason;
  return sink.rows;
}

// The driver follows a speed profile from t = 0: the recorded input angle and speed are
// the profile's integral and value, up to the integration error of an acceleration-level
// constraint (no drift control). A smooth profile (steps: the STEP's acceleration is
// continuous) is followed to second order: RK2 errs in the speed by dt^2 |a''| / 12 per unit
// time (a'' = 12 dv / tau^3 in a transition) and in the angle by less than dt^2 |a'| / 2 per
// unit time (|a'| <= 6 dv / tau^2). At a kink of a table, where the acceleration jumps by
// da, one step leaves the speed off by up to dt da / 2 for good.
TEST(TimeProfile, TheDriverFollowsASpeedProfile) {
  const double rpm = 2 * M_PI / 60, dt = 1e-5, tau = 0.02;
  const TimeProfile smooth = steps({100.0, 400.0, 250.0}, {0.0, 0.02}, tau);
  for (const auto& row : driven(smooth)) {
    const ProfileValue p = evaluate(smooth, row[0]);
    const double dv = (300.0 + 150.0) * rpm;
    EXPECT_NEAR(row[2], p.value * rpm, dt * dt * dv / (tau * tau * tau) * row[0] + 1e-9) << row[0];
    EXPECT_NEAR(row[1], p.integral * rpm, dt * dt * 3 * dv / (tau * tau) * row[0] + 1e-12) << row[0];
  }
  const TimeProfile kinked = table({0.0, 0.02, 0.04}, {100.0, 400.0, 250.0});
  const auto rows = driven(kinked);
  EXPECT_NEAR(rows[0][2], 100 * rpm, 1e-12);  // starts moving (rigidly) at its speed
  const double jump = (15000.0 + 7500.0) * rpm;  // [rad/s^2] at t = 0.02 (and 7500 at 0.04)
  for (const auto& row : rows) {
    const ProfileValue p = evaluate(kinked, row[0]);
    const double kinks = (row[0] >= 0.02 ? jump : 0.0) + (row[0] >= 0.04 ? 7500.0 * rpm : 0.0);
    EXPECT_NEAR(row[2], p.value * rpm, 0.5 * dt * kinks + 1e-7) << row[0];
    EXPECT_NEAR(row[1], p.integral * rpm, 0.5 * dt * kinks * row[0] + 1e-9) << row[0];
  }
}

// A load that reverses through zero: the output torque follows it, through the gearbox's
// backlash-free mesh, to -22 N m.
TEST(TimeProfile, AReversingLoadReversesTheOutputTorque) {
  Case c;
  c.load.torque = steps({22.0, -22.0}, {0.25}, 0.02);
  c.solver.t_end = 0.4;
  c.metrics.window = {0.3, 0.4};
  const SimulationResult r = simulate(*build_model(c));
  ASSERT_EQ(r.termination, Termination::completed) << r.failure_reason;
  EXPECT_NEAR(r.metric("torque_out_mean").value(), -22.0, 0.5);
  EXPECT_LT(r.metric("te_mean").value(), 0.0);  // the output now leads
  EXPECT_LT(r.metric("torque_in_mean").value(), 0.0);  // the load drives the input
}

std::string problems_of(const Case& c) {
  std::string all;
  for (const CaseProblem& p : validate(c)) all += p.key + ": " + p.message + "\n";
  return all;
}

TEST(TimeProfile, ValidationNamesTheKeyAndTheRule) {
  Case c;
  c.drive.speed_rpm = steps({0.0, 500.0}, {0.1}, 0.0);
  EXPECT_NE(problems_of(c).find("drive.speed_rpm: steps: transition must be greater than 0"),
            std::string::npos)
      << problems_of(c);
  c = Case{};
  c.load.torque = steps({0.0, 22.0}, {0.1}, 0.0);  // a torque may jump
  EXPECT_EQ(problems_of(c), "");
  c.load.torque = table({0.0, 0.2, 0.1}, {0.0, 1.0, 2.0});
  EXPECT_NE(problems_of(c).find("load.torque: table: the times must increase"), std::string::npos)
      << problems_of(c);
  c.load.torque = steps({0.0, 22.0, 0.0}, {0.1, 0.105}, 0.01);
  EXPECT_NE(problems_of(c).find("by at least the transition"), std::string::npos) << problems_of(c);
  c.load.torque = sine(22.0, 1.0, 0.0, 0.0);
  EXPECT_NE(problems_of(c).find("sine: frequency must be greater than 0"), std::string::npos);
  c.load.torque = ramp(0.0, 0.1, 0.0, 22.0);
  c.analysis = Analysis::static_;
  EXPECT_NE(problems_of(c).find("load.torque: must be a constant with analysis: static"),
            std::string::npos)
      << problems_of(c);
}

TEST(TimeProfile, CaseFilesWriteAndReadEveryShape) {
  const char* forms[] = {
      "load: {torque: {ramp: {start: 0.1, end: 0.2, from: 0, to: 22}}}",
      "load: {torque: {sine: {mean: 22, amplitude: 4, frequency: 30, phase: 0.5}}}",
      "load: {torque: {sine: {mean: 22, amplitude: 4, frequency: 30}}}",
      "load: {torque: {table: [[0, 0], [0.1, 22], [0.3, -22]]}}",
      "load: {torque: {steps: {values: [22, -22], times: [0.3], transition: 0.01}}}",
      "drive: {speed_rpm: {steps: {values: [0, 500, 250], times: [0, 0.3], transition: 0.1}}}",
  };
  for (const char* yaml : forms) {
    const Case c = parse_case(yaml, "case.yaml");
    // The canonical JSON reads back to the same case, hence the same job.
    const Case back = parse_case(case_json(c, false), "json");
    EXPECT_EQ(case_json(back, false), case_json(c, false)) << yaml;
    EXPECT_EQ(job_hash(back), job_hash(c)) << yaml;
    EXPECT_NE(job_hash(c), job_hash(Case{})) << yaml;
  }
  // A constant is written as the number it always was.
  EXPECT_EQ(key_json(parse_case("load: {torque: 11}", "c"), "load.torque"), "11");
  auto error = [](const char* yaml) {
    try {
      parse_case(yaml, "case.yaml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("load: {torque: {sine: {mean: 22, amplitude: 4}}}").find(
                "case.yaml:1:16: load.torque: expected a sine {mean: V, amplitude: V, frequency: HZ, "
                "phase: RAD (or none)} (frequency is missing), got a map"),
            std::string::npos)
      << error("load: {torque: {sine: {mean: 22, amplitude: 4}}}");
  EXPECT_NE(error("load: {torque: {ramp: {start: 0, end: 1, from: 0, to: 1, slope: 2}}}")
                .find("(unknown field slope)"),
            std::string::npos);
  EXPECT_NE(error("load: {torque: {wave: 3}}").find("expected a number, or one of {ramp:"),
            std::string::npos);
  EXPECT_NE(error("load: {torque: {table: [[0, 1, 2]]}}").find("[[S, V], ...] of points (t, value) (a list is not a point)"),
            std::string::npos);
}

}  // namespace
}  // namespace cyclo
