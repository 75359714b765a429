// The constraint solver of eq. 2 on small mechanisms with known answers: a compound
// pendulum (hinge reaction = m a - F, constraint residual, energy with RK2 and RK4), a
// driven body (driver reaction), a two-body chain next to an independent body, and
// Baumgarte stabilisation of an initial violation.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/multibody.h"
#include "engine/tableau.h"

namespace cyclo {
namespace {

constexpr double kG = 9.81;

// Bodies under constant applied forces (gravity-like loads), as a first-order system.
class Mechanism : public OdeSystem {
 public:
  Mechanism(Multibody mb, std::vector<double> force) : mb_(std::move(mb)), s_(mb_), f_(force) {
    lambda.resize(mb_.constraints());
  }
  void derivative(int, double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) override {
    const int n = mb_.coordinates();
    const DriverMotion d{0.5 * t * t, t, 1.0};  // theta = t^2/2 for a driver, if any
    std::vector<DriverMotion> drivers(mb_.driver_count(), d);
    dydt.head(n) = y.tail(n);
    mb_.solve(y.data(), y.data() + n, drivers, f_.data(), dydt.data() + n, lambda.data(), s_);
  }
  double max_residual(const Eigen::VectorXd& y, double t) {
    std::vector<double> r(mb_.constraints());
    std::vector<DriverMotion> drivers(mb_.driver_count(), DriverMotion{0.5 * t * t, t, 1.0});
    mb_.residual(y.data(), drivers, r.data(), s_);
    double m = 0.0;
    for (double v : r) m = std::max(m, std::abs(v));
    return m;
  }
  Multibody mb_;
  Multibody::Scratch s_;
  std::vector<double> f_;
  std::vector<double> lambda;
};

// Body 0 (mass m, inertia I) hinged to the ground at the origin through its point (-L, 0):
// its centre starts at (L, 0), horizontal, at rest, under the load (0, -m g).
constexpr double kM = 2.0, kI = 0.05, kL = 0.3;
Mechanism pendulum(Stabilisation stab = {}) {
  Joint hinge;
  hinge.child = 0;
  hinge.child_point = {-kL, 0.0};
  return Mechanism(Multibody({{kM, kI}}, {hinge}, stab), {0.0, -kM * kG, 0.0});
}

Eigen::VectorXd pendulum_start() {
  Eigen::VectorXd y = Eigen::VectorXd::Zero(6);
  y[0] = kL;
  return y;
}

double pendulum_energy(const Eigen::VectorXd& y) {
  return 0.5 * kM * (y[3] * y[3] + y[4] * y[4]) + 0.5 * kI * y[5] * y[5] + kM * kG * y[1];
}

TEST(Joints, PendulumStartsWithTheCompoundPendulumAcceleration) {
  Mechanism m = pendulum();
  const Eigen::VectorXd y = pendulum_start();
  Eigen::VectorXd dydt(6);
  m.derivative(0, 0.0, y, dydt);
  const double alpha = -kM * kG * kL / (kI + kM * kL * kL);
  EXPECT_NEAR(dydt[5], alpha, 1e-12 * std::abs(alpha));
  EXPECT_NEAR(dydt[3], 0.0, 1e-12);         // at rest: no centripetal part
  EXPECT_NEAR(dydt[4], alpha * kL, 1e-12);  // tangential acceleration of the centre
  // The hinge reaction is the rest of Newton's law: lambda = m a - F.
  EXPECT_NEAR(m.lambda[0], kM * dydt[3] - 0.0, 1e-12);
  EXPECT_NEAR(m.lambda[1], kM * dydt[4] + kM * kG, 1e-12);
}

struct Swing {
  double residual = 0.0, energy_drift = 0.0, reaction_error = 0.0;
};
Swing swing(Integrator integrator, double h, Stabilisation stab = {}, double offset = 0.0) {
  Mechanism m = pendulum(stab);
  const Tableau& tab = tableau(integrator);
  Eigen::VectorXd y = pendulum_start(), y_new(6);
  y[0] += offset;
  RkWorkspace ws(6);
  const double e0 = pendulum_energy(y);
  Swing out;
  const int n = static_cast<int>(std::lround(2.0 / h));
  for (int i = 0; i < n; ++i) {
    m.derivative(0, i * h, y, ws.k[0]);
    // Newton on the body at this state: lambda (hinge force) = m a - F.
    out.reaction_error = std::max({out.reaction_error, std::abs(m.lambda[0] - kM * ws.k[0][3]),
                                   std::abs(m.lambda[1] - (kM * ws.k[0][4] + kM * kG))});
    rk_step(tab, m, i * h, h, y, y_new, ws);
    y = y_new;
    out.residual = m.max_residual(y, (i + 1) * h);
    out.energy_drift = std::max(out.energy_drift, std::abs(pendulum_energy(y) - e0));
  }
  return out;
}

TEST(Joints, PendulumKeepsItsHingeAndEnergy) {
  const double scale = kM * kG * kL;  // [J], the swing's energy scale
  const Swing rk4 = swing(Integrator::rk4, 1e-3), rk2 = swing(Integrator::rk2, 1e-3);
  EXPECT_LT(rk4.residual, 1e-9);
  EXPECT_LT(rk4.energy_drift, 1e-8 * scale);
  EXPECT_LT(rk4.reaction_error, 1e-12 * kM * kG * 10);
  EXPECT_LT(rk2.residual, 1e-5);
  EXPECT_LT(rk4.energy_drift, rk2.energy_drift);
}

TEST(Joints, BaumgarteRemovesAnInitialViolation) {
  const Swing free = swing(Integrator::rk4, 1e-3, {}, 1e-4);
  const Swing stabilised = swing(Integrator::rk4, 1e-3, {2.0 * 50.0, 50.0 * 50.0}, 1e-4);
  EXPECT_GT(free.residual, 0.5e-4);  // acceleration-level constraints keep the offset
  EXPECT_LT(stabilised.residual, 1e-8);
}

TEST(Joints, DriverReactionIsTheTorqueItApplies) {
  // Body 0 on a revolute to ground at its centre, driven theta = t^2/2 (alpha = 1), under an
  // applied torque of 0.3 N m; body 1 independent and free.
  Joint pin, driver;
  pin.child = 0;
  driver.kind = JointKind::driver;
  driver.child = 0;
  Mechanism m(Multibody({{1.0, 0.2}, {3.0, 0.1}}, {pin, driver}), {0.5, 0.0, 0.3, 1.0, 2.0, 0.4});
  Eigen::VectorXd y = Eigen::VectorXd::Zero(12), dydt(12);
  y[2] = 0.125, y[8] = 0.5;  // at t = 0.5
  m.derivative(0, 0.5, y, dydt);
  EXPECT_NEAR(dydt[8], 1.0, 1e-14);                  // driven acceleration
  EXPECT_NEAR(m.lambda[2], 0.2 * 1.0 - 0.3, 1e-14);  // I alpha - tau
  EXPECT_NEAR(m.lambda[0], -0.5, 1e-14);             // the pin holds the applied force
  EXPECT_NEAR(dydt[9], 1.0 / 3.0, 1e-15);            // the free body: F/m
  EXPECT_NEAR(dydt[11], 0.4 / 0.1, 1e-14);
}

TEST(Joints, ChainOfTwoBodies) {
  // Body 0 hinged to the ground at its centre; body 1 hinged to body 0 at (d, 0) by its own
  // centre; a force P on body 1 across the arm. Body 0's inertia sees body 1's mass at d.
  constexpr double d = 0.1, m0 = 1.0, i0 = 0.01, m1 = 0.5, i1 = 0.002, P = 2.0;
  Joint ground, link;
  ground.child = 0;
  link.parent = 0;
  link.child = 1;
  link.parent_point = {d, 0.0};
  Mechanism m(Multibody({{m0, i0}, {m1, i1}}, {ground, link}), {0, 0, 0, 0, P, 0});
  Eigen::VectorXd y = Eigen::VectorXd::Zero(12), dydt(12);
  y[3] = d;
  m.derivative(0, 0.0, y, dydt);
  const double alpha0 = P * d / (i0 + m1 * d * d);
  EXPECT_NEAR(dydt[8], alpha0, 1e-12 * alpha0);
  EXPECT_NEAR(dydt[10], alpha0 * d, 1e-12);  // body 1's centre moves with the arm
  EXPECT_NEAR(dydt[11], 0.0, 1e-12);         // nothing turns body 1 itself
}

TEST(Joints, ClosedLoopsAreRefused) {
  // Two bodies pinned to the ground and to each other: a loop through the ground.
  Joint a, b, link;
  a.child = 0;
  b.child = 1;
  b.parent_point = {1.0, 0.0};
  link.parent = 0;
  link.child = 1;
  link.parent_point = {1.0, 0.0};
  EXPECT_THROW(Multibody({{1.0, 1.0}, {1.0, 1.0}}, {a, b, link}), std::invalid_argument);
  // Two revolutes to the ground on one body: four ground rows.
  EXPECT_THROW(Multibody({{1.0, 1.0}}, {a, a}), std::invalid_argument);
}

}  // namespace
}  // namespace cyclo
