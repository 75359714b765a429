#include "engine/case.h"

#include <cmath>
#include <numbers>
#include <fmt/format.h>

namespace cyclo {

#define CYCLO_ENUM_NAMES(Enum, ...)                                  \
  std::span<const std::string_view> enum_names(Enum) {               \
    static constexpr std::string_view names[] = {__VA_ARGS__};       \
    return names;                                                    \
  }
CYCLO_ENUM_NAMES(Discretization, "parametric", "arc_length", "adaptive")
CYCLO_ENUM_NAMES(CurvatureMethod, "circle3", "fd", "analytic")
CYCLO_ENUM_NAMES(Precision, "double", "single")
CYCLO_ENUM_NAMES(ContactLaw, "impact", "hunt_crossley", "lankarani_nikravesh", "flores",
                 "kelvin_voigt")
CYCLO_ENUM_NAMES(ContactPoints, "deepest", "all")
CYCLO_ENUM_NAMES(ContactSearch, "window", "brute", "exact")
CYCLO_ENUM_NAMES(StiffnessModel, "hertz", "constant")
CYCLO_ENUM_NAMES(Ramp, "cubic", "linear")
CYCLO_ENUM_NAMES(Integrator, "rk2", "rk2_midpoint", "rk4", "dopri5")
CYCLO_ENUM_NAMES(DriftControl, "none", "projection")
#undef CYCLO_ENUM_NAMES

bool is_later_key(std::string_view key) {
  static constexpr std::string_view kLater[] = {
      "profile.circle3_precision",  // the paper's numerics (issue 15)
      "solver.state_precision",
      "solver.drift_control",
      "solver.perturbation",
  };
  for (std::string_view k : kLater)
    if (k == key) return true;
  return false;
}

namespace {

// Collects broken bounds, each naming its key (as Ceres' OPTION_GT does).
class Checker {
 public:
  explicit Checker(std::vector<CaseProblem>& out) : out_(out) {}
  void fail(std::string_view key, std::string msg) { out_.push_back({std::string(key), msg}); }
  void gt(std::string_view key, double v, double lo) {
    if (!(v > lo)) fail(key, fmt::format("must be greater than {} (got {})", lo, v));
  }
  void ge(std::string_view key, double v, double lo) {
    if (!(v >= lo)) fail(key, fmt::format("must be at least {} (got {})", lo, v));
  }
  void lt(std::string_view key, double v, double hi) {
    if (!(v < hi)) fail(key, fmt::format("must be less than {} (got {})", hi, v));
  }
  void le(std::string_view key, double v, double hi) {
    if (!(v <= hi)) fail(key, fmt::format("must be at most {} (got {})", hi, v));
  }

 private:
  std::vector<CaseProblem>& out_;
};

}  // namespace

std::vector<CaseProblem> validate(const Case& c) {
  std::vector<CaseProblem> problems;
  Checker check(problems);

  // No NaN or infinity anywhere in a case (MODEL.md §4).
  bool finite = true;
  auto finite_key = [&](std::string_view key, const auto& v) {
    using T = std::decay_t<decltype(v)>;
    auto bad = [&](double x) {
      if (!std::isfinite(x)) {
        check.fail(key, fmt::format("must be a finite number (got {})", x));
        finite = false;
      }
    };
    if constexpr (std::is_same_v<T, double>) bad(v);
    if constexpr (std::is_same_v<T, std::optional<double>>) {
      if (v) bad(*v);
    }
    if constexpr (std::is_same_v<T, std::array<double, 2>>) bad(v[0]), bad(v[1]);
  };
  for_each_key(c, finite_key);
  if (!finite) return problems;

  const auto& g = c.gearbox;
  check.gt("gearbox.eccentricity", g.eccentricity, 0);
  check.ge("gearbox.sleeves", g.sleeves, 3);
  check.gt("gearbox.short_width", g.short_width, 0);
  check.lt("gearbox.short_width", g.short_width, 1);
  check.gt("gearbox.sleeve_radius", g.sleeve_radius, 0);
  check.ge("gearbox.backlash.equidistant", g.backlash.equidistant, 0);
  check.ge("gearbox.backlash.offset", g.backlash.offset, 0);
  const double pitch = g.eccentricity * g.sleeves / g.short_width;
  check.lt("gearbox.backlash.offset", g.backlash.offset, pitch - g.eccentricity * g.sleeves);
  if (problems.empty()) {
    // Sweeps validate many cases with one gearbox: remember the last limit computed.
    thread_local GearboxOptions last{};
    thread_local double last_limit = undercut_limit(last);
    if (g.eccentricity != last.eccentricity || g.sleeves != last.sleeves ||
        g.short_width != last.short_width || g.backlash.offset != last.backlash.offset) {
      last = g;
      last_limit = undercut_limit(g);
    }
    const double limit = last_limit;
    if (!(g.sleeve_radius + g.backlash.equidistant < limit))
      check.fail(g.backlash.equidistant > 0 ? "gearbox.backlash.equidistant" : "gearbox.sleeve_radius",
                 fmt::format("sleeve radius q + dq = {} m undercuts the profile: it must stay "
                             "below the smallest convex radius of the epitrochoid, {:.6g} m",
                             g.sleeve_radius + g.backlash.equidistant, limit));
  }
  const auto& o = g.output;
  check.ge("gearbox.output.pins", o.pins, 1);
  check.gt("gearbox.output.pin_circle_radius", o.pin_circle_radius, 0);
  check.gt("gearbox.output.sleeve_radius", o.sleeve_radius, 0);
  check.ge("gearbox.output.hole_clearance", o.hole_clearance, 0);

  const auto& p = c.profile;
  check.ge("profile.points", p.points, 3);
  check.le("profile.points", p.points, 10'000'000);
  // Below 1e-15 halving t in [0, 2 pi] reaches adjacent doubles; above a quarter of the mean
  // parameter spacing 2 pi / points, neighbouring points could coincide.
  check.ge("profile.bisection_tol", p.bisection_tol, 1e-15);
  if (p.points >= 3 && p.points <= 10'000'000) {
    const double quarter = std::numbers::pi / (2.0 * p.points);
    if (!(p.bisection_tol < quarter))
      check.fail("profile.bisection_tol",
                 fmt::format("must be less than pi / (2 profile.points) = {:.6g} (got {}): a "
                             "quarter of the mean parameter spacing; a coarser tol would let "
                             "neighbouring points coincide",
                             quarter, p.bisection_tol));
  }
  check.gt("profile.fd_step", p.fd_step, 0);
  check.le("profile.fd_step", p.fd_step, 3.14159);

  auto body = [&](std::string_view mass_key, std::string_view inertia_key, const BodyOptions& b) {
    check.gt(mass_key, b.mass, 0);
    check.gt(inertia_key, b.inertia, 0);
  };
  body("bodies.input_shaft.mass", "bodies.input_shaft.inertia", c.bodies.input_shaft);
  body("bodies.output_shaft.mass", "bodies.output_shaft.inertia", c.bodies.output_shaft);
  body("bodies.wheel.mass", "bodies.wheel.inertia", c.bodies.wheel);
  body("bodies.sleeve_ext.mass", "bodies.sleeve_ext.inertia", c.bodies.sleeve_ext);
  body("bodies.sleeve_int.mass", "bodies.sleeve_int.inertia", c.bodies.sleeve_int);

  const auto& k = c.contact;
  check.gt("contact.exponent", k.exponent, 0);
  check.ge("contact.damping", k.damping, 0);
  check.gt("contact.damping_depth", k.damping_depth, 0);
  check.gt("contact.restitution", k.restitution, 0);
  check.le("contact.restitution", k.restitution, 1);
  check.gt("contact.impact_velocity_min", k.impact_velocity_min, 0);
  check.ge("contact.hunt_crossley_alpha", k.hunt_crossley_alpha, 0);
  check.gt("contact.kelvin_voigt_stiffness", k.kelvin_voigt_stiffness, 0);
  check.ge("contact.friction.mu", k.friction.mu, 0);
  check.gt("contact.friction.transition_velocity", k.friction.transition_velocity, 0);
  if (k.search == ContactSearch::exact && k.points == ContactPoints::all)
    check.fail("contact.points",
               "must be deepest with contact.search: exact (got all): the exact search finds "
               "the one deepest point of the continuous profile, there are no points to sum");

  const auto& s = c.stiffness;
  check.gt("stiffness.youngs_modulus", s.youngs_modulus, 0);
  check.gt("stiffness.poisson", s.poisson, -1);
  check.lt("stiffness.poisson", s.poisson, 0.5);
  check.gt("stiffness.constant", s.constant, 0);
  check.gt("stiffness.r_max", s.r_max, 0);
  if (s.k_min) check.ge("stiffness.k_min", *s.k_min, 0);
  if (s.k_max) check.gt("stiffness.k_max", *s.k_max, 0);
  if (s.k_min && s.k_max && *s.k_min > *s.k_max)
    check.fail("stiffness.k_max", fmt::format("must be at least stiffness.k_min = {} (got {})",
                                              *s.k_min, *s.k_max));

  check.ge("drive.speed_rpm", c.drive.speed_rpm, 0);
  check.ge("drive.ramp_time", c.drive.ramp_time, 0);

  const auto& v = c.solver;
  check.gt("solver.dt", v.dt, 0);
  check.gt("solver.rtol", v.rtol, 0);
  check.gt("solver.atol", v.atol, 0);
  check.gt("solver.dt_min", v.dt_min, 0);
  check.ge("solver.dt_max", v.dt_max, v.dt_min);
  check.ge("solver.t_end", v.t_end, v.dt);
  static_assert(kMaxSteps == 1e10, "the messages below name it");
  if (v.dt > 0 && !(v.t_end / v.dt <= kMaxSteps))
    check.fail("solver.dt", fmt::format("solver.t_end / solver.dt = {:.3g} steps, more than the "
                                        "1e10 a run may take: a larger solver.dt or a shorter "
                                        "solver.t_end (got dt = {}, t_end = {})",
                                        v.t_end / v.dt, v.dt, v.t_end));
  if (v.integrator == Integrator::dopri5 && v.dt_min > 0 && !(v.t_end / v.dt_min <= kMaxSteps))
    check.fail("solver.dt_min",
               fmt::format("solver.t_end / solver.dt_min = {:.3g} steps of dopri5 at its "
                           "smallest, more than the 1e10 a run may take: a larger "
                           "solver.dt_min or a shorter solver.t_end (got dt_min = {}, t_end = {})",
                           v.t_end / v.dt_min, v.dt_min, v.t_end));
  check.ge("solver.baumgarte.alpha", v.baumgarte.alpha, 0);
  check.ge("solver.baumgarte.beta", v.baumgarte.beta, 0);
  if (v.state_precision == Precision::single && v.integrator == Integrator::dopri5)
    check.fail("solver.state_precision",
               "must be double with solver.integrator: dopri5 (got single): dopri5's last stage "
               "is the next step's first, evaluated at the unrounded state");
  // A float time stops advancing where dt is below half its spacing.
  if (v.state_precision == Precision::single && v.t_end > 0 && v.dt > 0) {
    const float end = static_cast<float>(v.t_end);
    const double spacing = std::nextafter(end, INFINITY) - end;
    if (!(v.dt >= spacing))
      check.fail("solver.dt",
                 fmt::format("must be at least the float spacing at solver.t_end, {:.3g} s, with "
                             "solver.state_precision: single, whose time is a float (got dt = {}, "
                             "t_end = {})",
                             spacing, v.dt, v.t_end));
  }
  check.ge("solver.perturbation", v.perturbation, 0);
  check.le("solver.perturbation", v.perturbation, kMaxPerturbation);

  check.gt("failure.penetration", c.failure.penetration, 0);
  check.gt("failure.force", c.failure.force, 0);

  const auto& w = c.metrics.window;
  if (!(0 <= w[0] && w[0] < w[1] && w[1] <= v.t_end))
    check.fail("metrics.window",
               fmt::format("must be [begin, end] with 0 <= begin < end <= solver.t_end = {} "
                           "(got [{}, {}]){}", v.t_end, w[0], w[1],
                           w[1] > v.t_end ? "; a shorter solver.t_end needs metrics.window too" : ""));
  check.ge("output.every", c.output.every, 1);
  return problems;
}

}  // namespace cyclo
