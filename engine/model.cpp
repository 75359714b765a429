#include "engine/model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/detmath.h"
#include "engine/static.h"
#include "engine/tableau.h"
#include "engine/time_profile.h"

// Only basic IEEE-754 operations, std::sqrt and cyclo::dm below (MODEL.md §9).

namespace cyclo {

namespace {

constexpr double kTwoPi = 2.0 * dm::pi;

// The window search starts from a pair's last nearest point while its sleeve was in contact
// or at most this far from it [m] (the band in which tests/test_contact.cpp checks starts a
// few points off against brute force); farther, from the index table.
constexpr double kHintGap = 50e-6;

Eigen::Vector2d polar(double r, double angle) {
  double s, c;
  dm::sincos(angle, &s, &c);
  return {r * c, r * s};
}

inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}
inline Eigen::Vector2d perp(const Eigen::Vector2d& a) {
  return {-a.y(), a.x()};
}

// The output pins Q_j in the output frame (MODEL.md §1) [m].
std::vector<Eigen::Vector2d> pins(const OutputMechanism& o) {
  std::vector<Eigen::Vector2d> q;
  for (int j = 0; j < o.pins; ++j) q.push_back(polar(o.pin_circle_radius, kTwoPi * j / o.pins));
  return q;
}

double pitch_radius(const GearboxOptions& g) {
  return g.eccentricity * g.sleeves / g.short_width;
}

// The cams on the input shaft, for wheels 1 and 2 [rad], as designed.
double cam_angle_of(int wheel) {
  return dm::pi * wheel;
}

// As made: wheel 2's cam with its phase error (MODEL.md §11).
double cam_angle_made(const GearboxOptions& g, int wheel) {
  return cam_angle_of(wheel) + (wheel == 1 ? g.errors.phase : 0.0);
}

// External sleeve k's pin in the housing, with its radial and tangential errors [m].
Eigen::Vector2d sleeve_pin(const GearboxOptions& g, int k) {
  const double angle = kTwoPi * k / g.sleeves, rp = pitch_radius(g);
  const double dr = g.errors.sleeve_radial.at(k), dt = g.errors.sleeve_tangential.at(k);
  if (dr == 0.0 && dt == 0.0) return polar(rp, angle);
  double s, c;
  dm::sincos(angle, &s, &c);
  return {(rp + dr) * c - dt * s, (rp + dr) * s + dt * c};
}

bool has_errors(const ErrorOptions& e) {
  return !e.sleeve_radius.zero() || !e.sleeve_radial.zero() || !e.sleeve_tangential.zero() ||
         e.eccentricity != 0.0 || e.phase != 0.0;
}

// Bodies and joints of MODEL.md §5, in the body order of Model.
Multibody gearbox_mechanism(const Case& c) {
  const BodiesOptions& b = c.bodies;
  const GearboxOptions& g = c.gearbox;
  std::vector<BodyInertia> bodies = {{b.input_shaft.mass, b.input_shaft.inertia},
                                     {b.wheel.mass, b.wheel.inertia},
                                     {b.wheel.mass, b.wheel.inertia},
                                     {b.output_shaft.mass, b.output_shaft.inertia}};
  std::vector<Joint> joints;
  auto revolute = [&](int parent, int child, Eigen::Vector2d parent_point) {
    Joint j;
    j.parent = parent, j.child = child, j.parent_point = parent_point;
    joints.push_back(j);
  };
  revolute(-1, Model::kInput, Eigen::Vector2d::Zero());
  Joint driver;
  driver.kind = JointKind::driver;
  driver.child = Model::kInput;
  joints.push_back(driver);
  for (int w = 0; w < kWheels; ++w)
    revolute(Model::kInput, Model::kWheel0 + w,
             polar(g.eccentricity + g.errors.eccentricity, cam_angle_made(g, w)));
  revolute(-1, Model::kOutput, Eigen::Vector2d::Zero());
  for (int k = 0; k < g.sleeves; ++k) {
    bodies.push_back({b.sleeve_ext.mass, b.sleeve_ext.inertia});
    revolute(-1, static_cast<int>(bodies.size()) - 1, sleeve_pin(g, k));
  }
  for (const Eigen::Vector2d& pin : pins(g.output)) {
    bodies.push_back({b.sleeve_int.mass, b.sleeve_int.inertia});
    revolute(Model::kOutput, static_cast<int>(bodies.size()) - 1, pin);
  }
  const BaumgarteOptions& s = c.solver.baumgarte;
  return Multibody(std::move(bodies), std::move(joints), {s.alpha, s.beta});
}

}  // namespace

Model::Model(const Case& c)
    : options(c),
      tableau(&cyclo::tableau(c.solver.integrator)),
      profile(build_profile(c.gearbox, c.profile, c.stiffness.r_max)),
      profile_index(build_profile_index(profile)),
      // The static analysis and the assembly with errors use the continuous profile too.
      exact_search(c.contact.search == ContactSearch::exact || c.analysis == Analysis::static_ ||
                           has_errors(c.gearbox.errors)
                       ? build_exact_search(c.gearbox)
                       : ExactSearch{}),
      sleeves_ext(c.gearbox.sleeves),
      sleeves_int(c.gearbox.output.pins),
      lobes(c.gearbox.sleeves - 1),
      sleeve_radius_ext(c.gearbox.sleeve_radius),
      sleeve_radius_int(c.gearbox.output.sleeve_radius),
      hole_radius(c.gearbox.output.sleeve_radius + c.gearbox.eccentricity +
                  c.gearbox.output.hole_clearance),
      law(normal_law(c.contact)),
      stiffness(stiffness_law(c.stiffness)),
      friction(c.contact.friction),
      mechanism(gearbox_mechanism(c)) {
  const GearboxOptions& g = c.gearbox;
  driver_row = mechanism.joint_row(1);
  for (int w = 0; w < kWheels; ++w) cam_row[w] = mechanism.joint_row(2 + w);
  errors = has_errors(g.errors);
  cam_radius = g.eccentricity + g.errors.eccentricity;
  for (int k = 0; k < sleeves_ext; ++k) {
    sleeve_radius.push_back(sleeve_radius_ext + g.errors.sleeve_radius.at(k));
    sleeve_centre.push_back(sleeve_pin(g, k));
  }
  if (errors)  // the exact search's reach (engine/exact_contact.h) for the largest sleeve
    exact_search.sleeve_radius = *std::max_element(sleeve_radius.begin(), sleeve_radius.end());
  // Conjugate assembly (MODEL.md §1): a wheel centred at e (cos phi, sin phi) touches every
  // sleeve when turned by -(phi + pi)/z_s; the holes then sit at pin + wheel centre.
  pin = pins(g.output);
  for (int w = 0; w < kWheels; ++w) {
    cam_angle[w] = cam_angle_made(g, w);
    dm::sincos(cam_angle[w], &cam_turn[w].y(), &cam_turn[w].x());
    wheel_angle0[w] = -(cam_angle_of(w) + dm::pi) / lobes;
    double s, co;
    dm::sincos(-wheel_angle0[w], &s, &co);
    for (const Eigen::Vector2d& p : pin)
      holes[w].push_back({co * p.x() - s * p.y(), s * p.x() + co * p.y()});
  }
  const int n = profile.size();
  profile_stiffness.resize(n);
  profile_bounded.resize(n);
  const bool hertz = stiffness.model == StiffnessModel::hertz;
  for (int i = 0; i < n; ++i) {
    const ContactStiffness k = external_stiffness(stiffness, profile.R[i], sleeve_radius_ext);
    profile_stiffness[i] = k.stiffness;
    profile_bounded[i] = hertz && (profile.bounded[i] || k.radius_bounded);
  }
  hole_stiffness = internal_stiffness(stiffness, sleeve_radius_int, hole_radius);
  if (!hertz) hole_stiffness.radius_bounded = false;

  // At rest, input shaft at angle 0: the positions every joint prescribes, the wheels at
  // their conjugate angles; with errors, where the assembly puts them (MODEL.md §11).
  const int nb = mechanism.bodies();
  initial_state = Eigen::VectorXd::Zero(6 * nb);
  std::array<double, kWheels> wheel_angle;
  double output_angle = 0.0;
  for (int w = 0; w < kWheels; ++w) wheel_angle[w] = -(cam_angle[w] + dm::pi) / lobes;
  if (errors) {
    const Assembly a = assemble(*this, 0.0);
    assembly_problem = a.problem;
    if (a.problem.empty()) wheel_angle = a.wheel_angle, output_angle = a.output_angle;
  }
  te_reference = output_angle;
  for (int w = 0; w < kWheels; ++w) {
    const Eigen::Vector2d centre = polar(cam_radius, cam_angle[w]);
    initial_state.segment<3>(3 * (kWheel0 + w)) << centre.x(), centre.y(), wheel_angle[w];
  }
  // An ensemble member starts a few ulps off, in the state's precision (MODEL.md §10).
  initial_state[3 * kWheel0 + 2] = perturbed_angle(wheel_angle[0], c.solver.perturbation,
                                                   c.solver.state_precision);
  for (int k = 0; k < sleeves_ext; ++k)
    initial_state.segment<2>(3 * (kSleeveExt0 + k)) = sleeve_centre[k];
  std::vector<Eigen::Vector2d> pin_now = pin;  // the pins where the output stands
  if (output_angle != 0.0) {
    double so, co;
    dm::sincos(output_angle, &so, &co);
    for (Eigen::Vector2d& p : pin_now) p = Eigen::Vector2d(co * p.x() - so * p.y(), so * p.x() + co * p.y());
  }
  initial_state[3 * kOutput + 2] = output_angle;
  for (int j = 0; j < sleeves_int; ++j)
    initial_state.segment<2>(3 * (sleeve_int0() + j)) = pin_now[j];
  // With an instantaneous start (ramp_time 0) the gearbox starts in its rigid conjugate
  // motion at full speed: an acceleration-level driver cannot make the speed jump.
  const double omega_in = drive_motion(c.drive, 0.0).speed, omega_out = -omega_in / lobes;
  if (omega_in != 0.0) {
    double* v = initial_state.data() + 3 * nb;
    v[3 * kInput + 2] = omega_in;
    for (int w = 0; w < kWheels; ++w) {
      const Eigen::Vector2d u = omega_in * perp(polar(cam_radius, cam_angle[w]));
      v[3 * (kWheel0 + w)] = u.x(), v[3 * (kWheel0 + w) + 1] = u.y();
      v[3 * (kWheel0 + w) + 2] = omega_out;
    }
    v[3 * kOutput + 2] = omega_out;
    for (int j = 0; j < sleeves_int; ++j) {
      const Eigen::Vector2d u = omega_out * perp(pin_now[j]);
      v[3 * (sleeve_int0() + j)] = u.x(), v[3 * (sleeve_int0() + j) + 1] = u.y();
    }
  }
}

double perturbed_angle(double angle, int k, Precision state) {
  if (k == 0) return angle;
  constexpr double up = std::numeric_limits<double>::infinity();
  if (state == Precision::single) {
    float a = static_cast<float>(angle);
    for (int i = 0; i < k; ++i) a = std::nextafter(a, static_cast<float>(up));
    return a;
  }
  for (int i = 0; i < k; ++i) angle = std::nextafter(angle, up);
  return angle;
}

constexpr double kNoParameter = std::numeric_limits<double>::quiet_NaN();

ContactHistory::ContactHistory(const Model& m)
    : in_contact(m.pairs(), 0),
      impact_velocity(m.pairs(), 0.0),
      parameter(kWheels * m.sleeves_ext, kNoParameter) {}

Evaluation::Evaluation(const Model& m)
    : contact(m.pairs(), 0),
      bounded(m.pairs(), 0),
      penetration(m.pairs(), 0.0),
      rate(m.pairs(), 0.0),
      stiffness(m.pairs(), 0.0),
      normal_velocity(m.pairs(), 0.0),
      elastic(m.pairs(), 0.0),
      force(m.pairs(), 0.0),
      dissipation(m.pairs(), 0.0),
      damping(m.pairs(), 0.0),
      parameter(kWheels * m.sleeves_ext, kNoParameter),
      sleeve_force(m.sleeves_ext + m.sleeves_int, Eigen::Vector2d::Zero()) {
  cam_force.fill(Eigen::Vector2d::Zero());
  contact_force.fill(Eigen::Vector2d::Zero());
}

Workspace::Workspace(const Model& m)
    : solver(m.mechanism),
      force(m.mechanism.coordinates(), 0.0),
      lambda(m.mechanism.constraints(), 0.0),
      residual(m.mechanism.constraints(), 0.0),
      hint(kWheels * m.sleeves_ext, 0),
      hint_near(kWheels * m.sleeves_ext, 0) {}

DriverMotion drive_motion(const DriveOptions& d, double t) {
  if (!d.speed_rpm.constant()) {  // from t = 0, no ramp: [rpm] to [rad/s]
    const ProfileValue p = evaluate(d.speed_rpm, t);
    return {p.integral * kTwoPi / 60.0, p.value * kTwoPi / 60.0, p.rate * kTwoPi / 60.0};
  }
  const double omega = d.speed_rpm.value * kTwoPi / 60.0;  // [rad/s]
  const double T = d.ramp_time;
  if (t >= T) return {omega * (0.5 * T + (t - T)), omega, 0.0};  // both ramps cover omega T/2
  if (t <= 0.0) return {};
  const double s = t / T;
  if (d.ramp == Ramp::linear) return {0.5 * omega * T * s * s, omega * s, omega / T};
  // Speed omega (3s^2 - 2s^3); the angle is its exact integral.
  return {omega * T * s * s * s * (1.0 - 0.5 * s), omega * s * s * (3.0 - 2.0 * s),
          omega / T * 6.0 * s * (1.0 - s)};
}

double load_torque(const LoadOptions& l, double t) {
  return l.torque.constant() ? l.torque.value : evaluate(l.torque, t).value;
}

namespace {

// A body's centre, velocity and spin from the state.
struct BodyMotion {
  Eigen::Vector2d centre, velocity;  // [m], [m/s]
  double omega;                      // [rad/s]
  Eigen::Vector2d point_velocity(const Eigen::Vector2d& p) const {
    return velocity + omega * perp(p - centre);
  }
};

BodyMotion body_motion(const Eigen::VectorXd& y, int nq, int b) {
  return {{y[3 * b], y[3 * b + 1]}, {y[nq + 3 * b], y[nq + 3 * b + 1]}, y[nq + 3 * b + 2]};
}

void apply_force(std::vector<double>& F, int b, const BodyMotion& body, const Eigen::Vector2d& at,
                 const Eigen::Vector2d& f) {
  F[3 * b] += f.x();
  F[3 * b + 1] += f.y();
  F[3 * b + 2] += cross(at - body.centre, f);
}

// One contact point between a wheel and a sleeve, both bodies in `Contact`.
struct Contact {
  const Model& m;
  std::vector<double>& F;
  int wheel_body, sleeve_body;
  const BodyMotion& wheel;
  const BodyMotion& sleeve;
  Eigen::Vector2d& sleeve_force;
};

struct PointForce {
  double force, dissipation, normal_velocity, rate;
  double damping;  // the damping term's share of dissipation [W]
  double elastic;  // U [J]
};

// normal: unit, the direction the sleeve pushes the wheel; the wheel's and the sleeve's
// material points at the contact. impact_velocity: v0 of a contact under way, or null for a
// contact starting now (v0 is then its own penetration rate).
PointForce contact_force(const Contact& c, double stiffness, double penetration,
                         const double* impact_velocity, const Eigen::Vector2d& normal,
                         const Eigen::Vector2d& wheel_point, const Eigen::Vector2d& sleeve_point) {
  const Eigen::Vector2d slip =
      c.wheel.point_velocity(wheel_point) - c.sleeve.point_velocity(sleeve_point);
  const Eigen::Vector2d tangent = perp(normal);
  const double vn = slip.dot(normal), vt = slip.dot(tangent);
  const double rate = -vn;
  const NormalForce fn = normal_force(c.m.law, stiffness, penetration, rate,
                                      impact_velocity ? *impact_velocity : rate);
  const double ft = friction_force(c.m.friction, fn.force, vt);
  const Eigen::Vector2d f = fn.force * normal + ft * tangent;  // on the wheel
  apply_force(c.F, c.wheel_body, c.wheel, wheel_point, f);
  apply_force(c.F, c.sleeve_body, c.sleeve, sleeve_point, -f);
  c.sleeve_force -= f;
  return {fn.force, fn.dissipation + std::abs(ft * vt), vn, rate, fn.dissipation, fn.energy};
}

// A pair's totals over its contact points.
struct PairTotals {
  double elastic = 0.0, force = 0.0, dissipation = 0.0, damping = 0.0;
  void add(const PointForce& f) {
    elastic += f.elastic;
    force += f.force;
    dissipation += f.dissipation;
    damping += f.damping;
  }
};

// The force at one contact point of an external sleeve, summed into its pair's totals.
PointForce add_point_force(const Contact& c, double stiffness, double penetration,
                           const double* impact_velocity, const Eigen::Vector2d& normal,
                           const Eigen::Vector2d& wheel_point, double sleeve_radius,
                           PairTotals& totals) {
  const PointForce f = contact_force(c, stiffness, penetration, impact_velocity, normal,
                                     wheel_point, c.sleeve.centre + sleeve_radius * normal);
  totals.add(f);
  return f;
}

struct WheelFrame {
  BodyMotion body;
  double cos, sin;                                             // of the wheel angle
  Eigen::Vector2d to_global(const Eigen::Vector2d& p) const {  // rotation only
    return {cos * p.x() - sin * p.y(), sin * p.x() + cos * p.y()};
  }
};

// Pair p in contact: its deepest point's values (f) and its totals, each written once.
void record_pair(Evaluation& out, int p, bool bounded, double penetration, double stiffness,
                 const PointForce& f, const PairTotals& totals) {
  out.contact[p] = 1;
  out.bounded[p] = bounded;
  out.penetration[p] = penetration;
  out.rate[p] = f.rate;
  out.stiffness[p] = stiffness;
  out.normal_velocity[p] = f.normal_velocity;
  out.elastic[p] = totals.elastic;
  out.force[p] = totals.force;
  out.dissipation[p] = totals.dissipation;
  out.damping[p] = totals.damping;
}

void clear_pair(Evaluation& out, int p) {
  out.contact[p] = 0, out.bounded[p] = 0;
  out.penetration[p] = 0.0, out.rate[p] = 0.0, out.stiffness[p] = 0.0;
  out.normal_velocity[p] = 0.0, out.elastic[p] = 0.0, out.force[p] = 0.0;
  out.dissipation[p] = 0.0;
  out.damping[p] = 0.0;
}

// The exact search's contact of wheel w and external sleeve k, whose centre is (sx, sy) in
// the wheel frame: the stiffness from the exact radius at the deepest point, bounded as the
// profile points' are (engine/profile.cpp, Model::profile_bounded).
void exact_external_contact(const Model& m, const ContactHistory& history, const WheelFrame& wf,
                            int w, int k, const BodyMotion& sleeve, double sx, double sy,
                            Workspace& ws, Evaluation& out) {
  const int p = m.pair_ext(w, k);
  const ExactPoint e = deepest_point_exact(m.exact_search, sx, sy, history.parameter[p]);
  out.parameter[p] = e.searched ? e.t : kNoParameter;
  const double q = m.sleeve_radius[k];
  const double penetration = q - e.distance;  // computed once, here
  if (!(penetration > 0.0)) return clear_pair(out, p);
  const double R = bound_radius(e.radius, m.stiffness.r_max);
  const ContactStiffness K = external_stiffness(m.stiffness, R, q);
  const bool bounded =
      m.stiffness.model == StiffnessModel::hertz && (R != e.radius || K.radius_bounded);
  const int sb = Model::kSleeveExt0 + k;
  Contact c{m, ws.force, Model::kWheel0 + w, sb, wf.body, sleeve, out.sleeve_force[k]};
  const double* v0 = history.in_contact[p] ? &history.impact_velocity[p] : nullptr;
  const Eigen::Vector2d normal = wf.to_global({e.nx, e.ny});
  const Eigen::Vector2d wheel_point = wf.body.centre + wf.to_global({e.x, e.y});
  PairTotals totals;
  const PointForce f =
      add_point_force(c, K.stiffness, penetration, v0, normal, wheel_point, q, totals);
  record_pair(out, p, bounded, penetration, K.stiffness, f, totals);
}

// Wheel w against external sleeve k: search in the wheel frame, then the force at the
// deepest point (or at every interfering point, contact.points: all).
void external_contact(const Model& m, const ContactHistory& history, const WheelFrame& wf, int w,
                      int k, const Eigen::VectorXd& y, Workspace& ws, Evaluation& out) {
  const int nq = m.mechanism.coordinates();
  const int p = m.pair_ext(w, k);
  const int sb = Model::kSleeveExt0 + k;
  const BodyMotion sleeve = body_motion(y, nq, sb);
  const Eigen::Vector2d d = sleeve.centre - wf.body.centre;
  const double sx = wf.cos * d.x() + wf.sin * d.y(), sy = -wf.sin * d.x() + wf.cos * d.y();
  if (m.options.contact.search == ContactSearch::exact) {
    exact_external_contact(m, history, wf, w, k, sleeve, sx, sy, ws, out);
    return;
  }
  const WheelProfile& prof = m.profile;
  const bool brute = m.options.contact.search == ContactSearch::brute;
  const int hp = w * m.sleeves_ext + k;
  const NearestPoint nearest =
      brute ? nearest_point_brute(prof, sx, sy)
            : nearest_point_window(prof, m.profile_index, sx, sy,
                                   ws.hint_near[hp] ? ws.hint[hp] : -1);
  const double q = m.sleeve_radius[k];
  const double penetration = q - std::sqrt(nearest.distance2);  // computed once, here
  ws.hint[hp] = nearest.index;
  ws.hint_near[hp] = penetration > -kHintGap;
  if (!(penetration > 0.0)) return clear_pair(out, p);

  Contact c{m, ws.force, Model::kWheel0 + w, sb, wf.body, sleeve, out.sleeve_force[k]};
  const double* v0 = history.in_contact[p] ? &history.impact_velocity[p] : nullptr;
  // K at profile point i: the table's, or for a sleeve of another radius its own.
  const bool nominal = q == m.sleeve_radius_ext;
  auto stiffness = [&](int i) {
    if (nominal) return ContactStiffness{m.profile_stiffness[i], 0.0, m.profile_bounded[i] != 0};
    ContactStiffness k = external_stiffness(m.stiffness, prof.R[i], q);
    k.radius_bounded = m.stiffness.model == StiffnessModel::hertz &&
                       (prof.bounded[i] || k.radius_bounded);
    return k;
  };
  // The force at profile point i, inside the sleeve by delta (its own distance, d2).
  PairTotals totals;
  auto point = [&](int i, double delta, double d2) {
    const double dist = std::sqrt(d2);
    const Eigen::Vector2d normal = wf.to_global({(prof.x[i] - sx) / dist, (prof.y[i] - sy) / dist});
    const Eigen::Vector2d wheel_point = wf.body.centre + wf.to_global({prof.x[i], prof.y[i]});
    return add_point_force(c, stiffness(i).stiffness, delta, v0, normal, wheel_point, q, totals);
  };
  const int deepest = nearest.index;
  const PointForce f = point(deepest, penetration, nearest.distance2);
  const ContactStiffness K = stiffness(deepest);
  if (m.options.contact.points == ContactPoints::all) {
    // The interfering run around the deepest point, then (brute force only) any
    // interfering point outside it.
    const int n = prof.size();
    auto interference = [&](int i, double* d2) {
      *d2 = profile_distance2(prof, i, sx, sy);
      return q - std::sqrt(*d2);
    };
    int left = deepest, right = deepest;
    double d2;
    for (int i = (deepest + n - 1) % n, steps = 1; steps < n; i = (i + n - 1) % n, ++steps) {
      const double delta = interference(i, &d2);
      if (!(delta > 0.0)) break;
      point(i, delta, d2);
      left = i;
    }
    for (int i = (deepest + 1) % n, steps = 1; steps < n && i != left; i = (i + 1) % n, ++steps) {
      const double delta = interference(i, &d2);
      if (!(delta > 0.0)) break;
      point(i, delta, d2);
      right = i;
    }
    if (brute)
      for (int i = (right + 1) % n; i != left; i = (i + 1) % n) {
        const double delta = interference(i, &d2);
        if (delta > 0.0) point(i, delta, d2);
      }
  }
  record_pair(out, p, K.radius_bounded, penetration, K.stiffness, f, totals);
}

// Wheel w against internal sleeve j: a circle inside a circle, constant curvature.
void internal_contact(const Model& m, const ContactHistory& history, const WheelFrame& wf, int w,
                      int j, const Eigen::VectorXd& y, Workspace& ws, Evaluation& out) {
  const int nq = m.mechanism.coordinates();
  const int p = m.pair_int(w, j);
  const int sb = m.sleeve_int0() + j;
  const BodyMotion sleeve = body_motion(y, nq, sb);
  const Eigen::Vector2d hole = wf.body.centre + wf.to_global(m.holes[w][j]);
  const Eigen::Vector2d d = sleeve.centre - hole;
  const double dist = std::sqrt(d.x() * d.x() + d.y() * d.y());
  const double penetration = dist + m.sleeve_radius_int - m.hole_radius;
  if (!(penetration > 0.0)) return clear_pair(out, p);
  const Eigen::Vector2d normal = d / dist;  // hole centre to sleeve centre: pushes the wheel
  Contact c{
      m, ws.force, Model::kWheel0 + w, sb, wf.body, sleeve, out.sleeve_force[m.sleeves_ext + j]};
  const double K = m.hole_stiffness.stiffness;
  const double* v0 = history.in_contact[p] ? &history.impact_velocity[p] : nullptr;
  const PointForce f = contact_force(c, K, penetration, v0, normal, hole + m.hole_radius * normal,
                                     sleeve.centre + m.sleeve_radius_int * normal);
  PairTotals totals;
  totals.add(f);
  record_pair(out, p, m.hole_stiffness.radius_bounded, penetration, K, f, totals);
}

}  // namespace

void evaluate(const Model& m, const ContactHistory& history, double t, const Eigen::VectorXd& y,
              Workspace& ws, Evaluation& out, Eigen::VectorXd& dydt) {
  const int nq = m.mechanism.coordinates();
  // Kinematics.
  const DriverMotion drive = drive_motion(m.options.drive, t);
  std::array<WheelFrame, kWheels> wheel;
  for (int w = 0; w < kWheels; ++w) {
    const int b = Model::kWheel0 + w;
    wheel[w].body = body_motion(y, nq, b);
    dm::sincos(y[3 * b + 2], &wheel[w].sin, &wheel[w].cos);
  }
  std::fill(ws.force.begin(), ws.force.end(), 0.0);
  ws.force[3 * Model::kOutput + 2] = load_torque(m.options.load, t);  // opposes the -z turn
  for (Eigen::Vector2d& f : out.sleeve_force) f.setZero();

  // Contact search and contact forces.
  for (int w = 0; w < kWheels; ++w) {
    for (int k = 0; k < m.sleeves_ext; ++k)
      external_contact(m, history, wheel[w], w, k, y, ws, out);
    for (int j = 0; j < m.sleeves_int; ++j)
      internal_contact(m, history, wheel[w], w, j, y, ws, out);
  }

  // Eq. 2.
  dydt.head(nq) = y.tail(nq);
  m.mechanism.solve(y.data(), y.data() + nq, {&drive, 1}, ws.force.data(), dydt.data() + nq,
                    ws.lambda.data(), ws.solver);

  // Cam (eccentric bearing) forces, from the multipliers of the cam joints (D^T lambda is
  // the constraint force on the wheel), and the wheels' contact resultants, in the cam frame:
  // the input's angle plus the cam's, whose cos and sin the solve has just computed.
  const double ci = ws.solver.rotation[2 * Model::kInput];
  const double si = ws.solver.rotation[2 * Model::kInput + 1];
  for (int w = 0; w < kWheels; ++w) {
    const double c = ci * m.cam_turn[w].x() - si * m.cam_turn[w].y();
    const double s = si * m.cam_turn[w].x() + ci * m.cam_turn[w].y();
    auto to_cam = [&](double fx, double fy) {
      return Eigen::Vector2d(c * fx + s * fy, c * fy - s * fx);
    };
    const int row = m.cam_row[w], b = 3 * (Model::kWheel0 + w);
    out.cam_force[w] = to_cam(ws.lambda[row], ws.lambda[row + 1]);
    out.contact_force[w] = to_cam(ws.force[b], ws.force[b + 1]);
  }

  // Moments and powers (MODEL.md §7), forces taken at the sleeve centres.
  out.torque_in = ws.lambda[m.driver_row];
  out.housing_moment = 0.0;
  for (int k = 0; k < m.sleeves_ext; ++k) {
    const int b = Model::kSleeveExt0 + k;
    out.housing_moment += cross({y[3 * b], y[3 * b + 1]}, out.sleeve_force[k]);
  }
  double moment_out = 0.0;
  for (int j = 0; j < m.sleeves_int; ++j) {
    const int b = m.sleeve_int0() + j;
    moment_out += cross({y[3 * b], y[3 * b + 1]}, out.sleeve_force[m.sleeves_ext + j]);
  }
  out.torque_out = -moment_out;
  out.power_in = out.torque_in * y[nq + 3 * Model::kInput + 2];
  out.power_out = out.torque_out * -y[nq + 3 * Model::kOutput + 2];
  double dissipated = 0.0, damping = 0.0;  // two sums in pair order, in one loop
  for (int p = 0; p < m.pairs(); ++p) dissipated += out.dissipation[p], damping += out.damping[p];
  out.power_dissipated = dissipated;
  out.power_damping = damping;
}

void update_history(const Model& m, const Evaluation& at_new_state, ContactHistory& history) {
  for (int p = 0; p < m.pairs(); ++p) {
    if (at_new_state.contact[p] && !history.in_contact[p])
      history.impact_velocity[p] = at_new_state.rate[p];
    history.in_contact[p] = at_new_state.contact[p];
  }
  if (m.options.contact.search == ContactSearch::exact)
    history.parameter = at_new_state.parameter;
}

double kinetic_energy(const Model& m, const Eigen::VectorXd& y) {
  const std::span<const double> mass = m.mechanism.masses();
  const double* v = y.data() + mass.size();
  double e = 0.0;
  for (size_t i = 0; i < mass.size(); ++i) e += 0.5 * mass[i] * v[i] * v[i];
  return e;
}

void project(const Model& m, double t, Eigen::VectorXd& y, Workspace& ws) {
  const DriverMotion drive = drive_motion(m.options.drive, t);
  m.mechanism.project(y.data(), y.data() + m.mechanism.coordinates(), {&drive, 1}, ws.solver);
}

double constraint_violation(const Model& m, double t, const Eigen::VectorXd& y, Workspace& ws) {
  const DriverMotion drive = drive_motion(m.options.drive, t);
  m.mechanism.residual(y.data(), {&drive, 1}, ws.residual.data(), ws.solver);
  double worst = 0.0;
  for (double r : ws.residual) worst = std::max(worst, std::abs(r));
  return worst;
}

double wheel_lag(const Model& m, int wheel, const Eigen::VectorXd& y) {
  const double phi_in = y[3 * Model::kInput + 2];
  const double conjugate = -(phi_in + m.cam_angle[wheel] + dm::pi) / m.lobes;
  return y[3 * (Model::kWheel0 + wheel) + 2] - conjugate;
}

}  // namespace cyclo
