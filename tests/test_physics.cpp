// The paper case and the parametric case for 0.5 s (MODEL.md §8): what statics,
// kinematics and the energy balance say the engine must show, not recorded numbers.
// Two full simulations, one per case.
#include <gtest/gtest.h>

#include <cmath>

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

constexpr double kLoad = 22.0;   // [N m]
constexpr double kLobes = 15.0;  // z_s

// The checks of MODEL.md §8 on one result. ctest runs each TEST in its own process, so
// each case is one TEST (one simulation) with its checks in these named parts.
class PhysicsChecks {
 public:
  explicit PhysicsChecks(const SimulationResult& r) : r_(r) {}
  double m(const char* name) const {
    const std::optional<double> v = r_.metric(name);
    EXPECT_TRUE(v.has_value()) << name;
    return v.value_or(NAN);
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
  }

  void kinematic_ratio() const {
    SCOPED_TRACE("kinematic ratio");
    // omega_wheel = omega_out = -omega_in / z_s.
    EXPECT_NEAR(m("speed_ratio"), -1.0 / kLobes, 0.002 / kLobes);
  }

  void statics_of_the_torques() const {
    SCOPED_TRACE("statics of the torques");
    // The output shaft's moment balance: mean contact moment = load. With stage-averaged
    // recording it holds to the change of angular momentum over the window (far below 0.5%).
    EXPECT_NEAR(m("torque_out_mean"), kLoad, 0.005 * kLoad);
    EXPECT_NEAR(m("torque_out_mean"), kLoad, 0.01);
    // The whole gearbox: housing = load + input torque = 22 * 16/15 at efficiency 1.
    EXPECT_NEAR(m("housing_moment_mean"), kLoad * 16.0 / 15.0, 0.01 * kLoad * 16.0 / 15.0);
    // Input torque: 22/15 at efficiency 1, a little above with the losses.
    EXPECT_GT(m("torque_in_mean"), 1.46);
    EXPECT_LT(m("torque_in_mean"), 1.60);
    EXPECT_GT(m("torque_out_min"), 0.0);  // the load never drives the gearbox backwards
    EXPECT_GT(m("torque_out_p2p"), 0.0);  // the torque ripple exists
    EXPECT_NEAR(
        m("torque_out_rms") * m("torque_out_rms"),
        m("torque_out_mean") * m("torque_out_mean") + m("torque_out_std") * m("torque_out_std"),
        1e-9 * kLoad * kLoad);
  }

  void power_balance() const {
    SCOPED_TRACE("power balance");
    EXPECT_LT(m("energy_balance_error"), 0.01);
    const double eta = m("efficiency");
    EXPECT_GT(eta, 0.95);
    EXPECT_LT(eta, 1.0);  // damping and friction only take energy out
    // efficiency = (T_out omega_out)/(T_in omega_in), with omega_out/omega_in = 1/15.
    EXPECT_NEAR(eta, m("torque_out_mean") / (kLobes * m("torque_in_mean")), 0.005 * eta);
    EXPECT_GT(m("energy_dissipated_peak"), 0.0);
    EXPECT_GT(m("energy_elastic_peak"), 0.0);
  }

  void contact_magnitudes() const {
    SCOPED_TRACE("contact magnitudes");
    // Peak sleeve forces of a few hundred newtons, micrometre penetrations.
    for (const char* f : {"force_ext_peak", "force_int_peak"}) {
      EXPECT_GT(m(f), 50.0) << f;
      EXPECT_LT(m(f), 1000.0) << f;
    }
    for (const char* p : {"penetration_ext_peak", "penetration_int_peak"}) {
      EXPECT_GT(m(p), 0.5e-6) << p;
      EXPECT_LT(m(p), 50e-6) << p;
    }
    // Hertz: K = 4/3 E* sqrt(R*), R* at most r_max = 1 m.
    const double e_star = 2.06e11 / (2 * (1 - 0.3 * 0.3));
    EXPECT_GT(m("stiffness_min"), 4.0 / 3.0 * e_star * std::sqrt(1e-3));
    EXPECT_LE(m("stiffness_max"), 4.0 / 3.0 * e_star * std::sqrt(1.0));
    EXPECT_GE(m("radius_bounded_share"), 0.0);
    EXPECT_LE(m("radius_bounded_share"), 1.0);
  }

  void all() const {
    runs_to_the_end();
    kinematic_ratio();
    statics_of_the_torques();
    power_balance();
    contact_magnitudes();
  }

 private:
  const SimulationResult& r_;
};

TEST(Physics, PaperCase) {
  PhysicsChecks(simulate(*build_model(paper_case()))).all();
}

TEST(Physics, ParametricCase) {
  PhysicsChecks(simulate(*build_model(parametric_case()))).all();
}

}  // namespace
}  // namespace cyclo
