// The gearbox at rest (MODEL.md §11): its rigid geometry with manufacturing errors (the
// assembly, the rigid lost motion) and the static analysis (analysis: static).
//
// Design note. With the input held at phi_in the cam joints fix both wheel centres, the
// housing pins the external sleeves and the output bearing the output's centre: what is
// free is each wheel's angle theta_w and the output's angle phi (the sleeves' spins carry
// no moment without friction). The joints carry the force balances (a wheel's cam force is
// minus its contact resultant); the equations are the moment balances, Q_w(theta_w, phi) =
// 0 of each wheel about its centre and T + Q_o(theta, phi) = 0 of the output (T the load),
// with the elastic forces of the contact law on the continuous profile (the exact search
// of MODEL.md §4), no damping, no friction. Each balance falls monotonically in its own
// angle (turning a body on presses more of its contacts against it), so Newton's method is
// nested by bodies, every step safeguarded by a bracket: for a trial phi, each wheel's
// theta_w by Newton on its own balance; phi by Newton on the output's balance with the
// wheels' balances eliminated (its tangent is the Schur complement of the 3 x 3 tangent
// sum p K delta^(p-1) g g^T, g the gradient of a penetration). Newton cannot start where
// every penetration is 0 (the tangent of K delta^1.5 vanishes there) nor cross a backlash
// dead zone (no contact at all): where the tangent is 0 the step doubles outwards until
// the balance changes sign, and a step that would leave the bracket is a bisection. The
// tangent leaves out the terms of the moving contact point, about delta / R of it, so the
// iteration converges linearly at about 1e-3 per step once close.
//
// The rigid geometry is the same contacts without forces: per wheel, the angles without
// external penetration (an interval around the largest smallest gap), and the angles of a
// wheel relative to the output without internal penetration (in closed form: a circle in a
// circle); together the output angles at which nothing penetrates.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/model.h"
#include "engine/simulate.h"

namespace cyclo {

// The angles of the wheels' and the output's frames [rad].
struct Pose {
  std::array<double, kWheels> wheel{};
  double output = 0.0;
};

// Where the errors let the wheels and the output stand without penetration, nearest to the
// conjugate position (MODEL.md §11), with the input at input_angle; `problem` says why
// there is no such place.
struct Assembly {
  std::string problem;
  std::array<double, kWheels> wheel_angle{};  // [rad]
  double output_angle = 0.0;                  // [rad]
};
Assembly assemble(const Model& m, double input_angle);

// Rigid lost motion (MODEL.md §11): with the input at input_angle, the output angles at
// which some wheel angles leave no point of either wheel's continuous profile inside a
// sleeve. Each end with the contact pairs (Model's pair order) that touch there.
struct RigidEdge {
  double output_angle = 0.0;  // [rad]
  Pose pose;
  std::vector<int> pairs;
};
struct RigidRange {
  std::string problem;  // empty: the range exists
  RigidEdge low, high;  // low: the output turned on (-z, as the load -T turns it)
  double width() const { return high.output_angle - low.output_angle; }  // [rad]
};
RigidRange rigid_range(const Model& m, double input_angle);

// The equilibrium with the input at input_angle and the load torque [N m] on the output
// (+z, as load.torque acts). From `start` (a neighbouring equilibrium) when given, else from
// the rigid position. `out`, when given, receives its contacts, forces and torques as an
// evaluation (no rates, no dissipation).
struct Equilibrium {
  bool converged = false;
  std::string problem;    // why not
  Pose pose;
  double residual = 0.0;  // largest moment balance [N m]
  int evaluations = 0;    // of a wheel's contacts
};
Equilibrium static_equilibrium(const Model& m, double input_angle, double load,
                               const Pose* start = nullptr, Evaluation* out = nullptr);

// The stated tolerance of every moment balance [N m] under the load T.
double static_tolerance(double load);

// analysis: static. The equilibrium under load.torque at static.input_angle, its metrics
// (the transient's are null), one row of channels to control.sink; the torsional stiffness
// between T/2 and T and the lost motion between +-3% of T from equilibria at those loads.
SimulationResult static_analysis(const Model& m, const RunControl& control = {});

// The run the case asks for: the static analysis or simulate().
SimulationResult run_analysis(const Model& m, const RunControl& control = {});

}  // namespace cyclo
