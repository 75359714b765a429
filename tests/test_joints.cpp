// The constraint solver of eq. 2 on small mechanisms with known answers: a compound
// pendulum (hinge reaction = m a - F, constraint residual, energy with RK2 and RK4), a
// driven body (driver reaction), a two-body chain next to an independent body, and
// Baumgarte stabilisation of an initial violation. Then the linear-time solve and the drift
// projection against eq. 2 assembled densely from the joints and solved by LU in long
// double, on states of the paper case's trajectory and of mechanisms with every kind of node.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <vector>

#include "engine/model.h"
#include "engine/multibody.h"
#include "engine/simulate.h"
#include "engine/step.h"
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

// Eq. 2 assembled densely from the joints (MODEL.md §5), in long double: C, D, gamma.
using Real = long double;
using MatrixR = Eigen::Matrix<Real, Eigen::Dynamic, Eigen::Dynamic>;
using VectorR = Eigen::Matrix<Real, Eigen::Dynamic, 1>;

struct DenseEq2 {
  MatrixR D;
  VectorR C, Ct, gamma;  // C(q, t), dC/dt, gamma with stabilisation
  DenseEq2(const Multibody& mb, const VectorR& q, const VectorR& v,
           const std::vector<DriverMotion>& drivers) {
    const int n = mb.coordinates(), m = mb.constraints();
    D = MatrixR::Zero(m, n);
    C = VectorR::Zero(m), Ct = VectorR::Zero(m), gamma = VectorR::Zero(m);
    VectorR Cdot = VectorR::Zero(m);  // D v - C_t
    int driver = 0;
    for (size_t ji = 0; ji < mb.joints().size(); ++ji) {
      const Joint& j = mb.joints()[ji];
      const int r = mb.joint_row(static_cast<int>(ji)), c = 3 * j.child;
      if (j.kind == JointKind::driver) {
        const DriverMotion& d = drivers[driver++];
        D(r, c + 2) = 1;
        C[r] = q[c + 2] - d.angle;
        Ct[r] = d.speed;
        Cdot[r] = v[c + 2] - d.speed;
        gamma[r] = d.acceleration;
        continue;
      }
      // Arm A(theta) u of a point and its derivative d/dtheta = perp.
      auto arm = [&](int body, const Eigen::Vector2d& u) {
        Eigen::Matrix<Real, 2, 1> w(u.x(), u.y());
        if (body < 0) return w;
        const Real th = q[3 * body + 2], cs = std::cos(th), sn = std::sin(th);
        return Eigen::Matrix<Real, 2, 1>(cs * w.x() - sn * w.y(), sn * w.x() + cs * w.y());
      };
      const auto wc = arm(j.child, j.child_point), wp = arm(j.parent, j.parent_point);
      for (int k = 0; k < 2; ++k) {
        const Real pc = k == 0 ? -wc.y() : wc.x(), pp = k == 0 ? -wp.y() : wp.x();
        D(r + k, c + k) = 1, D(r + k, c + 2) = pc;
        C[r + k] = q[c + k] + wc[k] - wp[k];
        Cdot[r + k] = v[c + k] + pc * v[c + 2];
        gamma[r + k] = wc[k] * v[c + 2] * v[c + 2];
        if (j.parent >= 0) {
          const int p = 3 * j.parent;
          D(r + k, p + k) = -1, D(r + k, p + 2) = -pp;
          C[r + k] -= q[p + k];
          Cdot[r + k] -= v[p + k] + pp * v[p + 2];
          gamma[r + k] -= wp[k] * v[p + 2] * v[p + 2];
        }
      }
    }
    const Stabilisation st = mb.stabilisation();
    gamma -= Real(st.alpha) * Cdot + Real(st.beta) * C;
  }
};

// [M -D^T; D 0] [a; lambda] = [F; rhs] by LU.
std::pair<VectorR, VectorR> dense_kkt(const Multibody& mb, const MatrixR& D, const VectorR& F,
                                      const VectorR& rhs) {
  const int n = mb.coordinates(), m = mb.constraints();
  MatrixR K = MatrixR::Zero(n + m, n + m);
  for (int i = 0; i < n; ++i) K(i, i) = mb.masses()[i];
  K.topRightCorner(n, m) = -D.transpose();
  K.bottomLeftCorner(m, n) = D;
  VectorR b(n + m);
  b << F, rhs;
  const VectorR x = K.partialPivLu().solve(b);
  return {x.head(n), x.tail(m)};
}

VectorR real(const double* x, int n) {
  VectorR r(n);
  for (int i = 0; i < n; ++i) r[i] = x[i];
  return r;
}

// |x - ref| / |ref|, or |x| where ref = 0 (the paper case starts at rest).
double relative(const std::vector<double>& x, const VectorR& ref) {
  const Real d = (real(x.data(), static_cast<int>(x.size())) - ref).norm();
  return static_cast<double>(ref.norm() > 0 ? d / ref.norm() : d);
}

// solve() and project() on the state y against the dense eq. 2, within 1e-12 relative.
void expect_dense_equal(const Multibody& mb, const Eigen::VectorXd& y,
                        const std::vector<DriverMotion>& drivers, const std::vector<double>& force,
                        const std::string& what) {
  SCOPED_TRACE(what);
  const int n = mb.coordinates(), m = mb.constraints();
  Multibody::Scratch s(mb);
  std::vector<double> a(n), lambda(m);
  mb.solve(y.data(), y.data() + n, drivers, force.data(), a.data(), lambda.data(), s);
  const VectorR q = real(y.data(), n), v = real(y.data() + n, n);
  const DenseEq2 eq(mb, q, v, drivers);
  const auto [a_ref, lambda_ref] = dense_kkt(mb, eq.D, real(force.data(), n), eq.gamma);
  ASSERT_GT(a_ref.norm(), 0.0);
  ASSERT_GT(lambda_ref.norm(), 0.0);
  EXPECT_LT(relative(a, a_ref), 1e-12);
  EXPECT_LT(relative(lambda, lambda_ref), 1e-12);
  // Projection: q + dx with D dx = -C in the M metric, then v + dv with D' dv = C_t - D' v
  // at the new positions (the KKT system with F = 0; its multiplier is -mu).
  std::vector<double> qp(y.data(), y.data() + n), vp(y.data() + n, y.data() + 2 * n);
  mb.project(qp.data(), vp.data(), drivers, s);
  const VectorR zero = VectorR::Zero(n);
  const VectorR q_ref = q + dense_kkt(mb, eq.D, zero, -eq.C).first;
  const DenseEq2 moved(mb, q_ref, v, drivers);
  const VectorR v_ref = v + dense_kkt(mb, moved.D, zero, moved.Ct - moved.D * v).first;
  EXPECT_LT(relative(qp, q_ref), 1e-12);
  EXPECT_LT(relative(vp, v_ref), 1e-12);
  // The corrections themselves where they are more than the rounding of a state on the
  // constraints (off the trajectory: the mixed mechanisms' arbitrary states).
  const VectorR dq_ref = q_ref - q, dv_ref = v_ref - v;
  if (dq_ref.norm() > 1e-8 * q_ref.norm()) {
    EXPECT_LT(static_cast<double>((real(qp.data(), n) - q - dq_ref).norm() / dq_ref.norm()), 1e-9);
  }
  if (dv_ref.norm() > 1e-8 * v_ref.norm()) {
    EXPECT_LT(static_cast<double>((real(vp.data(), n) - v - dv_ref).norm() / dv_ref.norm()), 1e-9);
  }
}

// The paper case (and one with backlash, manufacturing errors and stabilisation) at several
// times of its trajectory, with the applied forces of the last evaluation.
void expect_trajectory_matches(const Case& c, const std::string& name) {
  const auto model = build_model(c);
  const Model& mdl = *model;
  State s(mdl);
  for (long target : {0L, 1L, 500L, 3000L, 10000L}) {
    while (s.steps < target) ASSERT_EQ(step(mdl, s), StepOutcome::accepted);
    const std::vector<DriverMotion> drive = {drive_motion(mdl.options.drive, s.t)};
    expect_dense_equal(mdl.mechanism, s.y, drive, s.ws.force,
                       name + " after " + std::to_string(target) + " steps");
  }
}

TEST(Joints, SolveAndProjectionEqualTheDenseSystemOnThePaperTrajectory) {
  Case c;
  c.solver.t_end = 0.2;
  c.metrics.window = {0.1, 0.2};
  expect_trajectory_matches(c, "paper case");
}

TEST(Joints, SolveAndProjectionEqualTheDenseSystemWithBacklashAndErrors) {
  Case c;
  c.solver.t_end = 0.2;
  c.metrics.window = {0.1, 0.2};
  c.gearbox.output.hole_clearance = 20e-6;
  c.gearbox.errors.sleeve_radial.values = {5e-6, -3e-6, 0, 2e-6, 0, 0, -4e-6, 1e-6,
                                           0,    0,     3e-6, 0, 0, -1e-6, 0, 2e-6};
  c.gearbox.errors.sleeve_tangential.values = {2e-6};
  c.gearbox.errors.eccentricity = 4e-6;
  c.gearbox.errors.phase = 1e-3;
  c.solver.baumgarte = {50.0, 2500.0};
  expect_trajectory_matches(c, "errors");
}

// Every kind of node: a driven shaft carrying a sleeve on a turning arm, a pendulum
// (off-centre hinge, so not a sleeve) carrying a chain link and a sleeve, a free body
// with a sleeve (no ground), a ground sleeve; arbitrary states, stabilised.
TEST(Joints, SolveAndProjectionEqualTheDenseSystemOnMixedMechanisms) {
  std::vector<BodyInertia> bodies = {{3.0, 0.2},  {0.5, 0.01}, {2.0, 0.05}, {1.0, 0.03},
                                     {0.4, 0.02}, {1.5, 0.1},  {0.3, 0.004}, {0.7, 0.02}};
  std::vector<Joint> joints;
  auto revolute = [&](int parent, int child, Eigen::Vector2d pp, Eigen::Vector2d cp) {
    Joint j;
    j.parent = parent, j.child = child, j.parent_point = pp, j.child_point = cp;
    joints.push_back(j);
  };
  revolute(-1, 0, {0.0, 0.0}, {0.0, 0.0});  // the shaft
  Joint driver;
  driver.kind = JointKind::driver;
  driver.child = 0;
  joints.push_back(driver);
  revolute(0, 1, {0.1, 0.05}, {0.0, 0.0});     // sleeve on the shaft's turning arm
  revolute(-1, 2, {0.2, 0.1}, {-0.3, 0.05});   // pendulum
  revolute(2, 3, {0.3, 0.0}, {-0.2, 0.1});     // link on the pendulum
  revolute(2, 4, {0.0, 0.0}, {0.0, 0.0});      // sleeve on the pendulum's centre (fixed arm)
  revolute(5, 6, {0.05, -0.02}, {0.0, 0.0});   // free body 5 with a sleeve
  revolute(-1, 7, {-0.4, 0.3}, {0.0, 0.0});    // ground sleeve
  const Multibody mb(bodies, joints, {30.0, 900.0});
  const int n = mb.coordinates();
  for (int k = 0; k < 3; ++k) {
    Eigen::VectorXd y(2 * n);
    for (int i = 0; i < 2 * n; ++i) y[i] = 0.3 * std::sin(1.7 * i + 2.3 * k) + 0.1 * k;
    std::vector<double> force(n);
    for (int i = 0; i < n; ++i) force[i] = 5.0 * std::cos(0.9 * i + k);
    const std::vector<DriverMotion> drive = {{0.2 * k, 1.0 + k, -3.0 * k}};
    expect_dense_equal(mb, y, drive, force, "mixed state " + std::to_string(k));
  }
}

}  // namespace
}  // namespace cyclo
