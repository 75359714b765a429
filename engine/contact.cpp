#include "engine/contact.h"

#include <algorithm>
#include <cmath>

#include "engine/detmath.h"
#include "engine/profile.h"

// Only basic IEEE-754 operations, std::sqrt and cyclo::dm below (MODEL.md §9).

namespace cyclo {

double step(double x, double x0, double x1) {
  if (x <= x0) return 0.0;
  if (x >= x1) return 1.0;
  const double s = (x - x0) / (x1 - x0);
  return s * s * (3.0 - 2.0 * s);
}

// ---- normal force ----------------------------------------------------------------------

NormalLaw normal_law(const ContactOptions& c) {
  return {c.law,
          c.exponent,
          c.damping,
          c.damping_depth,
          c.restitution,
          c.hunt_crossley_alpha,
          c.kelvin_voigt_stiffness,
          c.impact_velocity_min};
}

double penetration_power(double delta, double exponent) {
  if (exponent == 1.5) return delta * std::sqrt(delta);
  if (exponent == 1.0) return delta;
  return dm::pow(delta, exponent);
}

NormalForce normal_force(const NormalLaw& law, double stiffness, double delta, double delta_dot,
                         double impact_velocity) {
  if (!(delta > 0.0)) return {};
  double elastic = 0.0;  // [N]
  double damping = 0.0;  // coefficient of delta_dot [N s/m]
  double energy = 0.0;   // [J], as elastic_energy() computes it
  if (law.law == ContactLaw::kelvin_voigt) {
    elastic = law.kelvin_voigt_stiffness * delta;
    damping = law.damping;
    energy = 0.5 * law.kelvin_voigt_stiffness * delta * delta;
  } else {
    const double power = penetration_power(delta, law.exponent);
    elastic = stiffness * power;
    energy = stiffness / (law.exponent + 1.0) * power * delta;
    const double v0 = std::max(impact_velocity, law.impact_velocity_min);
    const double e = law.restitution;
    switch (law.law) {
      case ContactLaw::impact:
        damping = law.damping * step(delta, 0.0, law.damping_depth);
        break;
      case ContactLaw::hunt_crossley:
        damping = elastic * law.hunt_crossley_alpha;
        break;
      case ContactLaw::lankarani_nikravesh:
        damping = elastic * 3.0 * (1.0 - e * e) / (4.0 * v0);
        break;
      case ContactLaw::flores:
        damping = elastic * 8.0 * (1.0 - e) / (5.0 * e * v0);
        break;
      case ContactLaw::kelvin_voigt:
        break;
    }
  }
  const double damping_force = damping * delta_dot;
  const double force = elastic + damping_force;
  if (!(force > 0.0)) return {0.0, 0.0, energy};  // the clamp: no pull, and no damping either
  return {force, damping_force * delta_dot, energy};
}

double elastic_energy(const NormalLaw& law, double stiffness, double delta) {
  if (!(delta > 0.0)) return 0.0;
  if (law.law == ContactLaw::kelvin_voigt) return 0.5 * law.kelvin_voigt_stiffness * delta * delta;
  const double p = law.exponent;
  return stiffness / (p + 1.0) * penetration_power(delta, p) * delta;
}

// ---- stiffness -------------------------------------------------------------------------

StiffnessLaw stiffness_law(const StiffnessOptions& s) {
  const double nu = s.poisson;
  return {s.model, s.youngs_modulus / (2.0 * (1.0 - nu * nu)), s.constant, s.r_max, s.k_min,
          s.k_max};
}

namespace {

double bound_stiffness(const StiffnessLaw& law, double k) {
  if (law.k_min) k = std::max(k, *law.k_min);
  if (law.k_max) k = std::min(k, *law.k_max);
  return k;
}

}  // namespace

ContactStiffness hertz_stiffness(const StiffnessLaw& law, double effective_radius_inverse) {
  if (law.model == StiffnessModel::constant)
    return {bound_stiffness(law, law.constant), 0.0, false};
  // 1/R* <= 0 is conformal contact (a pit no wider than the sleeve); 1/R* < 1/r_max is
  // above the bound: both take r_max, and the square root never sees a negative.
  const bool bounded = !(effective_radius_inverse > 1.0 / law.r_max);
  const double r = bounded ? law.r_max : 1.0 / effective_radius_inverse;
  const double k = 4.0 / 3.0 * law.effective_modulus * std::sqrt(r);
  return {bound_stiffness(law, k), r, bounded};
}

ContactStiffness external_stiffness(const StiffnessLaw& law, double wheel_radius,
                                    double sleeve_radius) {
  return hertz_stiffness(law, 1.0 / wheel_radius + 1.0 / sleeve_radius);
}

ContactStiffness internal_stiffness(const StiffnessLaw& law, double sleeve_radius,
                                    double hole_radius) {
  // The sleeve (convex) inside the hole (concave): 1/R* = 1/r_s - 1/r_h.
  return hertz_stiffness(law, (hole_radius - sleeve_radius) / (sleeve_radius * hole_radius));
}

// ---- friction --------------------------------------------------------------------------

double friction_force(const FrictionOptions& f, double normal_force, double slip_velocity) {
  const double ramp = step(std::abs(slip_velocity), 0.0, f.transition_velocity);
  const double magnitude = f.mu * normal_force * ramp;
  return slip_velocity > 0.0 ? -magnitude : (slip_velocity < 0.0 ? magnitude : 0.0);
}

// ---- deepest profile point -------------------------------------------------------------

double profile_distance2(const WheelProfile& p, int i, double sx, double sy) {
  const double dx = p.x[i] - sx, dy = p.y[i] - sy;
  return dx * dx + dy * dy;
}

namespace {

// The (d^2, index) order of NearestPoint.
inline bool nearer(double d2a, int ia, double d2b, int ib) {
  return d2a < d2b || (d2a == d2b && ia < ib);
}

}  // namespace

NearestPoint nearest_point_brute(const WheelProfile& profile, double sx, double sy) {
  NearestPoint best{0, profile_distance2(profile, 0, sx, sy)};
  const int n = profile.size();
  for (int i = 1; i < n; ++i) {
    const double d2 = profile_distance2(profile, i, sx, sy);
    if (d2 < best.distance2) best = {i, d2};
  }
  return best;
}

double pseudo_angle(double x, double y) {
  if (y >= 0.0) return x >= 0.0 ? y / (x + y) : 1.0 - x / (y - x);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
}

ProfileIndex build_profile_index(const WheelProfile& profile) {
  const int n = profile.size();
  std::vector<double> angle(n);  // pseudo-angle of the sleeve-centre path at each point
  for (int i = 0; i < n; ++i) {
    const CurvePoint c = curve_point(profile.geometry, profile.t[i]);
    const double norm = std::sqrt(c.dx * c.dx + c.dy * c.dy);
    // The curve runs counter-clockwise: (dy, -dx) is its outward normal.
    const double off = profile.geometry.offset / norm;
    angle[i] = pseudo_angle(profile.x[i] + off * c.dy, profile.y[i] - off * c.dx);
  }
  const int first = static_cast<int>(std::min_element(angle.begin(), angle.end()) - angle.begin());
  ProfileIndex table;
  const int bins = 4 * n;
  table.first_in_bin.resize(bins);
  int k = 0;  // points passed, from `first` on
  for (int b = 0; b < bins; ++b) {
    const double lower = 4.0 * b / bins;
    while (k < n && angle[(first + k) % n] < lower) ++k;
    table.first_in_bin[b] = (first + k) % n;
  }
  return table;
}

NearestPoint nearest_point_window(const WheelProfile& profile, const ProfileIndex& table, double sx,
                                  double sy, int hint) {
  const int n = profile.size();
  int i = hint;
  if (i < 0) {
    const int bins = table.size();
    const int b = std::clamp(static_cast<int>(pseudo_angle(sx, sy) * (bins / 4)), 0, bins - 1);
    i = table.first_in_bin[b];
  }
  NearestPoint best{i, profile_distance2(profile, i, sx, sy)};
  // The neighbour of j on a side, around the closed profile (no division in the walk).
  auto next = [n](int j, int side) {
    j += side;
    return j < 0 ? j + n : j >= n ? j - n : j;
  };
  // Pick the downhill side, then walk it while d^2 falls: a local minimum of d^2.
  int dir = 0;
  for (int side : {-1, 1}) {
    const int j = next(i, side);
    const double d2 = profile_distance2(profile, j, sx, sy);
    if (nearer(d2, j, best.distance2, best.index)) {
      best = {j, d2};
      dir = side;
      break;
    }
  }
  if (dir == 0) return best;
  for (int steps = 2; steps < n; ++steps) {
    const int j = next(best.index, dir);
    const double d2 = profile_distance2(profile, j, sx, sy);
    if (!nearer(d2, j, best.distance2, best.index)) break;
    best = {j, d2};
  }
  return best;
}

}  // namespace cyclo
