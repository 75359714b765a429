// The run loop as the runner sees it: channels and metrics by name, what the sink receives,
// determinism (twice, and from two threads at once), non-convergence as a result, the
// stop flag and the deadline, the adaptive integrator, and no allocation inside a step.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <set>
#include <thread>

#include "engine/model.h"
#include "engine/simulate.h"
#include "engine/step.h"
#include "engine/tableau.h"

// Counts every allocation of the program, to show that a step allocates nothing.
namespace {
std::atomic<long> g_allocations{0};
}
// Out of line, so that GCC does not pair an inlined free() with operator new.
[[gnu::noinline]] void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept {
  std::free(p);
}
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace cyclo {
namespace {

Case short_case(double t_end) {
  Case c;
  c.solver.t_end = t_end;
  c.metrics.window = {0.5 * t_end, t_end};
  return c;
}

struct Rows : SeriesSink {
  void columns(std::span<const std::string> n) override {
    ++column_calls;
    names.assign(n.begin(), n.end());
  }
  void row(std::span<const double> values) override {
    rows.emplace_back(values.begin(), values.end());
  }
  int column_calls = 0;
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
};

TEST(Channels, NamesInRowOrder) {
  const auto model = build_model(short_case(0.001));
  const std::vector<std::string> names = channel_names(*model);
  ASSERT_EQ(names.size(), 19u + 16 + 8 + 7 * 2 * (16 + 8));
  EXPECT_EQ(names[0], "t");
  EXPECT_EQ(names[5], "torque_in");
  EXPECT_EQ(names[17], "force_int_max");
  EXPECT_EQ(names[18], "power_damping");
  EXPECT_EQ(names[19], "force_ext_01");
  EXPECT_EQ(names[34], "force_ext_16");
  EXPECT_EQ(names[35], "force_int_1");
  EXPECT_EQ(names[42], "force_int_8");
  const std::vector<std::string> first = {"fn_w1_01",      "penetration_w1_01", "stiffness_w1_01",
                                          "vn_w1_01",      "elastic_w1_01",     "dissipated_w1_01",
                                          "damping_w1_01", "fn_w1_02"};
  for (size_t i = 0; i < first.size(); ++i) EXPECT_EQ(names[43 + i], first[i]);
  EXPECT_EQ(names[43 + 7 * 16], "fn_w2_01");
  EXPECT_EQ(names[43 + 7 * 32], "fn_w1_i1");
  EXPECT_EQ(names[43 + 7 * 40], "fn_w2_i1");
  EXPECT_EQ(names.back(), "damping_w2_i8");
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
}

TEST(Metrics, NamesInOrder) {
  const std::vector<std::string_view> expected = {"converged",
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
                                                  "energy_damping_peak",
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
  const auto names = metric_names();
  EXPECT_EQ(std::vector<std::string_view>(names.begin(), names.end()), expected);
}

TEST(Model, InvalidCaseIsRejectedWithItsKey) {
  Case c;
  c.solver.dt = 0.0;
  try {
    build_model(c);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("solver.dt"), std::string::npos) << e.what();
  }
}

TEST(Model, StartsAtRestInTheConjugateAssembly) {
  const auto model = build_model(short_case(0.001));
  const Model& m = *model;
  const Eigen::VectorXd& y = m.initial_state;
  const double e = 0.0028;
  EXPECT_NEAR(y[3 * Model::kWheel0], e, 1e-18);
  EXPECT_NEAR(y[3 * Model::kWheel0 + 2], -M_PI / 15, 1e-15);
  EXPECT_NEAR(y[3 * (Model::kWheel0 + 1)], -e, 1e-18);
  EXPECT_NEAR(y[3 * (Model::kWheel0 + 1) + 2], -2 * M_PI / 15, 1e-15);
  EXPECT_NEAR(y[3 * (Model::kSleeveExt0 + 4) + 1], 0.064, 1e-15);  // sleeve 05 at 90 degrees
  EXPECT_EQ(y.tail(y.size() / 2).norm(), 0.0);                     // at rest
  Workspace ws(m);
  EXPECT_LT(constraint_violation(m, 0.0, y, ws), 1e-17);
  // Hole j of each wheel sits at pin j + the wheel centre (MODEL.md §1).
  for (int w = 0; w < 2; ++w)
    for (int j = 0; j < 8; ++j) {
      const double th = y[3 * (Model::kWheel0 + w) + 2];
      const Eigen::Vector2d h = m.holes[w][j];
      const Eigen::Vector2d global(
          std::cos(th) * h.x() - std::sin(th) * h.y() + y[3 * (1 + w)],
          std::sin(th) * h.x() + std::cos(th) * h.y() + y[3 * (1 + w) + 1]);
      const Eigen::Vector2d pin(0.038 * std::cos(M_PI * j / 4), 0.038 * std::sin(M_PI * j / 4));
      EXPECT_NEAR((global - pin - Eigen::Vector2d(y[3 * (1 + w)], y[3 * (1 + w) + 1])).norm(), 0.0,
                  1e-15);
    }
}

TEST(Model, InstantStartMovesRigidlyAtFullSpeed) {
  // ramp_time 0: an acceleration-level driver cannot make the speed jump, so the run starts
  // in the rigid conjugate motion at 500 rpm.
  Case c = short_case(0.002);
  c.drive.ramp_time = 0.0;
  Rows sink;
  RunControl control;
  control.sink = &sink;
  const SimulationResult r = simulate(*build_model(c), control);
  ASSERT_EQ(r.termination, Termination::completed) << r.failure_reason;
  const double omega = 500.0 * 2 * M_PI / 60;
  EXPECT_NEAR(sink.rows[0][2], omega, 1e-12);
  EXPECT_NEAR(sink.rows[0][4], -omega / 15, 1e-12);
  EXPECT_NEAR(sink.rows.back()[1], omega * 0.002, 1e-9);  // phi_in follows the driver
  EXPECT_LT(r.metric("constraint_violation_max").value(), 1e-9);
}

TEST(Recording, SinkGetsTheFirstEveryNthAndLastRow) {
  const Case c = short_case(0.003);  // 300 steps
  Rows sink;
  RunControl control;
  control.every = 7;
  control.sink = &sink;
  const SimulationResult r = simulate(*build_model(c), control);
  ASSERT_EQ(r.termination, Termination::completed);
  EXPECT_EQ(sink.column_calls, 1);
  ASSERT_EQ(sink.rows.size(), 1u + 300 / 7 + 1);
  for (const auto& row : sink.rows) ASSERT_EQ(row.size(), sink.names.size());
  EXPECT_EQ(sink.rows[0][0], 0.0);
  EXPECT_NEAR(sink.rows[1][0], 7e-5, 1e-18);  // stamped with the step's end time
  EXPECT_EQ(sink.rows.back()[0], 0.003);
  // The first row: at rest, nothing dissipated yet.
  const std::vector<double>& first = sink.rows[0];
  for (int i : {1, 2, 3, 4, 12, 13}) EXPECT_EQ(first[i], 0.0) << sink.names[i];
  // A pair not in contact records 0 in its end-of-step channels; the maxima are the maxima.
  for (const auto& row : sink.rows) {
    double pen_max = 0.0;
    for (int p = 0; p < 48; ++p) {
      const double* v = &row[43 + 7 * p];
      if (p < 32) pen_max = std::max(pen_max, v[1]);
      if (v[1] != 0.0) continue;
      EXPECT_EQ(v[2], 0.0);  // stiffness
      EXPECT_EQ(v[3], 0.0);  // vn
      EXPECT_EQ(v[4], 0.0);  // elastic
      EXPECT_EQ(v[5], 0.0);  // dissipated energy of the contact
      EXPECT_EQ(v[6], 0.0);  // its damping energy
    }
    EXPECT_EQ(row[14], pen_max);
  }
  // The load is carried within 3 ms: contacts on both sides of each wheel.
  EXPECT_GT(sink.rows.back()[6], 0.0);
  EXPECT_EQ(r.metric("steps"), 300.0);
}

TEST(Determinism, SameModelSameBitsAlsoFromTwoThreads) {
  const auto model = build_model(short_case(0.02));
  const SimulationResult a = simulate(*model), b = simulate(*model);
  EXPECT_EQ(a.series_fingerprint, b.series_fingerprint);
  EXPECT_EQ(a.series_fingerprint.size(), 32u);
  EXPECT_EQ(a.metrics, b.metrics);
  SimulationResult c, d;
  std::thread t1([&] { c = simulate(*model); });
  std::thread t2([&] { d = simulate(*model); });
  t1.join();
  t2.join();
  EXPECT_EQ(c.series_fingerprint, a.series_fingerprint);
  EXPECT_EQ(d.series_fingerprint, a.series_fingerprint);
  EXPECT_EQ(c.metrics, a.metrics);
  // A different case gives a different hash.
  Case other = short_case(0.02);
  other.contact.damping = 301.0;
  EXPECT_NE(simulate(*build_model(other)).series_fingerprint, a.series_fingerprint);
}

TEST(Divergence, TwiceTheTimeStepDivergesWithinMilliseconds) {
  Case c;  // the paper case: t_end 0.5, window [0.25, 0.5]
  c.solver.dt = 2e-5;
  const SimulationResult r = simulate(*build_model(c));
  EXPECT_EQ(r.termination, Termination::diverged);
  EXPECT_LT(r.end_time, 0.01);
  EXPECT_GT(r.end_time, 0.0);
  EXPECT_FALSE(r.failure_reason.empty());
  EXPECT_EQ(r.metric("converged"), 0.0);
  EXPECT_EQ(r.metric("convergence_time"), r.end_time);
  EXPECT_GT(r.metric("steps").value_or(0.0), 0.0);
  // The window never started: its statistics are undefined, not zero.
  for (const char* name : {"speed_ratio", "torque_out_mean", "torque_in_std", "efficiency",
                           "energy_balance_error", "force_ext_peak", "stiffness_min"})
    EXPECT_FALSE(r.metric(name).has_value()) << name;
  EXPECT_TRUE(r.metric("constraint_violation_max").has_value());
}

TEST(Divergence, ForceAndPenetrationLimitsNameThePair) {
  Case c = short_case(0.01);
  c.failure.force = 20.0;  // [N]
  SimulationResult r = simulate(*build_model(c));
  EXPECT_EQ(r.termination, Termination::diverged);
  EXPECT_EQ(r.failure_reason.rfind("contact force ", 0), 0u) << r.failure_reason;
  EXPECT_NE(r.failure_reason.find("> 20 N at wheel "), std::string::npos) << r.failure_reason;
  EXPECT_LT(r.end_time, 0.01);

  c = short_case(0.01);
  c.failure.penetration = 1e-6;  // [m]
  r = simulate(*build_model(c));
  EXPECT_EQ(r.termination, Termination::diverged);
  EXPECT_EQ(r.failure_reason.rfind("penetration ", 0), 0u) << r.failure_reason;
  EXPECT_NE(r.failure_reason.find(" m > 1e-06 m at wheel "), std::string::npos) << r.failure_reason;
}

TEST(Divergence, SkippedTooth) {
  // Sleeves soft as rubber: the load turns the wheels through them, past half a lobe.
  Case c = short_case(0.05);
  c.stiffness.model = StiffnessModel::constant;
  c.stiffness.constant = 1e4;  // [N/m^1.5]
  c.failure.penetration = 1.0;
  const SimulationResult r = simulate(*build_model(c));
  EXPECT_EQ(r.termination, Termination::diverged);
  EXPECT_NE(r.failure_reason.find("from its conjugate angle (half a lobe is 0.209 rad)"),
            std::string::npos)
      << r.failure_reason;
  EXPECT_LT(r.end_time, 0.05);
}

TEST(Control, StopFlagAndDeadline) {
  const auto model = build_model(short_case(0.05));
  std::atomic<bool> stop{true};
  RunControl control;
  control.stop = &stop;
  SimulationResult r = simulate(*model, control);
  EXPECT_EQ(r.termination, Termination::stopped);
  EXPECT_LT(r.end_time, 0.003);  // checked every few hundred steps
  EXPECT_EQ(r.metric("converged"), 0.0);

  RunControl late;
  late.deadline = std::chrono::steady_clock::now();
  r = simulate(*model, late);
  EXPECT_EQ(r.termination, Termination::timed_out);
  EXPECT_FALSE(r.failure_reason.empty());

  int calls = 0;
  RunControl progress;
  progress.progress = [&](double t) {
    EXPECT_GT(t, 0.0);
    ++calls;
  };
  simulate(*build_model(short_case(0.01)), progress);
  EXPECT_GE(calls, 1);
}

TEST(Adaptive, Dopri5CountsItsSteps) {
  Case c = short_case(0.002);
  c.solver.integrator = Integrator::dopri5;
  Rows sink;
  RunControl control;
  control.every = 1;
  control.sink = &sink;
  const SimulationResult r = simulate(*build_model(c), control);
  ASSERT_EQ(r.termination, Termination::completed) << r.failure_reason;
  EXPECT_EQ(r.end_time, 0.002);
  const double steps = r.metric("steps").value();
  EXPECT_EQ(sink.rows.size(), steps + 1);
  EXPECT_GE(r.metric("rejected_steps").value(), 1.0);  // the first trial step (dt) is too long
  for (size_t i = 1; i < sink.rows.size(); ++i) ASSERT_GT(sink.rows[i][0], sink.rows[i - 1][0]);
  // A step that cannot be made small enough is a divergence with a reason.
  c.solver.dt_min = 1e-6;
  c.solver.rtol = 1e-12;
  c.solver.atol = 1e-15;
  const SimulationResult d = simulate(*build_model(c));
  EXPECT_EQ(d.termination, Termination::diverged);
  EXPECT_NE(d.failure_reason.find("dt_min"), std::string::npos) << d.failure_reason;
}

TEST(Allocation, NoneInsideAStep) {
  const auto shorter = build_model(short_case(0.002));
  const auto longer = build_model(short_case(0.006));
  auto allocations = [](const Model& m) {
    const long before = g_allocations.load();
    simulate(m);
    return g_allocations.load() - before;
  };
  allocations(*shorter);  // warm-up of function-local statics
  EXPECT_EQ(allocations(*shorter), allocations(*longer));
}


TEST(Simulate, WheelsTurnAtMinusInputOverLobes) {
  // MODEL.md §1: omega_wheel = omega_out = -omega_in/15. Instant start (moving rigidly at
  // 500 rpm), the wheels' angles over 10 ms after 10 ms of settling under the load.
  Case c = short_case(0.02);
  c.drive.ramp_time = 0.0;
  const auto model = build_model(c);
  Rows sink;
  RunControl control;
  control.every = 1;
  control.sink = &sink;
  simulate(*model, control);
  State s(*model);
  const int nq = model->mechanism.coordinates();
  auto angles = [&] {
    return std::array<double, 3>{s.y[3 * Model::kWheel0 + 2], s.y[3 * (Model::kWheel0 + 1) + 2],
                                 s.y[3 * Model::kInput + 2]};
  };
  std::array<double, 3> begin{};
  double spin[2] = {0.0, 0.0};
  while (s.steps < 2000) {
    ASSERT_EQ(step(*model, s), StepOutcome::accepted);
    if (s.steps == 1000) begin = angles();
    if (s.steps > 1000)
      for (int w = 0; w < 2; ++w) spin[w] += s.y[nq + 3 * (Model::kWheel0 + w) + 2] / 1000;
  }
  // simulate() is a loop over step(): the same bits of the recorded angles.
  ASSERT_EQ(sink.rows.size(), 2001u);
  EXPECT_EQ(sink.rows.back()[1], s.y[3 * Model::kInput + 2]);
  EXPECT_EQ(sink.rows.back()[3], s.y[3 * Model::kOutput + 2]);
  const std::array<double, 3> end = angles();
  const double omega_in = 500.0 * 2 * M_PI / 60;
  for (int w = 0; w < 2; ++w) {
    // The elastic twist (about 2e-4 rad) hardly changes over 0.035 rad turned.
    EXPECT_NEAR((end[w] - begin[w]) / (end[2] - begin[2]), -1.0 / 15, 1e-3 / 15) << w;
    EXPECT_NEAR(spin[w], -omega_in / 15, 0.01 * omega_in / 15) << w;
  }
}

}  // namespace
}  // namespace cyclo
