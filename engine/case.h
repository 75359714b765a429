// A case: every input of one simulation, as plain option structs with in-class defaults
// (MODEL.md fixes each default). The YAML layer (runner/case_file) only fills these;
// validate() names the key and the broken bound. for_each_key() is the one list of case
// keys: YAML loading, --set, canonical hashing and did-you-mean suggestions all use it.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cyclo {

enum class Discretization { parametric, arc_length, adaptive };
enum class CurvatureMethod { circle3, fd, analytic };
enum class Precision { double_, single };
enum class ContactLaw { impact, hunt_crossley, lankarani_nikravesh, flores, kelvin_voigt };
enum class ContactPoints { deepest, all };
enum class ContactSearch { window, brute, exact };
enum class StiffnessModel { hertz, constant };
enum class Ramp { cubic, linear };
enum class Integrator { rk2, rk2_midpoint, rk4, dopri5 };
enum class DriftControl { none, projection };
enum class Analysis { dynamic, static_ };

// The YAML spelling of each enumerator, in declaration order.
std::span<const std::string_view> enum_names(Discretization);
std::span<const std::string_view> enum_names(CurvatureMethod);
std::span<const std::string_view> enum_names(Precision);
std::span<const std::string_view> enum_names(ContactLaw);
std::span<const std::string_view> enum_names(ContactPoints);
std::span<const std::string_view> enum_names(ContactSearch);
std::span<const std::string_view> enum_names(StiffnessModel);
std::span<const std::string_view> enum_names(Ramp);
std::span<const std::string_view> enum_names(Integrator);
std::span<const std::string_view> enum_names(DriftControl);
std::span<const std::string_view> enum_names(Analysis);
template <class E>
std::string_view enum_name(E e) {
  return enum_names(e)[static_cast<size_t>(e)];
}

struct Backlash {
  double equidistant = 0.0;  // dq [m]: sleeve radius in eq. 1 becomes q + dq
  double offset = 0.0;       // dRp [m]: pitch radius in eq. 1 becomes R_p - dRp
};

struct OutputMechanism {
  int pins = 8;                     // output pins, each with one internal sleeve
  double pin_circle_radius = 0.038;  // R_o [m]
  double sleeve_radius = 0.006;      // r_s [m], internal sleeve
  double hole_clearance = 0.0;       // [m], hole radius r_h = r_s + e + clearance
};

// A value per external sleeve, as written: none (0 for every sleeve, the default), one
// value for every sleeve, or gearbox.sleeves values (validate() checks the length). The
// forms that give the same values are one job: canonical() is what identifies it.
struct PerSleeve {
  std::vector<double> values;
  double at(int k) const { return values.empty() ? 0.0 : values[values.size() == 1 ? 0 : k]; }
  bool zero() const;  // every value 0 (also when none is written)
  // Empty when every value is 0, one value when all are equal, else the list; -0 is 0.
  std::vector<double> canonical() const;
  friend bool operator==(const PerSleeve& a, const PerSleeve& b);
};

// Manufacturing errors (MODEL.md §11), all 0 by default: the nominal gearbox bit for bit.
struct ErrorOptions {
  PerSleeve sleeve_radius;      // dr_k [m]: external sleeve k has radius q + dr_k
  PerSleeve sleeve_radial;      // [m]: its centre at R_p + dR_k from the axis (+ outward)
  PerSleeve sleeve_tangential;  // [m]: and moved by dT_k along its circle (+ counter-clockwise)
  double eccentricity = 0.0;    // de [m]: both cams at e + de (the wheels are cut for e)
  double phase = 0.0;           // [rad]: wheel 2's cam at pi + phase on the input shaft
};

struct GearboxOptions {
  double eccentricity = 0.0028;  // e [m]
  int sleeves = 16;              // z_k external sleeves; lobes z_s = z_k - 1
  double short_width = 0.7;      // m, short-width coefficient
  double sleeve_radius = 0.006;  // q [m], external sleeve
  Backlash backlash;
  OutputMechanism output;
  ErrorOptions errors;
};

// A value that may change with time: a constant (a number in a case file, as before) or a
// profile of the time t [s]. Outside its points a ramp, table or steps profile holds its
// first value before and its last after.
struct TimeProfile {
  enum class Shape { constant, ramp, sine, table, steps };
  Shape shape = Shape::constant;
  double value = 0.0;  // constant
  // ramp: linear from (t[0], v[0]) to (t[1], v[1]); table: the points (t[i], v[i]), linear
  // between; steps: v[0], then v[i] from t[i-1] on (one time fewer than values), each
  // change a cubic STEP that takes `transition` seconds.
  std::vector<double> t, v;
  double transition = 0.0;                                       // [s] steps
  double mean = 0.0, amplitude = 0.0, frequency = 0.0, phase = 0.0;  // sine: mean + amplitude
                                                                     // sin(2 pi frequency t + phase)
  TimeProfile() = default;
  TimeProfile(double constant) : value(constant) {}  // NOLINT: a number is a constant
  bool constant() const { return shape == Shape::constant; }
  friend bool operator==(const TimeProfile&, const TimeProfile&) = default;
};
std::span<const std::string_view> shape_names();  // YAML spelling of TimeProfile::Shape

struct ProfileOptions {
  Discretization discretization = Discretization::arc_length;
  int points = 4000;                                   // N
  double bisection_tol = 1.0e-5;                       // eq. 15, in t [rad]
  CurvatureMethod curvature = CurvatureMethod::fd;     // eq. 3 with eqs. 4-7
  double fd_step = 1.0e-2;                             // h [rad]
  Precision fd_precision = Precision::double_;         // single: eqs. 1, 4-7 in float
  Precision circle3_precision = Precision::double_;    // single: eqs. 17-19 in float
};

struct BodyOptions {
  double mass;     // [kg]
  double inertia;  // [kg m^2] about the body's centre
};

struct BodiesOptions {  // paper Table 3
  BodyOptions input_shaft{0.2341, 1.846e-6};
  BodyOptions output_shaft{1.6345, 1.373e-4};
  BodyOptions wheel{0.5998, 1.575e-4};
  BodyOptions sleeve_ext{0.048, 1.101e-5};
  BodyOptions sleeve_int{0.048, 1.101e-5};
};

struct FrictionOptions {
  double mu = 0.05;
  double transition_velocity = 5.0e-5;  // v_s [m/s], Coulomb ramp on slip velocity
};

struct ContactOptions {
  ContactLaw law = ContactLaw::impact;
  double exponent = 1.5;              // p
  double damping = 300.0;             // C [N s/m]
  double damping_depth = 1.0e-4;      // d_max [m] of the IMPACT damping ramp
  double restitution = 0.8;           // e, Lankarani-Nikravesh and Flores
  double impact_velocity_min = 1.0e-3;  // floor of v0 [m/s]
  double hunt_crossley_alpha = 0.0;   // [s/m]
  double kelvin_voigt_stiffness = 1.0e8;  // K_lin [N/m]
  FrictionOptions friction;
  ContactPoints points = ContactPoints::deepest;
  ContactSearch search = ContactSearch::window;  // exact: the continuous profile
};

struct StiffnessOptions {
  StiffnessModel model = StiffnessModel::hertz;
  double youngs_modulus = 2.06e11;  // E [Pa], both bodies
  double poisson = 0.3;             // nu
  double constant = 31622777.0;     // K [N/m^1.5], constant model
  double r_max = 1.0;               // bound on |R| and R* [m]
  std::optional<double> k_min;      // [N/m^p], none = no bound
  std::optional<double> k_max;
};

struct DriveOptions {
  TimeProfile speed_rpm = 500.0;  // a profile from t = 0 replaces the ramp below
  double ramp_time = 0.2;         // [s] from rest to a constant speed
  Ramp ramp = Ramp::cubic;
};

struct LoadOptions {
  TimeProfile torque = 22.0;  // [N m] on the output shaft, opposing its rotation
};

struct StaticOptions {
  double input_angle = 0.0;  // phi_in [rad], held (analysis: static)
};

struct BaumgarteOptions {
  double alpha = 0.0;  // [1/s]
  double beta = 0.0;   // [1/s^2]
};

// The most steps a run may take: t_end / dt, and for dopri5 t_end / dt_min (its smallest
// step). Far above any run that ends (1e10 paper-case steps are 30 hours), far below the
// 2^63 a step count holds.
constexpr double kMaxSteps = 1e10;

struct SolverOptions {
  Integrator integrator = Integrator::rk2;
  double dt = 1.0e-5;  // [s] fixed step; first step of dopri5
  double rtol = 1.0e-6;
  double atol = 1.0e-9;
  double dt_min = 1.0e-8;
  double dt_max = 1.0e-4;
  double t_end = 0.5;  // [s]
  BaumgarteOptions baumgarte;
  // single: y and t rounded to float after every step (MODEL.md §10)
  Precision state_precision = Precision::double_;
  // projection: q and v onto the constraints after every step (MODEL.md §10)
  DriftControl drift_control = DriftControl::none;
  // Ensemble member k: wheel 1 starts k ulps off its conjugate angle (MODEL.md §10);
  // 0 is the plain job.
  int perturbation = 0;
};

// The largest solver.perturbation: 1000 ulps of wheel 1's angle are 2.8e-14 rad in double
// state (far below any tolerance of a gearbox), and 1.5e-5 rad in float state.
constexpr int kMaxPerturbation = 1000;

struct FailureOptions {
  double penetration = 1.0e-3;  // delta_fail [m]
  double force = 1.0e6;         // F_fail [N]
};

struct MetricsOptions {
  std::array<double, 2> window{0.25, 0.5};  // [s] steady-state window of the statistics
};

struct OutputOptions {
  int every = 10;  // time-series decimation [steps]; not part of a job's identity
};

struct Case {
  GearboxOptions gearbox;
  ProfileOptions profile;
  BodiesOptions bodies;
  ContactOptions contact;
  StiffnessOptions stiffness;
  DriveOptions drive;
  LoadOptions load;
  Analysis analysis = Analysis::dynamic;  // static: the equilibrium under load (MODEL.md §11)
  StaticOptions static_;
  SolverOptions solver;
  FailureOptions failure;
  MetricsOptions metrics;
  OutputOptions output;
};

// One broken rule of a case: the dotted key it concerns and what was expected.
struct CaseProblem {
  std::string key;
  std::string message;
};
std::vector<CaseProblem> validate(const Case& c);

// The smallest convex radius of the sleeve-centre epitrochoid: eq. 1 undercuts when
// q + dq reaches it (MODEL.md §1).
double undercut_limit(const GearboxOptions& g);

// Calls f(key, member) for every case key, in one fixed order. member is a reference to a
// double, int, enum, std::optional<double>, std::array<double, 2>, PerSleeve or
// TimeProfile. Case_ may be const.
template <class Case_, class F>
void for_each_key(Case_& c, F&& f) {
  auto& g = c.gearbox;
  f("gearbox.eccentricity", g.eccentricity);
  f("gearbox.sleeves", g.sleeves);
  f("gearbox.short_width", g.short_width);
  f("gearbox.sleeve_radius", g.sleeve_radius);
  f("gearbox.backlash.equidistant", g.backlash.equidistant);
  f("gearbox.backlash.offset", g.backlash.offset);
  f("gearbox.output.pins", g.output.pins);
  f("gearbox.output.pin_circle_radius", g.output.pin_circle_radius);
  f("gearbox.output.sleeve_radius", g.output.sleeve_radius);
  f("gearbox.output.hole_clearance", g.output.hole_clearance);
  f("gearbox.errors.sleeve_radius", g.errors.sleeve_radius);
  f("gearbox.errors.sleeve_radial", g.errors.sleeve_radial);
  f("gearbox.errors.sleeve_tangential", g.errors.sleeve_tangential);
  f("gearbox.errors.eccentricity", g.errors.eccentricity);
  f("gearbox.errors.phase", g.errors.phase);
  auto& p = c.profile;
  f("profile.discretization", p.discretization);
  f("profile.points", p.points);
  f("profile.bisection_tol", p.bisection_tol);
  f("profile.curvature", p.curvature);
  f("profile.fd_step", p.fd_step);
  f("profile.fd_precision", p.fd_precision);
  f("profile.circle3_precision", p.circle3_precision);
  auto& b = c.bodies;
  f("bodies.input_shaft.mass", b.input_shaft.mass);
  f("bodies.input_shaft.inertia", b.input_shaft.inertia);
  f("bodies.output_shaft.mass", b.output_shaft.mass);
  f("bodies.output_shaft.inertia", b.output_shaft.inertia);
  f("bodies.wheel.mass", b.wheel.mass);
  f("bodies.wheel.inertia", b.wheel.inertia);
  f("bodies.sleeve_ext.mass", b.sleeve_ext.mass);
  f("bodies.sleeve_ext.inertia", b.sleeve_ext.inertia);
  f("bodies.sleeve_int.mass", b.sleeve_int.mass);
  f("bodies.sleeve_int.inertia", b.sleeve_int.inertia);
  auto& k = c.contact;
  f("contact.law", k.law);
  f("contact.exponent", k.exponent);
  f("contact.damping", k.damping);
  f("contact.damping_depth", k.damping_depth);
  f("contact.restitution", k.restitution);
  f("contact.impact_velocity_min", k.impact_velocity_min);
  f("contact.hunt_crossley_alpha", k.hunt_crossley_alpha);
  f("contact.kelvin_voigt_stiffness", k.kelvin_voigt_stiffness);
  f("contact.friction.mu", k.friction.mu);
  f("contact.friction.transition_velocity", k.friction.transition_velocity);
  f("contact.points", k.points);
  f("contact.search", k.search);
  auto& s = c.stiffness;
  f("stiffness.model", s.model);
  f("stiffness.youngs_modulus", s.youngs_modulus);
  f("stiffness.poisson", s.poisson);
  f("stiffness.constant", s.constant);
  f("stiffness.r_max", s.r_max);
  f("stiffness.k_min", s.k_min);
  f("stiffness.k_max", s.k_max);
  f("drive.speed_rpm", c.drive.speed_rpm);
  f("drive.ramp_time", c.drive.ramp_time);
  f("drive.ramp", c.drive.ramp);
  f("load.torque", c.load.torque);
  f("analysis", c.analysis);
  f("static.input_angle", c.static_.input_angle);
  auto& v = c.solver;
  f("solver.integrator", v.integrator);
  f("solver.dt", v.dt);
  f("solver.rtol", v.rtol);
  f("solver.atol", v.atol);
  f("solver.dt_min", v.dt_min);
  f("solver.dt_max", v.dt_max);
  f("solver.t_end", v.t_end);
  f("solver.baumgarte.alpha", v.baumgarte.alpha);
  f("solver.baumgarte.beta", v.baumgarte.beta);
  f("solver.state_precision", v.state_precision);
  f("solver.drift_control", v.drift_control);
  f("solver.perturbation", v.perturbation);
  f("failure.penetration", c.failure.penetration);
  f("failure.force", c.failure.force);
  f("metrics.window", c.metrics.window);
  f("output.every", c.output.every);
}

// Keys that change what is recorded, not what is computed: left out of a job's identity.
inline bool is_output_key(std::string_view key) { return key.starts_with("output."); }

// Keys added after cyclo 0.1.0 fixed the identity of a job: left out of the identity while
// they hold their default (which reproduces the earlier behaviour), so that a job keeps
// its id when cyclo gains a key. Every new key is listed here.
bool is_later_key(std::string_view key);

}  // namespace cyclo
