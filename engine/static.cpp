#include "engine/static.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <vector>

#include "engine/detmath.h"
#include "engine/metrics.h"
#include "engine/recording.h"
#include "engine/series_hash.h"

// Only basic IEEE-754 operations, std::sqrt and cyclo::dm below (MODEL.md §9).

namespace cyclo {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kArcmin = 180.0 * 60.0 / dm::pi;  // per rad
// A penetration this small (1e-8 N of Hertz force) counts as touching, not penetrating: the
// continuous profile's conjugate gaps are zero to rounding.
constexpr double kTouching = 1e-12;  // [m]
constexpr double kMaxStep = 1e-2;    // [rad], one Newton step at most (a lobe is 0.42)

inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}
inline Eigen::Vector2d perp(const Eigen::Vector2d& a) { return {-a.y(), a.x()}; }
Eigen::Vector2d turned(const Eigen::Vector2d& p, double angle) {
  double s, c;
  dm::sincos(angle, &s, &c);
  return {c * p.x() - s * p.y(), s * p.x() + c * p.y()};
}
Eigen::Vector2d polar(double r, double angle) { return turned({r, 0.0}, angle); }

// ---- a root of a falling function -------------------------------------------------------

struct Root {
  double x = 0.0, f = 0.0;
  bool converged = false;  // |f| <= tolerance, or no double left in the bracket
  int evaluations = 0;
};

// The root of a non-increasing f from x: Newton's steps on f's slope inside a bracket,
// bisection where a step would leave it, steps doubling from `step` outwards while one side
// is open and the slope gives no step. f(x) returns {f, df/dx}.
template <class F>
Root falling_root(F&& f, double x, double step, double tolerance, int max_evaluations = 400) {
  double lo = -kInf, hi = kInf;
  Root r;
  for (;;) {
    const auto [fx, slope] = f(x);
    ++r.evaluations;
    r.x = x, r.f = fx;
    if (std::abs(fx) <= tolerance) {
      r.converged = true;
      return r;
    }
    if (r.evaluations >= max_evaluations || !std::isfinite(fx)) return r;
    (fx > 0 ? lo : hi) = x;
    double next = slope < 0 ? x - fx / slope : x;
    if (std::abs(next - x) > kMaxStep) next = x + (next > x ? kMaxStep : -kMaxStep);
    if (!(next > lo && next < hi)) {
      if (std::isfinite(lo) && std::isfinite(hi)) {
        next = 0.5 * (lo + hi);
      } else {
        next = x + (fx > 0 ? step : -step);
        step *= 2;
      }
    }
    if (!(next > lo && next < hi)) {  // no double left between lo and hi
      r.converged = true;
      return r;
    }
    x = next;
  }
}

// ---- the gearbox with the input held ------------------------------------------------------

struct Frame {
  const Model& m;
  double input_angle;                          // phi_in [rad]
  std::array<Eigen::Vector2d, kWheels> centre;  // wheel centres on their cams [m]
  std::array<double, kWheels> conjugate;        // conjugate angles for the cams as made [rad]
  double output_nominal;                        // the output's rigid angle [rad]
  mutable std::vector<double> parameter;        // (wheels x z_k) exact search warm starts
};

Frame frame(const Model& m, double input_angle) {
  Frame f{m, input_angle, {}, {}, -input_angle / m.lobes + m.te_reference,
          std::vector<double>(kWheels * m.sleeves_ext, std::numeric_limits<double>::quiet_NaN())};
  for (int w = 0; w < kWheels; ++w) {
    f.centre[w] = polar(m.cam_radius, input_angle + m.cam_angle[w]);
    f.conjugate[w] = -(input_angle + m.cam_angle[w] + dm::pi) / m.lobes;
  }
  return f;
}

// The elastic force of the contact law (no rate: no damping) and its slope dF/ddelta.
std::pair<double, double> elastic_force(const NormalLaw& law, double K, double delta) {
  const double F = normal_force(law, K, delta, 0.0, 1.0).force;
  if (law.law == ContactLaw::kelvin_voigt) return {F, law.kelvin_voigt_stiffness};
  return {F, law.exponent * F / delta};
}

// One wheel's contacts at angle theta with the output at phi: its moment balance, the
// output's share, their tangents, and (when `out` is given) every contact recorded.
struct WheelContacts {
  double moment = 0.0;         // Q_w on the wheel about its centre [N m]
  double output_moment = 0.0;  // on the output about the axis, through this wheel's pins
  // -dQ/dq, the Hertz tangent: (theta, theta), (theta, phi), (phi, phi) [N m/rad]
  double k_ww = 0.0, k_wo = 0.0, k_oo = 0.0;
  double smallest_gap = kInf;  // external, min over sleeves of d - q [m]
  double gap_slope = 0.0;      // its d/dtheta [m/rad]
  int gap_sleeve = -1;
  Eigen::Vector2d resultant = Eigen::Vector2d::Zero();  // contact forces on the wheel [N]
};

WheelContacts wheel_contacts(const Frame& f, int w, double theta, double phi, bool forces,
                             Evaluation* out) {
  const Model& m = f.m;
  WheelContacts r;
  const Eigen::Vector2d c = f.centre[w];
  double st, ct;
  dm::sincos(theta, &st, &ct);
  const bool hertz = m.stiffness.model == StiffnessModel::hertz;
  for (int k = 0; k < m.sleeves_ext; ++k) {
    const int p = m.pair_ext(w, k);
    const Eigen::Vector2d d = m.sleeve_centre[k] - c;
    const double sx = ct * d.x() + st * d.y(), sy = -st * d.x() + ct * d.y();
    double& warm = f.parameter[p];
    const ExactPoint e = deepest_point_exact(m.exact_search, sx, sy, warm);
    if (e.searched) warm = e.t;
    const double q = m.sleeve_radius[k];
    const double gap = e.distance - q;
    const Eigen::Vector2d u(ct * e.nx - st * e.ny, st * e.nx + ct * e.ny);  // pushes the wheel
    const double arm = cross(m.sleeve_centre[k] - c, u);                     // = d distance/dtheta
    if (gap < r.smallest_gap) r.smallest_gap = gap, r.gap_slope = e.searched ? arm : 0.0, r.gap_sleeve = k;
    const double delta = -gap;  // computed once, here
    if (!forces || !(delta > 0.0)) continue;
    const double R = bound_radius(e.radius, m.stiffness.r_max);
    const ContactStiffness K = external_stiffness(m.stiffness, R, q);
    const auto [F, slope] = elastic_force(m.law, K.stiffness, delta);
    r.moment += F * arm;
    r.k_ww += slope * arm * arm;
    r.resultant += F * u;
    if (!out) continue;
    out->contact[p] = 1;
    out->bounded[p] = hertz && (R != e.radius || K.radius_bounded);
    out->penetration[p] = delta;
    out->stiffness[p] = K.stiffness;
    out->elastic[p] = elastic_energy(m.law, K.stiffness, delta);
    out->force[p] = F;
    out->parameter[p] = e.t;
    out->sleeve_force[k] -= F * u;
  }
  if (!forces) return r;
  double so, co;
  dm::sincos(phi, &so, &co);
  for (int j = 0; j < m.sleeves_int; ++j) {
    const Eigen::Vector2d& h = m.holes[w][j];
    const Eigen::Vector2d hole = c + Eigen::Vector2d(ct * h.x() - st * h.y(), st * h.x() + ct * h.y());
    const Eigen::Vector2d& q = m.pin[j];
    const Eigen::Vector2d pin(co * q.x() - so * q.y(), so * q.x() + co * q.y());
    const Eigen::Vector2d dv = pin - hole;
    const double dist = std::sqrt(dv.x() * dv.x() + dv.y() * dv.y());
    const double delta = dist + m.sleeve_radius_int - m.hole_radius;
    if (!(delta > 0.0)) continue;
    const Eigen::Vector2d n = dv / dist;  // hole centre to sleeve centre: pushes the wheel
    const double K = m.hole_stiffness.stiffness;
    const auto [F, slope] = elastic_force(m.law, K, delta);
    const double a_w = cross(hole - c, n), a_o = cross(pin, n);
    r.moment += F * a_w;
    r.output_moment -= F * a_o;
    r.k_ww += slope * a_w * a_w;
    r.k_wo -= slope * a_w * a_o;
    r.k_oo += slope * a_o * a_o;
    r.resultant += F * n;
    if (!out) continue;
    const int p = m.pair_int(w, j);
    out->contact[p] = 1;
    out->bounded[p] = m.hole_stiffness.radius_bounded;
    out->penetration[p] = delta;
    out->stiffness[p] = K;
    out->elastic[p] = elastic_energy(m.law, K, delta);
    out->force[p] = F;
    out->sleeve_force[m.sleeves_ext + j] -= F * n;
  }
  return r;
}

// ---- the rigid geometry -----------------------------------------------------------------

struct Interval {
  double lo = -kInf, hi = kInf;
};

// Wheel w's angles without external penetration, around its largest smallest gap.
std::optional<Interval> external_range(const Frame& f, int w, std::string* problem) {
  auto gap = [&](double theta) { return wheel_contacts(f, w, theta, 0.0, false, nullptr); };
  // The maximum of the smallest gap: where the binding sleeve's gap stops growing.
  const double start = f.conjugate[w];
  double lo = start, hi = start;
  for (double reach = 1e-5;; reach *= 2) {
    lo = start - reach, hi = start + reach;
    if (gap(lo).gap_slope > 0 && gap(hi).gap_slope < 0) break;
    if (reach > 0.1) break;  // a quarter lobe: the range is found below or not at all
  }
  for (int i = 0; i < 80 && hi - lo > 0; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (gap(mid).gap_slope > 0 ? lo : hi) = mid;
  }
  const double best = 0.5 * (lo + hi);
  const WheelContacts at = gap(best);
  if (at.smallest_gap < -kTouching) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "wheel %d penetrates external sleeve %02d by %.3g m at every angle (at its "
                  "best, %.9g rad)",
                  w + 1, at.gap_sleeve + 1, -at.smallest_gap, best);
    *problem = buf;
    return std::nullopt;
  }
  // Each end: the gap falls to 0 from the best angle (x = theta turned on, or turned back).
  auto end = [&](double sign) {
    auto fall = [&](double x) {
      const WheelContacts c = gap(best + sign * x);
      return std::pair{c.smallest_gap, sign * c.gap_slope};
    };
    return best + sign * falling_root(fall, 0.0, 1e-7, 1e-15).x;
  };
  return Interval{end(-1.0), end(+1.0)};
}

// The angles rho = theta_w - wheel_angle0 - phi of wheel w relative to the output at phi
// without internal penetration. Hole j sits at c + R(phi + rho) Q_j, its pin at
// Q' = R(phi) Q_j: no penetration while |Q' - c - R(rho) Q'| <= r_h - r_s, i.e.
// A cos rho + B sin rho >= C with A = (Q' - c).Q', B = (Q' - c).perp(Q'),
// C = (|Q' - c|^2 + |Q'|^2 - (r_h - r_s)^2) / 2: |rho - atan2(B, A)| <= acos(C / |(A, B)|).
std::optional<Interval> internal_range(const Frame& f, int w, double phi, std::string* problem) {
  const Model& m = f.m;
  const Eigen::Vector2d c = f.centre[w];
  const double g0 = m.hole_radius - m.sleeve_radius_int;
  Interval r{-dm::pi, dm::pi};
  for (int j = 0; j < m.sleeves_int; ++j) {
    const Eigen::Vector2d q = turned(m.pin[j], phi), v = q - c;
    const double A = v.dot(q), B = v.dot(perp(q));
    const double C = 0.5 * (v.squaredNorm() + q.squaredNorm() - g0 * g0);
    const double N = std::sqrt(A * A + B * B);
    const double alpha = dm::atan2(B, A);
    if (C > N) {  // touching to rounding: the circles' one common angle
      if (C - N > 1e-12 * N) {
        *problem = "wheel " + std::to_string(w + 1) + ": output pin " + std::to_string(j + 1) +
                   " penetrates its hole at every angle";
        return std::nullopt;
      }
      r.lo = std::max(r.lo, alpha), r.hi = std::min(r.hi, alpha);
      continue;
    }
    const double beta = C < -N ? dm::pi : dm::atan2(std::sqrt(N * N - C * C), C);
    r.lo = std::max(r.lo, alpha - beta), r.hi = std::min(r.hi, alpha + beta);
  }
  if (r.lo > r.hi) {  // empty by rounding, or truly
    const double mid = 0.5 * (r.lo + r.hi);
    double worst = 0.0;
    for (int j = 0; j < m.sleeves_int; ++j) {
      const Eigen::Vector2d q = turned(m.pin[j], phi);
      const Eigen::Vector2d hole = c + turned(q, mid);
      worst = std::max(worst, (q - hole).norm() - g0);
    }
    if (worst > kTouching) {
      *problem = "wheel " + std::to_string(w + 1) +
                 ": the output pins penetrate their holes at every angle of the wheel";
      return std::nullopt;
    }
    r.lo = r.hi = mid;
  }
  return r;
}

// The output angles that wheel w leaves free, from its external range E and its internal
// range at phi: phi = theta - wheel_angle0 - rho.
Interval output_range(const Model& m, int w, const Interval& E, const Interval& rho) {
  return {E.lo - m.wheel_angle0[w] - rho.hi, E.hi - m.wheel_angle0[w] - rho.lo};
}

struct RigidGeometry {
  std::string problem;
  std::array<Interval, kWheels> external, internal, output;
  Interval both;  // output angles free for both wheels
};

// The rigid ranges at the input angle of f, the internal ones at output angle phi
// (their dependence on phi is of second order: evaluated again at the result).
RigidGeometry rigid_geometry(const Frame& f, double phi) {
  RigidGeometry g;
  for (int w = 0; w < kWheels; ++w) {
    const auto E = external_range(f, w, &g.problem);
    if (!E) return g;
    g.external[w] = *E;
  }
  for (int pass = 0; pass < 2; ++pass) {
    g.both = {};
    for (int w = 0; w < kWheels; ++w) {
      const auto rho = internal_range(f, w, phi, &g.problem);
      if (!rho) return g;
      g.internal[w] = *rho;
      g.output[w] = output_range(f.m, w, g.external[w], *rho);
      g.both.lo = std::max(g.both.lo, g.output[w].lo);
      g.both.hi = std::min(g.both.hi, g.output[w].hi);
    }
    phi = std::clamp(phi, std::min(g.both.lo, g.both.hi), std::max(g.both.lo, g.both.hi));
  }
  if (g.both.lo > g.both.hi + 1e-12) {
    char buf[240];
    std::snprintf(buf, sizeof buf,
                  "the wheels leave no common output angle free: wheel 1 from %.9g to %.9g rad, "
                  "wheel 2 from %.9g to %.9g rad",
                  g.output[0].lo, g.output[0].hi, g.output[1].lo, g.output[1].hi);
    g.problem = buf;
  }
  return g;
}

// The pose nearest to `want` (output) and to the conjugate angles (wheels) that leaves
// nothing penetrating, with the output at phi in the common range.
Pose rigid_pose(const Frame& f, const RigidGeometry& g, double phi) {
  Pose p;
  p.output = phi;
  for (int w = 0; w < kWheels; ++w) {
    const double base = f.m.wheel_angle0[w] + phi;
    const double lo = std::max(g.external[w].lo, base + g.internal[w].lo);
    const double hi = std::min(g.external[w].hi, base + g.internal[w].hi);
    p.wheel[w] = std::clamp(f.conjugate[w], std::min(lo, hi), std::max(lo, hi));
  }
  return p;
}

// The largest penetration at pose p [m] (0 when nothing touches).
double largest_penetration(const Frame& f, const Pose& p) {
  Evaluation e(f.m);
  for (int w = 0; w < kWheels; ++w) wheel_contacts(f, w, p.wheel[w], p.output, true, &e);
  return *std::max_element(e.penetration.begin(), e.penetration.end());
}

// ---- the equilibrium --------------------------------------------------------------------

std::string format(const char* fmt, double a, double b = 0.0) {
  char buf[200];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  return buf;
}

// The evaluation at pose p: contacts, the sleeves' and the cams' forces, the torques.
void record(const Frame& f, const Pose& p, Evaluation& e) {
  const Model& m = f.m;
  e = Evaluation(m);
  double torque_in = 0.0;
  for (int w = 0; w < kWheels; ++w) {
    const WheelContacts c = wheel_contacts(f, w, p.wheel[w], p.output, true, &e);
    // The cam frame: x along the eccentricity, turning with the input.
    double s, co;
    dm::sincos(f.input_angle + m.cam_angle[w], &s, &co);
    const Eigen::Vector2d local(co * c.resultant.x() + s * c.resultant.y(),
                                co * c.resultant.y() - s * c.resultant.x());
    e.contact_force[w] = local;
    e.cam_force[w] = -local;  // at rest the cam carries the wheel's contact resultant
    torque_in -= cross(f.centre[w], c.resultant);  // holds the input against the cams
  }
  double housing = 0.0, moment_out = 0.0;
  for (int k = 0; k < m.sleeves_ext; ++k) housing += cross(m.sleeve_centre[k], e.sleeve_force[k]);
  for (int j = 0; j < m.sleeves_int; ++j)
    moment_out += cross(turned(m.pin[j], p.output), e.sleeve_force[m.sleeves_ext + j]);
  e.torque_in = torque_in;
  e.torque_out = -moment_out;
  e.housing_moment = housing;
}

}  // namespace

double static_tolerance(double load) { return 1e-10 * std::max(std::abs(load), 1.0); }

Assembly assemble(const Model& m, double input_angle) {
  const Frame f = frame(m, input_angle);
  Assembly a;
  const double want = -input_angle / m.lobes;  // the nominal output angle
  RigidGeometry g = rigid_geometry(f, want);
  if (!g.problem.empty()) {
    a.problem = "no assembly without penetration: " + g.problem;
    return a;
  }
  const double phi = std::clamp(want, std::min(g.both.lo, g.both.hi), std::max(g.both.lo, g.both.hi));
  const Pose p = rigid_pose(f, g, phi);
  const double worst = largest_penetration(f, p);
  if (worst > kTouching) {
    a.problem = format("no assembly without penetration: %.3g m remains at the nearest pose", worst);
    return a;
  }
  a.wheel_angle = p.wheel;
  a.output_angle = p.output;
  return a;
}

RigidRange rigid_range(const Model& m, double input_angle) {
  const Frame f = frame(m, input_angle);
  RigidRange r;
  const RigidGeometry g = rigid_geometry(f, f.output_nominal);
  if (!g.problem.empty()) {
    r.problem = g.problem;
    return r;
  }
  auto edge = [&](double phi, bool high) {
    RigidEdge e;
    e.output_angle = phi;
    // Each wheel as far on as the output lets it (at the edge the binding one has no slack).
    const RigidGeometry at = rigid_geometry(f, phi);
    for (int w = 0; w < kWheels; ++w) {
      const double base = m.wheel_angle0[w] + phi;
      e.pose.wheel[w] = high ? std::min(at.external[w].hi, base + at.internal[w].hi)
                             : std::max(at.external[w].lo, base + at.internal[w].lo);
    }
    e.pose.output = phi;
    // Touching: within kTouching of contact, external and internal.
    for (int w = 0; w < kWheels; ++w) {
      const double theta = e.pose.wheel[w];
      double st, ct;
      dm::sincos(theta, &st, &ct);
      for (int k = 0; k < m.sleeves_ext; ++k) {
        const Eigen::Vector2d d = m.sleeve_centre[k] - f.centre[w];
        const ExactPoint x = deepest_point_exact(m.exact_search, ct * d.x() + st * d.y(),
                                                 -st * d.x() + ct * d.y(), -1.0);
        if (x.searched && x.distance - m.sleeve_radius[k] <= kTouching) e.pairs.push_back(m.pair_ext(w, k));
      }
      for (int j = 0; j < m.sleeves_int; ++j) {
        const Eigen::Vector2d pin = turned(m.pin[j], phi);
        const Eigen::Vector2d hole = f.centre[w] + turned(m.holes[w][j], theta);
        if ((pin - hole).norm() + m.sleeve_radius_int - m.hole_radius >= -kTouching)
          e.pairs.push_back(m.pair_int(w, j));
      }
    }
    return e;
  };
  r.low = edge(g.both.lo, false);
  r.high = edge(std::max(g.both.lo, g.both.hi), true);
  return r;
}

Equilibrium static_equilibrium(const Model& m, double input_angle, double load, const Pose* start,
                               Evaluation* out) {
  const Frame f = frame(m, input_angle);
  Equilibrium eq;
  Pose pose;
  if (start) {
    pose = *start;
  } else {
    const RigidGeometry g = rigid_geometry(f, f.output_nominal);
    if (!g.problem.empty()) {
      eq.problem = g.problem;
      return eq;
    }
    pose = rigid_pose(f, g, std::clamp(f.output_nominal, std::min(g.both.lo, g.both.hi),
                                       std::max(g.both.lo, g.both.hi)));
  }
  const double tol = static_tolerance(load);
  std::array<WheelContacts, kWheels> at;
  bool wheels_converged = true;  // at the last output angle tried
  // Each wheel's balance at output angle phi, from its last angle.
  auto balance_wheels = [&](double phi) {
    wheels_converged = true;
    for (int w = 0; w < kWheels; ++w) {
      auto wheel = [&](double theta) {
        at[w] = wheel_contacts(f, w, theta, phi, true, nullptr);
        return std::pair{at[w].moment, -at[w].k_ww};
      };
      const Root r = falling_root(wheel, pose.wheel[w], 1e-7, 0.1 * tol);
      eq.evaluations += r.evaluations;
      wheels_converged &= r.converged;
      pose.wheel[w] = r.x;
    }
  };
  auto output = [&](double phi) {
    balance_wheels(phi);
    double F = load, slope = 0.0;
    for (int w = 0; w < kWheels; ++w) {
      F += at[w].output_moment;
      slope -= at[w].k_oo;
      if (at[w].k_ww > 0.0) slope += at[w].k_wo * at[w].k_wo / at[w].k_ww;
    }
    return std::pair{F, slope};
  };
  const Root r = falling_root(output, pose.output, 1e-7, tol);
  // The wheels at the output's last angle (the root's last evaluation).
  pose.output = r.x;
  eq.pose = pose;
  eq.residual = std::max({std::abs(r.f), std::abs(at[0].moment), std::abs(at[1].moment)});
  eq.converged = r.converged && wheels_converged && std::isfinite(r.f);
  if (!eq.converged)
    eq.problem = format("the static equilibrium did not converge: moment residual %.3g N m "
                        "(tolerance %.3g N m)", eq.residual, tol);
  if (out) record(f, pose, *out);
  return eq;
}

namespace {

// The state vector of a pose (velocities 0), for the recorder's row.
Eigen::VectorXd pose_state(const Model& m, double input_angle, const Pose& p) {
  Eigen::VectorXd y = Eigen::VectorXd::Zero(m.initial_state.size());
  y.head(y.size() / 2) = m.initial_state.head(y.size() / 2);
  y[3 * Model::kInput + 2] = input_angle;
  for (int w = 0; w < kWheels; ++w) {
    const Eigen::Vector2d c = polar(m.cam_radius, input_angle + m.cam_angle[w]);
    y.segment<3>(3 * (Model::kWheel0 + w)) << c.x(), c.y(), p.wheel[w];
  }
  y[3 * Model::kOutput + 2] = p.output;
  for (int j = 0; j < m.sleeves_int; ++j)
    y.segment<2>(3 * (m.sleeve_int0() + j)) = turned(m.pin[j], p.output);
  return y;
}

}  // namespace

SimulationResult static_analysis(const Model& m, const RunControl& control) {
  const auto wall_start = std::chrono::steady_clock::now();
  SimulationResult result;
  const auto table = metric_table();
  result.metrics.assign(table.size(), std::nullopt);
  auto set = [&](std::string_view name, std::optional<double> v) {
    for (size_t i = 0; i < table.size(); ++i)
      if (table[i].name == name) result.metrics[i] = v;
  };
  const std::vector<std::string> names = channel_names(m);
  if (control.sink) control.sink->columns(names);
  auto finish = [&](std::string reason) {
    result.termination = reason.empty() ? Termination::completed : Termination::diverged;
    result.failure_reason = std::move(reason);
    set("converged", result.termination == Termination::completed ? 1.0 : 0.0);
    result.wall_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    return result;
  };
  SeriesHash fingerprint;  // of the one row, as series_fingerprint_method() says
  result.series_fingerprint = fingerprint.hex();
  if (!m.assembly_problem.empty()) return finish(m.assembly_problem);

  const double phi_in = m.options.static_.input_angle, T = m.options.load.torque.value;
  Evaluation e(m);
  const Equilibrium eq = static_equilibrium(m, phi_in, T, nullptr, &e);
  if (!eq.converged) return finish(eq.problem);

  // The row of channels at the equilibrium, as a transient's first row.
  Recorder rec(m);
  const Eigen::VectorXd y = pose_state(m, phi_in, eq.pose);
  rec.start(y, e);
  const double t = 0.0;
  std::vector<double> forces(m.pairs());
  for (int p = 0; p < m.pairs(); ++p) forces[p] = rec.row()[rec.pair_column(p, kFn)];
  fingerprint.update(&t, sizeof t);
  fingerprint.update(y.data(), y.size() * sizeof(double));
  fingerprint.update(forces.data(), forces.size() * sizeof(double));
  result.series_fingerprint = fingerprint.hex();
  if (control.sink) control.sink->row(rec.row());

  const double te = eq.pose.output + phi_in / m.lobes - m.te_reference;  // [rad]
  set("te_mean", te * kArcmin * 60.0);
  set("torque_out_mean", e.torque_out);
  set("torque_in_mean", e.torque_in);
  set("housing_moment_mean", e.housing_moment);
  const std::span<const double> row = rec.row();
  set("force_ext_peak", row[kForceExtMax]);
  set("force_int_peak", row[kForceIntMax]);
  set("penetration_ext_peak", row[kPenetrationExtMax]);
  set("penetration_int_peak", row[kPenetrationIntMax]);
  double elastic = 0.0, k_min = kInf, k_max = 0.0;
  long contacts = 0, bounded = 0;
  for (int p = 0; p < m.pairs(); ++p) {
    elastic = std::max(elastic, e.elastic[p]);
    if (!e.contact[p]) continue;
    k_min = std::min(k_min, e.stiffness[p]), k_max = std::max(k_max, e.stiffness[p]);
    ++contacts, bounded += e.bounded[p];
  }
  set("energy_elastic_peak", elastic);
  if (contacts > 0) {
    set("stiffness_min", k_min), set("stiffness_max", k_max);
    set("radius_bounded_share", static_cast<double>(bounded) / static_cast<double>(contacts));
  }
  // Load sharing and the cams (MODEL.md §11), over both wheels.
  double in_contact = 0.0, fewest = kInf, most = 0.0, share = 0.0, cam = 0.0, cam_max = 0.0;
  for (int w = 0; w < kWheels; ++w) {
    double n = 0.0, total = 0.0, largest = 0.0;
    for (int k = 0; k < m.sleeves_ext; ++k) {
      const int p = m.pair_ext(w, k);
      n += e.contact[p];
      total += e.force[p];
      largest = std::max(largest, e.force[p]);
    }
    in_contact += n / kWheels, fewest = std::min(fewest, n), most = std::max(most, n);
    if (total > 0.0) share = std::max(share, largest / total);
    const double f = e.cam_force[w].norm();
    cam += f / kWheels, cam_max = std::max(cam_max, f);
  }
  set("sleeves_in_contact_mean", in_contact);
  set("sleeves_in_contact_min", fewest);
  set("sleeves_in_contact_max", most);
  set("load_share_max", share);
  set("cam_force_mean", cam);
  set("cam_force_max", cam_max);

  // The curve of this rated torque T: stiffness between T/2 and T, lost motion between
  // +-3% of T (MODEL.md §11); and the rigid lost motion.
  const RigidRange rigid = rigid_range(m, phi_in);
  if (rigid.problem.empty()) set("lost_motion_rigid", rigid.width() * kArcmin);
  if (T != 0.0) {
    const Equilibrium half = static_equilibrium(m, phi_in, 0.5 * T, &eq.pose);
    const Equilibrium up = static_equilibrium(m, phi_in, 0.03 * std::abs(T));
    const Equilibrium down = static_equilibrium(m, phi_in, -0.03 * std::abs(T));
    if (half.converged)
      set("torsional_stiffness", 0.5 * T / ((eq.pose.output - half.pose.output) * kArcmin));
    if (up.converged && down.converged)
      set("lost_motion", (up.pose.output - down.pose.output) * kArcmin);
    for (const Equilibrium* x : {&half, &up, &down})
      if (!x->converged) return finish(x->problem);
  }
  return finish("");
}

SimulationResult run_analysis(const Model& m, const RunControl& control) {
  return m.options.analysis == Analysis::static_ ? static_analysis(m, control)
                                                 : simulate(m, control);
}

}  // namespace cyclo
