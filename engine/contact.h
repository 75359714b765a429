// Contact between the cycloidal wheels and the sleeves (MODEL.md §4), as pure functions:
// the normal-force laws (eq. 16 and its alternatives), the contact stiffness, the friction
// ramp, and the search for the deepest profile point inside an external sleeve.
//
// Design note. Everything here is a function of its arguments only, so each law can be
// tested without a Model (a drop test, tests/test_contact.cpp). The search works in the
// wheel's own frame: the sleeve centre is moved into it once, the squared distances to the
// profile points are compared there, and the penetration delta = q - d is taken from the
// winning distance itself, never recomputed elsewhere (a recomputed value can come out
// below zero and delta^1.5 is then NaN).
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "engine/case.h"

namespace cyclo {

struct WheelProfile;

// Adams' cubic STEP: 0 at or below x0, 1 at or above x1, 3s^2 - 2s^3 between.
double step(double x, double x0, double x1);

// ---- normal force ----------------------------------------------------------------------

// The parameters of the normal-force law, taken from ContactOptions.
struct NormalLaw {
  ContactLaw law = ContactLaw::impact;
  double exponent = 1.5;                  // p
  double damping = 300.0;                 // C [N s/m] (impact, kelvin_voigt)
  double damping_depth = 1.0e-4;          // d_max [m] (impact)
  double restitution = 0.8;               // e (lankarani_nikravesh, flores)
  double hunt_crossley_alpha = 0.0;       // [s/m]
  double kelvin_voigt_stiffness = 1.0e8;  // K_lin [N/m]
  double impact_velocity_min = 1.0e-3;    // floor of v0 [m/s]
};
NormalLaw normal_law(const ContactOptions& c);

struct NormalForce {
  double force = 0.0;        // F_n >= 0 [N]
  double dissipation = 0.0;  // work rate of the damping term actually applied [W], >= 0
  double energy = 0.0;       // elastic_energy(law, K, delta) [J], from the same delta^p
};

// delta^p, with p = 1.5 as delta * sqrt(delta) (MODEL.md §9). delta >= 0 [m].
double penetration_power(double delta, double exponent);

// The normal force of `law` at penetration delta [m] (> 0 in contact), penetration rate
// delta_dot [m/s] (> 0 approaching), stiffness K [N/m^p] (unused by kelvin_voigt) and
// impact velocity v0 [m/s] (the penetration rate when the pair came into contact; used by
// lankarani_nikravesh and flores, floored at impact_velocity_min). Zero for delta <= 0,
// never negative: where the damping term would pull, the force is clamped to 0 and no
// damping is applied (the elastic energy stays).
NormalForce normal_force(const NormalLaw& law, double stiffness, double delta, double delta_dot,
                         double impact_velocity);

// Elastic energy of eq. 20 generalised to the law's exponent: K/(p+1) delta^(p+1) [J]
// (kelvin_voigt: K_lin/2 delta^2).
double elastic_energy(const NormalLaw& law, double stiffness, double delta);

// ---- stiffness -------------------------------------------------------------------------

struct StiffnessLaw {
  StiffnessModel model = StiffnessModel::hertz;
  double effective_modulus = 0.0;      // E* [Pa], 1/E* = 2 (1 - nu^2)/E (same steel both sides)
  double constant = 0.0;               // K [N/m^p], constant model
  double r_max = 1.0;                  // bound on R* [m]
  std::optional<double> k_min, k_max;  // [N/m^p]
};
StiffnessLaw stiffness_law(const StiffnessOptions& s);

struct ContactStiffness {
  double stiffness = 0.0;         // K [N/m^p]
  double effective_radius = 0.0;  // R* [m] (hertz), 0 for the constant model
  bool radius_bounded = false;    // R* was set to r_max (conformal, or above the bound)
};

// Hertz point contact K = 4/3 E* sqrt(R*), R* bounded to (0, r_max]: where 1/R* <= 0
// (conformal contact) R* = r_max. Then the optional bounds k_min, k_max.
ContactStiffness hertz_stiffness(const StiffnessLaw& law, double effective_radius_inverse);

// Wheel profile point of signed curvature radius R_wheel [m] (negative = concave) against
// an external sleeve of radius r_sleeve: 1/R* = 1/R_wheel + 1/r_sleeve.
ContactStiffness external_stiffness(const StiffnessLaw& law, double wheel_radius,
                                    double sleeve_radius);
// Internal sleeve of radius r_s inside a hole of radius r_h > r_s: R* = r_s r_h/(r_h - r_s).
ContactStiffness internal_stiffness(const StiffnessLaw& law, double sleeve_radius,
                                    double hole_radius);

// ---- friction --------------------------------------------------------------------------

// Coulomb friction on the slip velocity v_t [m/s]: -mu F_n STEP(|v_t|, 0, v_s) sign(v_t)
// [N], along the slip direction, opposing it; odd in v_t, at most mu F_n.
double friction_force(const FrictionOptions& f, double normal_force, double slip_velocity);

// ---- deepest profile point inside an external sleeve ------------------------------------

// The profile point nearest to a sleeve centre, in the (d^2, index) order: a tie in d^2
// goes to the lower index, so every search returns the same point.
struct NearestPoint {
  int index = 0;
  double distance2 = 0.0;  // d^2 [m^2], in the wheel frame
};

// d^2 from profile point i to (sx, sy), the sleeve centre in the wheel frame [m^2]: the one
// formula of every search.
double profile_distance2(const WheelProfile& profile, int i, double sx, double sy);

// Every point checked (the paper's way). (sx, sy): sleeve centre in the wheel frame [m].
NearestPoint nearest_point_brute(const WheelProfile& profile, double sx, double sy);

// Candidates for the window search: the profile index whose sleeve-centre path point
// (the point offset by the sleeve radius along the outward normal: where a touching
// sleeve's centre lies) is first at or past a pseudo-angle bin. The path's polar angle
// grows monotonically along the profile, so a sleeve centre's bin is a start a few points
// from its nearest point.
struct ProfileIndex {
  std::vector<int> first_in_bin;  // (bins) profile index
  int size() const { return static_cast<int>(first_in_bin.size()); }
};
ProfileIndex build_profile_index(const WheelProfile& profile);

// A monotone stand-in for the polar angle, in [0, 4): cheaper than atan2, same order.
double pseudo_angle(double x, double y);

// The profile point nearest to the sleeve centre by a local descent on d^2 from `hint`
// (the pair's last nearest point), or from the index table when hint < 0. Returns the same point
// as nearest_point_brute where d^2 has one minimum around the sleeve (the case for a sleeve
// near its conjugate position; tested over the whole profile). Costs a few distance
// evaluations, independent of N.
NearestPoint nearest_point_window(const WheelProfile& profile, const ProfileIndex& table, double sx,
                                  double sy, int hint);

}  // namespace cyclo
