// The gearbox as a multibody model (MODEL.md §1, §4, §5) and one evaluation of its
// equations of motion.
//
// Design note. A Model is built once from a case and is read-only afterwards, shared by
// every run (MuJoCo's mjModel); what changes during a run lives in a Workspace and an
// Evaluation per RK stage (mjData). One evaluation is four named stages:
//   kinematics     - driver motion, wheel frames, sleeve positions from the state;
//   contact search - per wheel and external sleeve, the profile point nearest to the sleeve
//                    centre (brute force or window search), or the nearest point of the
//                    continuous profile (exact search, engine/exact_contact.h); per wheel
//                    and hole, the internal sleeve's circle in the hole's circle;
//   contact forces - penetration, stiffness, normal law, friction, applied to the bodies;
//   solve          - eq. 2 for the accelerations and multipliers (torque_in is the driver's).
// Contact history (the impact velocity v0 of Lankarani-Nikravesh and Flores, the exact
// search's warm start) is read here and updated by the caller after each accepted step
// only, never by trial stages.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "engine/case.h"
#include "engine/contact.h"
#include "engine/exact_contact.h"
#include "engine/multibody.h"
#include "engine/profile.h"

namespace cyclo {

struct Tableau;

inline constexpr int kWheels = 2;

struct Model {
  explicit Model(const Case& c);

  Case options;  // the case this model was built from
  const Tableau* tableau;

  // Geometry (MODEL.md §1).
  WheelProfile profile;                                     // wheel frame
  ProfileIndex profile_index;                               // start points of the window search
  ExactSearch exact_search;                                 // search: exact only, else empty
  int sleeves_ext = 0, sleeves_int = 0;                     // z_k, pins
  int lobes = 0;                                            // z_s
  double sleeve_radius_ext = 0.0;                           // q [m], nominal
  double sleeve_radius_int = 0.0;                           // r_s [m]
  double hole_radius = 0.0;                                 // r_h [m]
  std::array<double, kWheels> cam_angle{};                  // [rad] on the input shaft: 0, pi
  std::array<double, kWheels> wheel_angle0{};               // [rad] conjugate angle at phi_in = 0
  std::array<std::vector<Eigen::Vector2d>, kWheels> holes;  // (pins) centres, wheel frame [m]
  std::vector<Eigen::Vector2d> pin;                         // (pins) output frame [m]

  // Manufacturing errors (MODEL.md §11; all zero: the nominal gearbox, bit for bit).
  bool errors = false;                        // any error is not zero
  double cam_radius = 0.0;                    // e + de [m]
  std::vector<double> sleeve_radius;          // (z_k) q + dr_k [m]
  std::vector<Eigen::Vector2d> sleeve_centre; // (z_k) external sleeve pins, global [m]
  std::array<Eigen::Vector2d, kWheels> cam_turn;  // cos, sin of cam_angle (the cam frame)
  std::string assembly_problem;  // why no assembly without penetration exists, else empty
  double te_reference = 0.0;     // [rad] phi_out + phi_in / z_s at t = 0 (the assembly's)

  // Contact laws (MODEL.md §4).
  NormalLaw law;
  StiffnessLaw stiffness;
  FrictionOptions friction;
  std::vector<double> profile_stiffness;  // (N) K against an external sleeve [N/m^p]
  std::vector<char> profile_bounded;      // (N) 1 where R or R* was bounded
  ContactStiffness hole_stiffness;        // internal sleeve in its hole

  // Bodies (MODEL.md §5): input shaft, wheel 1, wheel 2, output shaft, external sleeves,
  // internal sleeves, in this order.
  static constexpr int kInput = 0, kWheel0 = 1, kOutput = 3, kSleeveExt0 = 4;
  int sleeve_int0() const { return kSleeveExt0 + sleeves_ext; }
  Multibody mechanism;
  int driver_row = 0;             // row of lambda holding the driver's torque
  std::array<int, kWheels> cam_row{};  // first row of each wheel's cam joint (x, y)
  Eigen::VectorXd initial_state;  // (2 x coordinates) q then v: conjugate assembly,
                                  // at rest (moving rigidly if ramp_time is 0)

  // Contact pairs: external (wheel w, sleeve k) at w * sleeves_ext + k, then internal
  // (wheel w, pin j) at 2 sleeves_ext + w * sleeves_int + j.
  int pairs() const { return kWheels * (sleeves_ext + sleeves_int); }
  int pair_ext(int w, int k) const { return w * sleeves_ext + k; }
  int pair_int(int w, int j) const { return kWheels * sleeves_ext + w * sleeves_int + j; }
};

// Contact state carried from one accepted step to the next (per pair).
struct ContactHistory {
  explicit ContactHistory(const Model& m);
  std::vector<char> in_contact;         // at the last accepted state
  std::vector<double> impact_velocity;  // v0 of the current contact [m/s]
  std::vector<double> parameter;        // (external pairs) exact search: t of the deepest
                                        // point [rad], NaN where there was none
};

// What one evaluation yields besides the derivative, per pair (flat arrays of pairs()).
struct Evaluation {
  explicit Evaluation(const Model& m);
  std::vector<char> contact;                  // in contact
  std::vector<char> bounded;                  // R or R* bounded at the contact point
  std::vector<double> penetration;            // delta of the deepest point [m]
  std::vector<double> rate;                   // delta_dot of the deepest point [m/s]
  std::vector<double> stiffness;              // K at the deepest point [N/m^p]
  std::vector<double> normal_velocity;        // v_n [m/s], > 0 separating
  std::vector<double> elastic;                // U [J]
  std::vector<double> force;                  // F_n [N]
  std::vector<double> dissipation;            // damping and friction power [W]
  std::vector<double> damping;                // the damping term's power alone (eq. 21) [W]
  // Per wheel, in its cam frame (x along the eccentricity, turning with the input):
  std::array<Eigen::Vector2d, kWheels> cam_force;      // on the wheel from its cam [N]
  std::array<Eigen::Vector2d, kWheels> contact_force;  // resultant of its contact forces [N]
  std::vector<double> parameter;              // (external pairs) exact search: t of the
                                              // deepest point [rad], NaN: not searched
  std::vector<Eigen::Vector2d> sleeve_force;  // (sleeves_ext + sleeves_int) on each sleeve [N]
  double torque_in = 0.0;                     // driver torque on the input shaft [N m]
  double torque_out = 0.0;                    // [N m], along the output's -z rotation
  double housing_moment = 0.0;                // [N m], about +z
  double power_in = 0.0, power_out = 0.0, power_dissipated = 0.0;  // [W]
  double power_damping = 0.0;  // [W], the damping term alone
};

// Per-run scratch of evaluate(); sized once.
struct Workspace {
  explicit Workspace(const Model& m);
  Multibody::Scratch solver;
  std::vector<double> force;          // (coordinates) applied forces and torques
  std::vector<double> lambda;         // (constraints)
  std::vector<double> residual;       // (constraints)
  std::vector<int> hint;              // (external pairs) last nearest profile index
  std::vector<char> hint_near;        // (external pairs) the hint was a contact or near one
};

// Driver angle, speed and acceleration at t (MODEL.md §5: STEP in speed, or linear; or a
// speed profile, MODEL.md §11).
DriverMotion drive_motion(const DriveOptions& d, double t);
// The load torque on the output at t [N m] (+z, opposing the output's rotation).
double load_torque(const LoadOptions& l, double t);

// The derivative dy/dt at (t, y), y = (q, v), and the evaluation's contact quantities.
void evaluate(const Model& m, const ContactHistory& history, double t, const Eigen::VectorXd& y,
              Workspace& ws, Evaluation& out, Eigen::VectorXd& dydt);

// After an accepted step, with the evaluation at the new state: contacts that started get
// their impact velocity.
void update_history(const Model& m, const Evaluation& at_new_state, ContactHistory& history);

// solver.drift_control: projection (MODEL.md §10): y moved onto the joints and the driver
// at time t, positions then velocities.
void project(const Model& m, double t, Eigen::VectorXd& y, Workspace& ws);

double kinetic_energy(const Model& m, const Eigen::VectorXd& y);  // [J]
double constraint_violation(const Model& m, double t, const Eigen::VectorXd& y,
                            Workspace& ws);  // largest |C| [m or rad]

// Wheel 1's starting angle as ensemble member k (MODEL.md §10): `angle` moved k ulps up in
// the state's precision; in float state the angle is first rounded to float, as the state
// is, so that the first rounding does not erase the offset. k = 0 returns `angle` itself.
double perturbed_angle(double angle, int k, Precision state);

// The wheel's angle minus its conjugate angle given the input shaft angle [rad].
double wheel_lag(const Model& m, int wheel, const Eigen::VectorXd& y);

}  // namespace cyclo
