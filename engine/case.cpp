#include "engine/case.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <fmt/format.h>

#include "engine/detmath.h"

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
CYCLO_ENUM_NAMES(Analysis, "dynamic", "static")
#undef CYCLO_ENUM_NAMES

std::span<const std::string_view> shape_names() {
  static constexpr std::string_view names[] = {"constant", "ramp", "sine", "table", "steps"};
  return names;
}

bool PerSleeve::zero() const {
  return std::all_of(values.begin(), values.end(), [](double x) { return x == 0.0; });
}

namespace {
// The canonical form of p without a copy: its values, one value (in *single) or none.
std::span<const double> canonical_view(const PerSleeve& p, double* single) {
  const std::vector<double>& v = p.values;
  if (v.empty() || p.zero()) return {};
  if (std::all_of(v.begin(), v.end(), [&](double x) { return x == v[0]; })) {
    *single = v[0];
    return {single, 1};
  }
  return v;
}
}  // namespace

std::vector<double> PerSleeve::canonical() const {
  double single = 0.0;
  const std::span<const double> c = canonical_view(*this, &single);
  std::vector<double> out(c.begin(), c.end());
  for (double& x : out) x += 0.0;  // -0 is 0
  return out;
}

bool operator==(const PerSleeve& a, const PerSleeve& b) {
  double sa = 0.0, sb = 0.0;
  const std::span<const double> ca = canonical_view(a, &sa), cb = canonical_view(b, &sb);
  return std::equal(ca.begin(), ca.end(), cb.begin(), cb.end());
}

bool is_later_key(std::string_view key) {
  static constexpr std::string_view kLater[] = {
      "profile.circle3_precision",  // the paper's numerics (issue 15)
      "solver.state_precision",
      "solver.drift_control",
      "gearbox.errors.sleeve_radius", "gearbox.errors.sleeve_radial",
      "gearbox.errors.sleeve_tangential", "gearbox.errors.eccentricity", "gearbox.errors.phase",
      "analysis", "static.input_angle",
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

// A time profile's points and parameters (MODEL.md §11); `may_jump`: a step may take no time.
void check_profile(Checker& check, std::string_view key, const TimeProfile& p, bool may_jump) {
  using Shape = TimeProfile::Shape;
  auto increasing = [&](const std::vector<double>& t, double gap, std::string_view what) {
    for (size_t i = 1; i < t.size(); ++i)
      if (!(t[i] >= t[i - 1] + gap && t[i] > t[i - 1])) {
        check.fail(key, fmt::format("{} must increase{} (got {} then {})", what,
                                    gap > 0 ? fmt::format(" by at least the transition {} s", gap) : "",
                                    t[i - 1], t[i]));
        return;
      }
  };
  auto from_zero = [&](const std::vector<double>& t) {
    if (!t.empty() && !(t[0] >= 0))
      check.fail(key, fmt::format("times must be at least 0 (got {})", t[0]));
  };
  switch (p.shape) {
    case Shape::constant:
      return;
    case Shape::ramp:
      from_zero(p.t);
      if (!(p.t[1] > p.t[0]))
        check.fail(key, fmt::format("ramp: end must be after start (got start {} s, end {} s)",
                                    p.t[0], p.t[1]));
      return;
    case Shape::sine:
      if (!(p.frequency > 0))
        check.fail(key, fmt::format("sine: frequency must be greater than 0 (got {})", p.frequency));
      return;
    case Shape::table:
      if (p.t.size() < 2)
        check.fail(key, fmt::format("table: needs at least two points (t, value) (got {})",
                                    p.t.size()));
      from_zero(p.t);
      increasing(p.t, 0.0, "table: the times");
      return;
    case Shape::steps:
      if (p.v.size() < 2)
        check.fail(key, fmt::format("steps: needs at least two values (got {})", p.v.size()));
      if (p.t.size() + 1 != p.v.size())
        check.fail(key, fmt::format("steps: needs one time fewer than values, the time of each "
                                    "change (got {} values, {} times)", p.v.size(), p.t.size()));
      if (may_jump ? !(p.transition >= 0) : !(p.transition > 0))
        check.fail(key, fmt::format("steps: transition must be {} (got {}){}",
                                    may_jump ? "at least 0" : "greater than 0", p.transition,
                                    may_jump ? "" : ": the driver is enforced at acceleration "
                                                    "level, so a speed cannot jump"));
      from_zero(p.t);
      increasing(p.t, p.transition, "steps: the times");
      return;
  }
}

// Manufacturing errors (MODEL.md §11): lengths, and no part turned inside out.
void check_errors(Checker& check, const GearboxOptions& g) {
  const ErrorOptions& e = g.errors;
  auto per_sleeve = [&](std::string_view key, const PerSleeve& p) {
    const size_t n = p.values.size();
    if (n > 1 && n != static_cast<size_t>(g.sleeves)) {
      check.fail(key, fmt::format("expected one value for every sleeve or a list of "
                                  "gearbox.sleeves = {} values (got {} values)", g.sleeves, n));
      return false;
    }
    return true;
  };
  // The first written value (for one sleeve, or for all) that leaves base + value <= 0.
  auto above_zero = [&](std::string_view key, const PerSleeve& p, double base, const char* what) {
    for (size_t i = 0; i < p.values.size(); ++i)
      if (!(base + p.values[i] > 0)) {
        const std::string which =
            p.values.size() == 1 ? "every sleeve" : fmt::format("sleeve {}", i + 1);
        check.fail(key, fmt::format("{} {} = {} m: it must stay above 0", which, what,
                                    base + p.values[i]));
        return;
      }
  };
  if (per_sleeve("gearbox.errors.sleeve_radius", e.sleeve_radius))
    above_zero("gearbox.errors.sleeve_radius", e.sleeve_radius, g.sleeve_radius,
               "has radius q + dr");
  per_sleeve("gearbox.errors.sleeve_tangential", e.sleeve_tangential);
  if (per_sleeve("gearbox.errors.sleeve_radial", e.sleeve_radial))
    above_zero("gearbox.errors.sleeve_radial", e.sleeve_radial,
               g.eccentricity * g.sleeves / g.short_width, "sits from the axis at R_p + dR");
  if (!(g.eccentricity + e.eccentricity > 0))
    check.fail("gearbox.errors.eccentricity",
               fmt::format("the cams' eccentricity e + de = {} m must stay above 0",
                           g.eccentricity + e.eccentricity));
  // The holes are cut for e: a larger cam eccentricity presses every pin into its hole.
  if (!(e.eccentricity <= g.output.hole_clearance))
    check.fail("gearbox.errors.eccentricity",
               fmt::format("must be at most gearbox.output.hole_clearance = {} m (got {} m): a "
                           "cam eccentricity above the holes' e presses every output pin into "
                           "its hole at any angle", g.output.hole_clearance, e.eccentricity));
  if (!(std::abs(e.phase) < dm::pi / (g.sleeves - 1)))
    check.fail("gearbox.errors.phase",
               fmt::format("must be less than half a lobe, pi / z_s = {:.6g} rad, in size (got {})",
                           dm::pi / (g.sleeves - 1), e.phase));
}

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
    if constexpr (std::is_same_v<T, PerSleeve>)
      for (double x : v.values) bad(x);
    if constexpr (std::is_same_v<T, TimeProfile>) {
      for (double x : {v.value, v.transition, v.mean, v.amplitude, v.frequency, v.phase}) bad(x);
      for (double x : v.t) bad(x);
      for (double x : v.v) bad(x);
    }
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
      last.eccentricity = g.eccentricity, last.sleeves = g.sleeves;
      last.short_width = g.short_width, last.backlash.offset = g.backlash.offset;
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
  check_errors(check, g);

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

  if (c.drive.speed_rpm.constant())
    check.ge("drive.speed_rpm", c.drive.speed_rpm.value, 0);
  else  // the driver is enforced at acceleration level: the speed cannot jump
    check_profile(check, "drive.speed_rpm", c.drive.speed_rpm, false);
  check.ge("drive.ramp_time", c.drive.ramp_time, 0);
  check_profile(check, "load.torque", c.load.torque, true);
  if (c.analysis == Analysis::static_ && !c.load.torque.constant())
    check.fail("load.torque", fmt::format("must be a constant with analysis: static (got a {} "
                                          "profile): a static equilibrium has one load",
                                          shape_names()[static_cast<size_t>(c.load.torque.shape)]));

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
