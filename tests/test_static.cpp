// The static analysis and the rigid geometry (MODEL.md §11, engine/static.h) against the
// quasi-static Hertz load distribution (tests/quasi_static.h, no engine code), statics and
// geometry; the wind-up against a frictionless dynamic run; manufacturing errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/model.h"
#include "engine/recording.h"
#include "engine/simulate.h"
#include "engine/static.h"
#include "runner/case_file.h"
#include "tests/quasi_static.h"

namespace cyclo {
namespace {

using namespace quasi;

Case static_case(double load, double input_angle = 0.0) {
  Case c;
  c.analysis = Analysis::static_;
  c.load.torque = load;
  c.static_.input_angle = input_angle;
  return c;
}

double metric(const SimulationResult& r, const char* name) {
  const std::optional<double> v = r.metric(name);
  EXPECT_TRUE(v.has_value()) << name;
  return v.value_or(NAN);
}

TEST(Static, IdealGearboxAgreesWithTheQuasiStaticHertzModel) {
  // At 22 N m and phi_in = 0 the independent model winds up by about 37 arcsec.
  EXPECT_NEAR(wind_up(0.0, 22.0) * kArcsec, 37.0, 1.0);
  for (double T : {5.0, 11.0, 22.0}) {
    SCOPED_TRACE(T);
    const auto model = build_model(static_case(T));
    const SimulationResult r = static_analysis(*model);
    ASSERT_EQ(r.termination, Termination::completed) << r.failure_reason;
    const double expected = wind_up(0.0, T) * kArcsec;
    EXPECT_NEAR(metric(r, "te_mean"), expected, 0.05 * expected);
    const Distribution d = distribute(conjugate_sleeves(0.0), 0.5 * T);
    EXPECT_NEAR(metric(r, "sleeves_in_contact_mean"), d.contacts, 1.0);
    EXPECT_NEAR(metric(r, "sleeves_in_contact_min"), d.contacts, 1.0);
    EXPECT_NEAR(metric(r, "load_share_max"), d.largest_share, 0.05 * d.largest_share);
    // Statics: the output balances the load; virtual work of the rigid mechanism holds the
    // input at T / z_s (the elastic twist changes it by its relative size, 1e-4); the housing
    // takes both.
    EXPECT_NEAR(metric(r, "torque_out_mean"), T, static_tolerance(T));
    EXPECT_NEAR(metric(r, "torque_in_mean"), T / kLobes, 1e-3 * T / kLobes);
    EXPECT_NEAR(metric(r, "housing_moment_mean"), metric(r, "torque_out_mean") + metric(r, "torque_in_mean"),
                1e-9 * T);
    // The largest forces of the distribution at this phase (the peaks over all phases are
    // test_physics').
    double largest = 0.0;
    for (double f : d.force) largest = std::max(largest, f);
    EXPECT_NEAR(metric(r, "force_ext_peak"), largest, 0.05 * largest);
    // The transient's metrics mean nothing here.
    for (const char* name : {"te_p2p", "te_rms", "speed_ratio", "efficiency", "torque_out_std",
                             "steps", "energy_balance_error"})
      EXPECT_FALSE(r.metric(name).has_value()) << name;
    // The curve of this T: the slope between T/2 and T, the lost motion between +-3% of T
    // (no backlash: both ends elastic).
    const double slope = 0.5 * T / ((wind_up(0.0, T) - wind_up(0.0, 0.5 * T)) * kArcmin);
    EXPECT_NEAR(metric(r, "torsional_stiffness"), slope, 0.05 * slope);
    const double lost = 2 * wind_up(0.0, 0.03 * T) * kArcmin;
    EXPECT_NEAR(metric(r, "lost_motion"), lost, 0.05 * lost);
    EXPECT_LT(metric(r, "lost_motion_rigid"), 1e-6);
  }
}

TEST(Static, ReversedLoadIsTheMirrorImage) {
  const SimulationResult up = static_analysis(*build_model(static_case(22.0)));
  const SimulationResult down = static_analysis(*build_model(static_case(-22.0)));
  EXPECT_NEAR(metric(down, "te_mean"), -metric(up, "te_mean"), 1e-6 * metric(up, "te_mean"));
  EXPECT_NEAR(metric(down, "torque_in_mean"), -metric(up, "torque_in_mean"), 1e-6);
  EXPECT_NEAR(metric(down, "te_mean"), wind_up(0.0, -22.0) * kArcsec, 0.05 * 37);
}

TEST(Static, EquilibriumConvergesToItsStatedResidual) {
  const auto model = build_model(static_case(22.0));
  for (double phi : {0.0, 0.1, 1.0, -2.5}) {
    const Equilibrium e = static_equilibrium(*model, phi, 22.0);
    EXPECT_TRUE(e.converged) << phi << ": " << e.problem;
    EXPECT_LE(e.residual, static_tolerance(22.0)) << phi;
  }
  // No load: the conjugate position, nothing pressed.
  const Equilibrium zero = static_equilibrium(*model, 0.3, 0.0);
  EXPECT_TRUE(zero.converged);
  EXPECT_NEAR(zero.pose.output, -0.3 / kLobes, 1e-12);
}

// The frictionless dynamic run's mean transmission error is the static wind-up averaged
// over a sleeve period of the input angle (2 pi / 16).
TEST(Static, WindUpIsTheFrictionlessDynamicRunsMean) {
  std::vector<double> te;
  const auto model = build_model(static_case(22.0));
  for (int i = 0; i < 16; ++i) {
    const double phi = 2 * M_PI / 16 * i / 16;
    const Equilibrium e = static_equilibrium(*model, phi, 22.0);
    ASSERT_TRUE(e.converged) << e.problem;
    te.push_back((e.pose.output + phi / kLobes) * kArcsec);
  }
  double mean = 0.0;
  for (double x : te) mean += x / te.size();
  const auto [lo, hi] = std::minmax_element(te.begin(), te.end());
  EXPECT_GT((*hi - *lo) / mean, 0.005);  // it varies with the input angle, by about 2%
  EXPECT_LT((*hi - *lo) / mean, 0.04);
  Case c;
  c.contact.search = ContactSearch::exact;
  c.contact.friction.mu = 0.0;
  c.contact.damping_depth = 1e-9;
  const SimulationResult r = simulate(*build_model(c));
  ASSERT_EQ(r.termination, Termination::completed) << r.failure_reason;
  EXPECT_NEAR(metric(r, "te_mean"), mean, 0.03 * mean);
  // The dynamic ripple exists; the largest load share lies near the static one.
  EXPECT_GT(metric(r, "te_p2p"), 0.0);
  EXPECT_NEAR(metric(r, "te_rms"), 0.0, 0.02 * mean);
}

// With backlash the lost motion is the rigid dead zone plus the Hertz deformation of the
// contacts that close at each of its edges under 3% of T.
TEST(Static, LostMotionIsTheRigidDeadZonePlusTheHertzDeformationAtItsEdges) {
  const double dq = 2e-5, T = 22.0;
  Case c = static_case(T);
  c.gearbox.backlash.equidistant = dq;
  const auto model = build_model(c);
  const SimulationResult r = static_analysis(*model);
  ASSERT_EQ(r.termination, Termination::completed) << r.failure_reason;
  const double rigid = metric(r, "lost_motion_rigid"), lost = metric(r, "lost_motion");
  EXPECT_GE(rigid, 2.5);
  // Geometry, to first order: every gap is dq at the conjugate position and closes at the
  // rate of its arm; the longest arm is the wheel's pitch radius e z_s.
  EXPECT_NEAR(rigid, 2 * dq / (kEccentricity * kLobes) * kArcmin, 0.01 * rigid);
  const RigidRange range = rigid_range(*model, 0.0);
  ASSERT_TRUE(range.problem.empty()) << range.problem;
  EXPECT_NEAR(range.width() * kArcmin, rigid, 1e-9 * rigid);
  // Each edge: the quasi-static Hertz model on the external contacts the rigid search found
  // there, per wheel half of 3% of T, and the pins' turn.
  double elastic = 0.0;
  for (const RigidEdge* edge : {&range.low, &range.high}) {
    const double sign = edge == &range.high ? 1.0 : -1.0;
    for (int w = 0; w < 2; ++w) {
      const std::vector<SleeveContact> all = conjugate_sleeves(w * M_PI, dq);
      std::vector<SleeveContact> touching;
      int longest = 0;
      for (int k = 0; k < 16; ++k) {
        if (sign * all[k].arm > sign * all[longest].arm) longest = k;
        if (std::find(edge->pairs.begin(), edge->pairs.end(), 16 * w + k) != edge->pairs.end())
          touching.push_back({sign * all[k].arm, all[k].stiffness});
      }
      ASSERT_FALSE(touching.empty()) << "wheel " << w + 1;
      // The first to close is the sleeve of the longest arm.
      EXPECT_NE(std::find(edge->pairs.begin(), edge->pairs.end(), 16 * w + longest), edge->pairs.end());
      std::vector<double> arms = pin_arms(0.0);
      for (double& a : arms) a *= sign;
      elastic += 0.5 * (distribute(touching, 0.015 * T).rotation + pin_rotation(arms, 0.015 * T));
    }
  }
  EXPECT_NEAR(lost - rigid, elastic * kArcmin, 0.05 * elastic * kArcmin);
}

TEST(Rigid, NoBacklashLeavesNoDeadZoneAndHolesTurnTheOutputFreely) {
  const auto model = build_model(static_case(22.0));
  const RigidRange r = rigid_range(*model, 0.4);
  ASSERT_TRUE(r.problem.empty()) << r.problem;
  EXPECT_LT(r.width(), 1e-9);
  EXPECT_NEAR(r.low.output_angle, -0.4 / kLobes, 1e-9);
  // A hole clearance c lets each wheel turn against the output by about c / R_o either way
  // (the pins whose arm is the whole pin circle), so the output by twice that.
  Case c = static_case(22.0);
  c.gearbox.output.hole_clearance = 1e-5;
  const RigidRange h = rigid_range(*build_model(c), 0.0);
  ASSERT_TRUE(h.problem.empty()) << h.problem;
  EXPECT_NEAR(h.width(), 2 * 1e-5 / kPinCircle, 0.05 * 2 * 1e-5 / kPinCircle);
}

// ---- manufacturing errors ----------------------------------------------------------------

TEST(Errors, ZeroErrorsAreTheNominalGearboxBitForBit) {
  Case zero;
  zero.gearbox.errors.sleeve_radius.values = std::vector<double>(16, 0.0);
  zero.gearbox.errors.sleeve_radial.values = {0.0};
  zero.gearbox.errors.sleeve_tangential.values = {-0.0};
  zero.gearbox.errors.eccentricity = 0.0;
  zero.gearbox.errors.phase = 0.0;
  EXPECT_EQ(job_hash(zero), job_hash(Case{}));
  EXPECT_EQ(case_json(zero), case_json(Case{}));
  for (Case* c : {&zero}) {
    c->solver.t_end = 0.01;
    c->metrics.window = {0.005, 0.01};
  }
  Case nominal;
  nominal.solver.t_end = 0.01;
  nominal.metrics.window = {0.005, 0.01};
  const SimulationResult a = simulate(*build_model(nominal)), b = simulate(*build_model(zero));
  EXPECT_EQ(a.series_fingerprint, b.series_fingerprint);
  ASSERT_EQ(a.metrics.size(), b.metrics.size());
  for (size_t i = 0; i < a.metrics.size(); ++i) EXPECT_EQ(a.metrics[i], b.metrics[i]) << i;
}

// The largest force of external sleeve k over one input revolution in the static analysis.
double peak_sleeve_force(const Case& c, int k, double load) {
  const auto model = build_model(c);
  double peak = 0.0;
  Pose pose;
  for (int i = 0; i < 96; ++i) {
    const double phi = 2 * M_PI * i / 96;
    Evaluation e(*model);
    const Equilibrium eq = static_equilibrium(*model, phi, load, nullptr, &e);
    EXPECT_TRUE(eq.converged) << eq.problem;
    peak = std::max(peak, e.sleeve_force[k].norm());
  }
  return peak;
}

TEST(Errors, ALargerSleeveCarriesMore) {
  Case c = static_case(22.0);
  c.gearbox.backlash.equidistant = 5e-6;
  const double nominal = peak_sleeve_force(c, 3, 22.0);
  c.gearbox.errors.sleeve_radius.values = std::vector<double>(16, 0.0);
  c.gearbox.errors.sleeve_radius.values[3] = 3e-6;
  const double larger = peak_sleeve_force(c, 3, 22.0);
  EXPECT_GT(larger, 1.2 * nominal) << nominal << " N -> " << larger << " N";
  // And in the dynamic run over one input revolution (the window search; the assembly
  // leaves the wheels where they were, the gaps being larger than the error).
  auto dynamic_peak = [](Case d) {
    d.analysis = Analysis::dynamic;
    d.drive.ramp_time = 0.0;
    d.solver.t_end = 0.15;
    d.metrics.window = {0.02, 0.15};
    struct Peak : SeriesSink {
      void columns(std::span<const std::string> n) override {
        column = std::find(n.begin(), n.end(), "force_ext_04") - n.begin();
      }
      void row(std::span<const double> v) override {
        if (v[0] >= 0.02) peak = std::max(peak, v[column]);
      }
      size_t column = 0;
      double peak = 0.0;
    } sink;
    RunControl rc;
    rc.every = 1;
    rc.sink = &sink;
    const SimulationResult r = simulate(*build_model(d), rc);
    EXPECT_EQ(r.termination, Termination::completed) << r.failure_reason;
    return sink.peak;
  };
  Case n = c;
  n.gearbox.errors.sleeve_radius.values.clear();
  const double dyn_nominal = dynamic_peak(n), dyn_larger = dynamic_peak(c);
  EXPECT_GT(dyn_larger, 1.1 * dyn_nominal) << dyn_nominal << " N -> " << dyn_larger << " N";
}

// The first row of a short run: its largest penetrations and its transmission error.
struct FirstRow : SeriesSink {
  void columns(std::span<const std::string>) override {}
  void row(std::span<const double> v) override {
    if (rows++ == 0) ext = v[kPenetrationExtMax], in = v[kPenetrationIntMax], te = v[kTe];
  }
  int rows = 0;
  double ext = 1.0, in = 1.0, te = 1.0;
};
FirstRow first_row(Case c) {
  c.solver.t_end = 1e-4;
  c.metrics.window = {0.0, 1e-4};
  FirstRow first;
  RunControl rc;
  rc.sink = &first;
  simulate(*build_model(c), rc);
  return first;
}

TEST(Errors, TheAssemblyTurnsTheWheelsOutOfPenetration) {
  // A sleeve 8 um larger than the 5 um backlash: each wheel turns until it just touches it,
  // the two in opposite directions (they touch it on opposite flanks), which the holes'
  // clearance lets them do while the output stays.
  Case c;
  c.gearbox.backlash.equidistant = 5e-6;
  c.gearbox.output.hole_clearance = 5e-6;
  c.gearbox.errors.sleeve_radius.values = std::vector<double>(16, 0.0);
  c.gearbox.errors.sleeve_radius.values[5] = 8e-6;
  const auto model = build_model(c);
  ASSERT_TRUE(model->assembly_problem.empty()) << model->assembly_problem;
  std::array<double, kWheels> turn;
  for (int w = 0; w < kWheels; ++w)
    turn[w] = model->initial_state[3 * (Model::kWheel0 + w) + 2] - model->wheel_angle0[w];
  EXPECT_GT(std::abs(turn[0]), 1e-5);
  EXPECT_LT(turn[0] * turn[1], 0.0);
  FirstRow first = first_row(c);
  EXPECT_LE(first.ext, 1e-12);
  EXPECT_LE(first.in, 1e-12);
  // Every sleeve 10 um along its circle with 5 um of backlash: the ring of sleeves turned,
  // so the wheels and the output turn with it, and the transmission error counts from there.
  Case ring;
  ring.gearbox.backlash.equidistant = 5e-6;
  ring.gearbox.errors.sleeve_tangential.values = {1e-5};
  const auto turned = build_model(ring);
  ASSERT_TRUE(turned->assembly_problem.empty()) << turned->assembly_problem;
  EXPECT_GT(turned->te_reference, 0.0);
  first = first_row(ring);
  EXPECT_LE(first.ext, 1e-12);
  EXPECT_LE(first.in, 1e-12);
  EXPECT_EQ(first.te, 0.0);
  // A sleeve larger than no backlash at all cannot be assembled: a result at t = 0.
  Case tight;
  tight.gearbox.errors.sleeve_radius.values = {0.0, 1e-6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                               0.0, 0.0,  0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  const SimulationResult r = simulate(*build_model(tight));
  EXPECT_EQ(r.termination, Termination::diverged);
  EXPECT_EQ(r.end_time, 0.0);
  EXPECT_NE(r.failure_reason.find("no assembly without penetration"), std::string::npos)
      << r.failure_reason;
  EXPECT_EQ(r.metric("converged"), 0.0);
}

TEST(Errors, PhaseAndEccentricityErrorsEatTheBacklash) {
  // Wheel 2's cam turned by dpsi asks for its wheel dpsi / z_s away from where the pins
  // hold it; a larger cam eccentricity presses both wheels outwards. Both narrow the dead
  // zone of the backlash, and share the load unequally.
  Case c = static_case(22.0);
  c.gearbox.backlash.equidistant = 2e-5;
  c.gearbox.output.hole_clearance = 4e-6;
  const double nominal = rigid_range(*build_model(c), 0.0).width();
  c.gearbox.errors.phase = 1e-3;
  const double phased = rigid_range(*build_model(c), 0.0).width();
  EXPECT_LT(phased, nominal);
  c.gearbox.errors.phase = 0.0;
  c.gearbox.errors.eccentricity = 3e-6;
  const double eccentric = rigid_range(*build_model(c), 0.0).width();
  EXPECT_LT(eccentric, nominal);
  const SimulationResult r = static_analysis(*build_model(c));
  EXPECT_EQ(r.termination, Termination::completed) << r.failure_reason;
}

}  // namespace
}  // namespace cyclo
