// The paper case, the parametric case and the paper case with the exact contact search, for
// 0.5 s (MODEL.md §8): what statics, kinematics, a quasi-static Hertz load distribution and
// the energy balance say the engine must show, not recorded numbers. Three full
// simulations, one per case, recorded at every step so that the window's statistics can be
// recomputed from the series.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <vector>

#include "engine/simulate.h"

namespace cyclo {
namespace {

// studies/cases/paper.yaml: the defaults (arc_length, fd, h = 1e-2, N = 4000, C = 300).
Case paper_case() {
  return Case{};
}

// The paper's earlier model: parametric discretization, three-point circle, C = 200.
Case parametric_case() {
  Case c;
  c.profile.discretization = Discretization::parametric;
  c.profile.curvature = CurvatureMethod::circle3;
  c.contact.damping = 200.0;
  return c;
}

// The paper case with the deepest point of the continuous profile (MODEL.md §4).
Case exact_case() {
  Case c;
  c.contact.search = ContactSearch::exact;
  return c;
}

// Paper Table 1 and MODEL.md §1, §4, §5.
constexpr double kLoad = 22.0;  // [N m]
constexpr double kLobes = 15.0, kSleeves = 16.0;
constexpr double kEccentricity = 0.0028, kShortWidth = 0.7, kSleeveRadius = 0.006;  // [m], -, [m]
constexpr double kPitchRadius = kEccentricity * kSleeves / kShortWidth;            // R_p [m]
constexpr double kPinCircle = 0.038, kPinSleeveRadius = 0.006;                     // [m]
constexpr double kHoleRadius = kPinSleeveRadius + kEccentricity;                   // r_h [m]
constexpr double kInputSpeed = 500.0 * 2.0 * M_PI / 60.0;                             // [rad/s]
const double kEStar = 2.06e11 / (2 * (1 - 0.3 * 0.3));                             // [Pa]
double hertz(double effective_radius) {
  return 4.0 / 3.0 * kEStar * std::sqrt(effective_radius);
}
// Internal sleeve in its hole, constant curvature: R* = r_s r_h / (r_h - r_s).
const double kInternalStiffness =
    hertz(kPinSleeveRadius * kHoleRadius / (kHoleRadius - kPinSleeveRadius));
// The output's moment of inertia about the axis with its eight internal sleeves on the pins
// (their spin excluded: torque_out takes the forces at the sleeve centres) [kg m^2].
constexpr double kOutputInertia = 1.373e-4 + 8 * 0.048 * kPinCircle * kPinCircle;

// ---- the quasi-static load distribution ------------------------------------------------
// A wheel carrying its share T_w of the load turns by a small angle from its conjugate
// position; each loaded contact penetrates in proportion to its moment arm about the wheel
// centre, delta_k = c a_k, and carries the Hertz force K_k delta_k^1.5; c follows from
// sum K_k (c a_k)^1.5 a_k = T_w. Equal shares of the two wheels; the largest force and
// penetration over a lobe's worth of input angles. The dynamic peaks lie a little above.
struct QuasiStatic {
  double force = 0.0, penetration = 0.0;  // largest over the phases [N], [m]
};

// Internal sleeves: the contact normals are all along the eccentric direction, so pin j at
// angle alpha_j from it has arm R_o sin(alpha_j) (loaded where positive).
QuasiStatic internal_quasi_static(double wheel_torque) {
  QuasiStatic qs;
  for (int i = 0; i < 400; ++i) {
    const double phase = M_PI / 4 * i / 400;
    double sum = 0.0, largest = 0.0;
    for (int j = 0; j < 8; ++j) {
      const double s = std::max(0.0, std::sin(phase + M_PI / 4 * j));
      sum += std::pow(s, 2.5);
      largest = std::max(largest, s);
    }
    const double c15 = wheel_torque / (kInternalStiffness * kPinCircle * sum);  // (R_o dtheta)^1.5
    qs.force = std::max(qs.force, kInternalStiffness * c15 * std::pow(largest, 1.5));
    qs.penetration = std::max(qs.penetration, std::cbrt(c15 * c15) * largest);
  }
  return qs;
}

// External sleeves: a sleeve at its conjugate position sits on the epitrochoid
// R_p e^{it} + e e^{i z_k t} (MODEL.md §1) in the wheel frame; the contact normal is the
// curve's, the wheel's radius there is the epitrochoid's minus q, K is Hertz's.
QuasiStatic external_quasi_static(double wheel_torque) {
  using C = std::complex<double>;
  const C i1(0.0, 1.0);
  auto curve = [&](double t) {
    return kPitchRadius * std::exp(i1 * t) + kEccentricity * std::exp(i1 * kSleeves * t);
  };
  auto d1 = [&](double t) {
    return i1 * (kPitchRadius * std::exp(i1 * t) + kSleeves * kEccentricity * std::exp(i1 * kSleeves * t));
  };
  auto d2 = [&](double t) {
    return -(kPitchRadius * std::exp(i1 * t) +
             kSleeves * kSleeves * kEccentricity * std::exp(i1 * kSleeves * t));
  };
  QuasiStatic qs;
  for (int i = 0; i < 12; ++i) {
    const double phi = 0.1 + 2 * M_PI / kLobes * i / 12;  // cam angle
    const double theta = -(phi + M_PI) / kLobes;          // conjugate wheel angle
    const C centre = kEccentricity * std::exp(i1 * phi);
    std::vector<double> arm, stiffness;
    for (int k = 0; k < 16; ++k) {
      const C s = (kPitchRadius * std::exp(i1 * (2 * M_PI * k / kSleeves)) - centre) *
                  std::exp(-i1 * theta);
      // The curve parameter of the sleeve centre: nearest of a grid, then Newton on |.|^2.
      double t = 0.0, best = 1e9;
      for (int g = 0; g < 4000; ++g) {
        const double tg = 2 * M_PI * g / 4000;
        if (std::abs(curve(tg) - s) < best) best = std::abs(curve(tg) - s), t = tg;
      }
      for (int n = 0; n < 20; ++n) {
        const C r = curve(t) - s;
        t -= (std::conj(r) * d1(t)).real() / (std::norm(d1(t)) + (std::conj(r) * d2(t)).real());
      }
      const C tangent = d1(t) / std::abs(d1(t)), normal = -i1 * tangent;  // outward
      const C a = d1(t), b = d2(t);
      const double rho = std::pow(std::abs(a), 3) / (a.real() * b.imag() - a.imag() * b.real());
      arm.push_back((std::conj(s) * normal).imag());
      stiffness.push_back(hertz(1.0 / (1.0 / (rho - kSleeveRadius) + 1.0 / kSleeveRadius)));
    }
    // A positive lag (the load holds the wheel back, +z) presses where the arm is positive.
    double sum = 0.0;
    for (int k = 0; k < 16; ++k)
      if (arm[k] > 0) sum += stiffness[k] * std::pow(arm[k], 2.5);
    const double c15 = wheel_torque / sum;
    for (int k = 0; k < 16; ++k)
      if (arm[k] > 0) {
        qs.force = std::max(qs.force, stiffness[k] * c15 * std::pow(arm[k], 1.5));
        qs.penetration = std::max(qs.penetration, std::cbrt(c15 * c15) * arm[k]);
      }
  }
  return qs;
}

// The share of a lobe's parameter range (the profile parameter of a sleeve at its conjugate
// position, t = sleeve angle - wheel angle, sweeps it at the constant rate omega_in/z_s)
// where the exact curvature radius |R| = |R_epitrochoid - q| exceeds r_max, within the
// loaded half (positive moment arm): around the two inflection points of each lobe.
double bounded_share_of_loaded_lobe(double r_max) {
  using C = std::complex<double>;
  const C i1(0.0, 1.0);
  const int n = 1'000'000;
  long loaded = 0, bounded = 0;
  for (int j = 0; j < n; ++j) {
    const double t = 2 * M_PI / kLobes * (j + 0.5) / n;
    const C p = kPitchRadius * std::exp(i1 * t) + kEccentricity * std::exp(i1 * kSleeves * t);
    const C a = i1 * (kPitchRadius * std::exp(i1 * t) +
                      kSleeves * kEccentricity * std::exp(i1 * kSleeves * t));
    const C b = -(kPitchRadius * std::exp(i1 * t) +
                  kSleeves * kSleeves * kEccentricity * std::exp(i1 * kSleeves * t));
    const double rho = std::pow(std::abs(a), 3) / (a.real() * b.imag() - a.imag() * b.real());
    const C normal = -i1 * a / std::abs(a);
    if ((std::conj(p) * normal).imag() <= 0.0) continue;
    ++loaded;
    bounded += std::abs(rho - kSleeveRadius) > r_max;
  }
  return static_cast<double>(bounded) / loaded;
}

// ---- the run -------------------------------------------------------------------------

// The summary channels of every row (engine/simulate.h), kept from the row before the
// metrics window on.
enum Column { kT, kPhiIn, kOmegaIn, kPhiOut, kOmegaOut, kTorqueIn, kTorqueOut, kHousing,
              kPowerIn, kPowerOut, kColumns };
struct Series : SeriesSink {
  explicit Series(double begin) : window_begin(begin) {}
  void columns(std::span<const std::string>) override {}
  void row(std::span<const double> v) override {
    if (v[kT] < window_begin - 2e-5) return;
    std::array<double, kColumns> r;
    std::copy_n(v.begin(), kColumns, r.begin());
    rows.push_back(r);
  }
  double window_begin;
  std::vector<std::array<double, kColumns>> rows;
};

struct RecordedRun {
  explicit RecordedRun(const Case& c) : series(c.metrics.window[0]) {
    RunControl control;
    control.every = 1;
    control.sink = &series;
    result = simulate(*build_model(c), control);
  }
  Series series;
  SimulationResult result;
};

// The checks of MODEL.md §8 on one result. ctest runs each TEST in its own process, so
// each case is one TEST (one simulation) with its checks in these named parts.
class PhysicsChecks {
 public:
  PhysicsChecks(const RecordedRun& run, ContactSearch search)
      : r_(run.result), rows_(run.series.rows), exact_(search == ContactSearch::exact) {
    // The window's rows as MetricsAccumulator takes them: t in [0.25, 0.5], equal steps.
    for (size_t i = 0; i < rows_.size(); ++i)
      if (rows_[i][kT] >= 0.25) {
        if (first_ == 0) first_ = i;
        ++count_;
      }
  }
  double m(const char* name) const {
    const std::optional<double> v = r_.metric(name);
    EXPECT_TRUE(v.has_value()) << name;
    return v.value_or(NAN);
  }
  double window_mean(Column c) const {
    double sum = 0.0;
    for (size_t i = first_; i < first_ + count_; ++i) sum += rows_[i][c];
    return sum / count_;
  }

  void runs_to_the_end() const {
    SCOPED_TRACE("runs to the end");
    EXPECT_EQ(r_.termination, Termination::completed) << r_.failure_reason;
    EXPECT_EQ(r_.end_time, 0.5);
    EXPECT_EQ(m("converged"), 1.0);
    EXPECT_EQ(m("convergence_time"), 0.5);
    EXPECT_EQ(m("steps"), 50000.0);
    EXPECT_EQ(m("rejected_steps"), 0.0);
    // Acceleration-level constraints drift (no Baumgarte by default): the driver by the
    // trapezoid error of RK2 on the ramp, h^2 omega / T^2 = 1.3e-7 rad/s after it.
    EXPECT_LT(m("constraint_violation_max"), 1e-6);
    ASSERT_EQ(count_, 25001u);  // the window's rows, 0.25 s to 0.5 s at 1e-5 s
    EXPECT_EQ(rows_[first_ + count_ - 1][kT], 0.5);
  }

  void kinematic_ratio() const {
    SCOPED_TRACE("kinematic ratio");
    // omega_out = -omega_in / z_s. The angles over the window: the output lags its rigid
    // position only by the elastic twist, about 1.9e-4 rad and nearly constant under the
    // constant load, against 0.87 rad turned; 5e-5 is a quarter of that twist.
    const auto& a = rows_[first_];
    const auto& b = rows_[first_ + count_ - 1];
    EXPECT_NEAR((b[kPhiOut] - a[kPhiOut]) / (b[kPhiIn] - a[kPhiIn]), -1.0 / kLobes, 5e-5 / kLobes);
    // The metric is that ratio from the start of the window's first step (MODEL.md §7); a
    // mean of end-of-step speeds would be biased by RK2 by about 0.1%. It lies within
    // 1e-5 of -1/15: the elastic twist changes between the window's ends by a few 1e-6 rad
    // of the output's 0.87 (paper case: 3e-6 relative).
    const auto& before = rows_[first_ - 1];
    EXPECT_NEAR(m("speed_ratio"), (b[kPhiOut] - before[kPhiOut]) / (b[kPhiIn] - before[kPhiIn]),
                1e-14);
    EXPECT_NEAR(m("speed_ratio"), -1.0 / kLobes, 1e-5 / kLobes);
    // After the ramp the driver holds the input speed (its drift is below 1e-6 rad/s).
    for (size_t i = first_; i < first_ + count_; ++i)
      ASSERT_NEAR(rows_[i][kOmegaIn], kInputSpeed, 1e-6) << rows_[i][kT];
  }

  void statics_of_the_torques() const {
    SCOPED_TRACE("statics of the torques");
    // The output's moment balance with stage-averaged torques (MODEL.md §6): the window's
    // sum of h (torque_out - load) is the change of the output's angular momentum, -I dw,
    // from the row before the window to its last one. It holds up to the joints' drift
    // (acceleration-level constraints, no Baumgarte): sleeve centres a few 1e-8 m off
    // their pins under 8 x 150 N, a few 1e-5 N m. Stage-1 sampling would miss by 0.2 N m.
    const double d_omega = rows_[first_ + count_ - 1][kOmegaOut] - rows_[first_ - 1][kOmegaOut];
    const double window = count_ * 1e-5;
    EXPECT_NEAR(m("torque_out_mean") - kLoad, -kOutputInertia * d_omega / window, 1e-4);
    EXPECT_NEAR(m("torque_out_mean"), kLoad, 0.005 * kLoad);  // MODEL.md §8
    // The whole gearbox: housing = load + input torque, up to the change of every body's
    // angular momentum over the window (speed ripples of 0.02 rad/s on 2e-3 kg m^2 in
    // 0.25 s: about 2e-4 N m).
    EXPECT_NEAR(m("housing_moment_mean"), m("torque_out_mean") + m("torque_in_mean"), 1e-3);
    // Input torque: 22/15 at efficiency 1, above it with losses; the independent reduced
    // model of MODEL.md §6 gives about 1.50 N m.
    EXPECT_GT(m("torque_in_mean"), kLoad / kLobes);
    EXPECT_NEAR(m("torque_in_mean"), 1.50, 0.015);
    EXPECT_GT(m("torque_out_min"), 0.0);  // the load never drives the gearbox backwards
    EXPECT_GT(m("torque_out_p2p"), 0.0);  // the torque ripple exists
    // The statistics are those of the recorded series (equal steps: plain means).
    const double mean = window_mean(kTorqueOut);
    double var = 0.0, square = 0.0;
    for (size_t i = first_; i < first_ + count_; ++i) {
      const double x = rows_[i][kTorqueOut];
      var += (x - mean) * (x - mean), square += x * x;
    }
    EXPECT_NEAR(m("torque_out_mean"), mean, 1e-12 * kLoad);
    EXPECT_NEAR(m("torque_out_std"), std::sqrt(var / count_), 1e-9 * m("torque_out_std"));
    EXPECT_NEAR(m("torque_out_rms"), std::sqrt(square / count_), 1e-12 * kLoad);
    EXPECT_NEAR(m("torque_in_mean"), window_mean(kTorqueIn), 1e-12 * kLoad);
  }

  void power_balance() const {
    SCOPED_TRACE("power balance");
    const double eta = m("efficiency");
    // mean(power_out) / mean(power_in), from the series.
    EXPECT_NEAR(eta, window_mean(kPowerOut) / window_mean(kPowerIn), 1e-12);
    // The input speed is held constant, so power_in = omega_in torque_in, and with
    // omega_out = -omega_in/15 the efficiency is T_out / (15 T_in) up to the covariance of
    // the torque and speed ripples (std 0.3 N m x 0.01 rad/s: below 1e-4).
    EXPECT_NEAR(window_mean(kPowerIn), kInputSpeed * m("torque_in_mean"), 1e-6 * window_mean(kPowerIn));
    EXPECT_NEAR(eta, m("torque_out_mean") / (kLobes * m("torque_in_mean")), 3e-4);
    // The independent model of MODEL.md §6 loses about 2%, mostly to friction.
    EXPECT_GT(eta, 0.975);
    EXPECT_LT(eta, 0.985);
    // The energy balance closes to well under the 2% it accounts for: an error of a tenth
    // of the losses (2e-3) would misstate the efficiency.
    EXPECT_LT(m("energy_balance_error"), 2e-3);
    // The largest elastic energy is the internal pair's at the deepest internal penetration
    // (K constant there; F delta internal, 160 N x 3.9 um, beats external, 110 N x 3.5 um).
    EXPECT_NEAR(m("energy_elastic_peak"),
                kInternalStiffness / 2.5 * std::pow(m("penetration_int_peak"), 2.5),
                1e-9 * m("energy_elastic_peak"));
    // The window's losses, (P_in - P_out) 0.25 s, are shared by about 100 contacts (48 pairs,
    // each engaged once per input turn, 2.1 turns); one contact lasts at most a turn while
    // about 24 pairs carry load: its share lies between 1/200 and 1/16.
    const double losses = (window_mean(kPowerIn) - window_mean(kPowerOut)) * count_ * 1e-5;
    EXPECT_GT(m("energy_dissipated_peak"), losses / 200);
    EXPECT_LT(m("energy_dissipated_peak"), losses / 16);
  }

  void contact_magnitudes() const {
    SCOPED_TRACE("contact magnitudes");
    // Quasi-static Hertz load distribution with half the load per wheel (about 104 N and
    // 3.4 um external, 157 N and 3.9 um internal): the dynamic peaks up to 25% above it.
    // Each sleeve is loaded by one wheel at a time (the wheels' loaded sides are opposite).
    const QuasiStatic ext = external_quasi_static(kLoad / 2);
    const QuasiStatic in = internal_quasi_static(kLoad / 2);
    EXPECT_GT(m("force_ext_peak"), 0.95 * ext.force);
    EXPECT_LT(m("force_ext_peak"), 1.25 * ext.force);
    EXPECT_GT(m("force_int_peak"), 0.95 * in.force);
    EXPECT_LT(m("force_int_peak"), 1.25 * in.force);
    EXPECT_GT(m("penetration_ext_peak"), 0.95 * ext.penetration);
    EXPECT_LT(m("penetration_ext_peak"), 1.2 * ext.penetration);
    EXPECT_GT(m("penetration_int_peak"), 0.95 * in.penetration);
    EXPECT_LT(m("penetration_int_peak"), 1.2 * in.penetration);
    // Internal: the peak force and the peak penetration are one Hertz contact,
    // delta = (F/K)^(2/3) (damping and friction add well under 1%).
    EXPECT_NEAR(m("penetration_int_peak"), std::cbrt(std::pow(m("force_int_peak") / kInternalStiffness, 2)),
                0.01 * m("penetration_int_peak"));
    // Stiffness over active contacts: the softest point is the lobe tip, the epitrochoid's
    // smallest convex radius 0.01312 m less q; the stiffest the concave flank, |R| = 0.00656
    // m (exact curvature: 4.0e10; fd at h = 1e-2 overshoots there, 1/R* = 1/q - 1/|R| being
    // a small difference).
    EXPECT_NEAR(m("stiffness_min"), hertz(1.0 / (1.0 / (0.01312 - kSleeveRadius) + 1.0 / kSleeveRadius)),
                0.005 * m("stiffness_min"));
    const double stiffest = hertz(1.0 / (1.0 / kSleeveRadius - 1.0 / 0.00656));
    EXPECT_GT(m("stiffness_max"), 0.99 * stiffest);
    EXPECT_LT(m("stiffness_max"), 1.2 * stiffest);
    // R_max = 1 m binds where |R| > 1 m or the concave |R| comes within 0.6% of q; neither
    // discretization has such a point (largest |R| 0.5-0.75 m next to the inflections,
    // concave |R| >= 0.00656 m), and the internal R* is 0.019 m.
    if (!exact_) {
      EXPECT_EQ(m("radius_bounded_share"), 0.0);
      return;
    }
    // The exact radius passes through +-infinity at the inflection points, both in the
    // loaded half of the lobe: |R| > 1 m over 0.15% of it. Contacts last beyond the loaded
    // half (a third longer here), which dilutes the share, but not to half of it.
    const double geometric = bounded_share_of_loaded_lobe(1.0);
    EXPECT_NEAR(geometric, 0.00154, 0.00002);
    EXPECT_LE(m("radius_bounded_share"), geometric);
    EXPECT_GE(m("radius_bounded_share"), 0.5 * geometric);
  }

  void all() const {
    runs_to_the_end();
    if (count_ == 0 || first_ == 0) return;
    kinematic_ratio();
    statics_of_the_torques();
    power_balance();
    contact_magnitudes();
  }
 private:
  const SimulationResult& r_;
  const std::vector<std::array<double, kColumns>>& rows_;
  bool exact_;  // contact.search: exact
  size_t first_ = 0, count_ = 0;
};

TEST(Physics, PaperCase) {
  const RecordedRun run(paper_case());
  const PhysicsChecks checks(run, ContactSearch::window);
  checks.all();
}

TEST(Physics, ExactCase) {
  const RecordedRun run(exact_case());
  const PhysicsChecks checks(run, ContactSearch::exact);
  checks.all();
  // The exact curvature at the concave extreme of the flank.
  EXPECT_NEAR(checks.m("stiffness_max"), hertz(1.0 / (1.0 / kSleeveRadius - 1.0 / 0.00656)),
              0.005 * checks.m("stiffness_max"));
}

TEST(Physics, ParametricCase) {
  const RecordedRun run(parametric_case());
  const PhysicsChecks checks(run, ContactSearch::window);
  checks.all();
  // circle3 on 4000 points follows the exact curvature.
  EXPECT_NEAR(checks.m("stiffness_max"), hertz(1.0 / (1.0 / kSleeveRadius - 1.0 / 0.00656)),
              0.01 * checks.m("stiffness_max"));
}

}  // namespace
}  // namespace cyclo
