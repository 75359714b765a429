// Contact laws, stiffness, friction and the deepest-point search (MODEL.md §4), as pure
// functions: values from their formulas, restitution from single impacts, and the window
// search against the brute-force one.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "engine/contact.h"
#include "engine/profile.h"
#include "engine/tableau.h"

namespace cyclo {
namespace {

TEST(Step, CubicBetweenBounds) {
  EXPECT_EQ(step(-1.0, 0.0, 2.0), 0.0);
  EXPECT_EQ(step(0.0, 0.0, 2.0), 0.0);
  EXPECT_EQ(step(2.0, 0.0, 2.0), 1.0);
  EXPECT_EQ(step(3.0, 0.0, 2.0), 1.0);
  EXPECT_DOUBLE_EQ(step(1.0, 0.0, 2.0), 0.5);
  EXPECT_DOUBLE_EQ(step(0.5, 0.0, 2.0), 3 * 0.0625 - 2 * 0.015625);
}

std::vector<NormalLaw> every_law() {
  std::vector<NormalLaw> laws;
  for (ContactLaw l :
       {ContactLaw::impact, ContactLaw::hunt_crossley, ContactLaw::lankarani_nikravesh,
        ContactLaw::flores, ContactLaw::kelvin_voigt}) {
    NormalLaw law;
    law.law = l;
    law.hunt_crossley_alpha = 0.5;
    laws.push_back(law);
  }
  return laws;
}

TEST(NormalForce, ZeroAtZeroPenetrationAndNeverNegative) {
  const double K = 1.0e10;
  for (const NormalLaw& law : every_law()) {
    SCOPED_TRACE(enum_name(law.law));
    for (double rate : {-10.0, -1.0, 0.0, 1.0, 10.0}) {
      EXPECT_EQ(normal_force(law, K, 0.0, rate, 1.0).force, 0.0);
      EXPECT_EQ(normal_force(law, K, -1e-6, rate, 1.0).force, 0.0);
    }
    for (double delta : {1e-9, 1e-7, 1e-5, 1e-3})
      for (double rate : {-1e3, -10.0, -0.1, 0.0, 0.1, 10.0}) {
        const NormalForce f = normal_force(law, K, delta, rate, 0.5);
        EXPECT_GE(f.force, 0.0);
        EXPECT_GE(f.dissipation, 0.0);
        if (f.force == 0.0) {
          EXPECT_EQ(f.dissipation, 0.0);  // clamped: no damping applied
        }
      }
  }
}

TEST(NormalForce, FormulaValues) {
  const double K = 2.0e10, d = 4.0e-6, rate = 0.02, v0 = 0.05;
  const double elastic = K * d * std::sqrt(d);
  NormalLaw law;  // impact: C = 300, d_max = 1e-4
  const double s = d / 1e-4, c = 300.0 * s * s * (3 - 2 * s);
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, v0).force, elastic + c * rate);
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, v0).dissipation, c * rate * rate);
  law.law = ContactLaw::hunt_crossley;
  law.hunt_crossley_alpha = 0.7;
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, v0).force, elastic * (1 + 0.7 * rate));
  law.law = ContactLaw::lankarani_nikravesh;
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, v0).force,
                   elastic * (1 + 3 * (1 - 0.64) / 4 * rate / v0));
  // v0 below the floor (gearbox contacts start at rest) uses impact_velocity_min.
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, 0.0).force,
                   elastic * (1 + 3 * (1 - 0.64) / 4 * rate / 1e-3));
  law.law = ContactLaw::flores;
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, v0).force,
                   elastic * (1 + 8 * 0.2 / (5 * 0.8) * rate / v0));
  law.law = ContactLaw::kelvin_voigt;  // linear, K and p unused
  EXPECT_DOUBLE_EQ(normal_force(law, K, d, rate, v0).force, 1e8 * d + 300 * rate);
  law.law = ContactLaw::impact;
  law.exponent = 2.2;
  EXPECT_NEAR(normal_force(law, K, d, 0.0, v0).force, K * std::pow(d, 2.2), 1e-12 * K);
}

TEST(NormalForce, ElasticEnergyIsEq20) {
  NormalLaw law;
  EXPECT_DOUBLE_EQ(elastic_energy(law, 3e10, 1e-5), 3e10 / 2.5 * std::pow(1e-5, 2.5));
  EXPECT_EQ(elastic_energy(law, 3e10, 0.0), 0.0);
  law.law = ContactLaw::kelvin_voigt;
  EXPECT_DOUBLE_EQ(elastic_energy(law, 3e10, 1e-5), 0.5 * 1e8 * 1e-10);
}

// normal_force's energy (what a run records) is elastic_energy's, bit for bit, for every law
// and exponent, also where the force is clamped to 0 (a fast separation: U stays).
TEST(NormalForce, EnergyIsElasticEnergy) {
  const double K = 1.0e10;
  for (NormalLaw law : every_law())
    for (double exponent : {1.5, 1.0, 2.2}) {
      law.exponent = exponent;
      SCOPED_TRACE(std::string(enum_name(law.law)) + " p = " + std::to_string(exponent));
      EXPECT_EQ(normal_force(law, K, 0.0, 1.0, 1.0).energy, 0.0);
      EXPECT_EQ(normal_force(law, K, -1e-6, 1.0, 1.0).energy, 0.0);
      for (double delta : {1e-9, 1e-7, 1e-5, 1e-3})
        for (double rate : {-1e3, -10.0, 0.0, 10.0}) {
          const NormalForce f = normal_force(law, K, delta, rate, 0.5);
          EXPECT_EQ(f.energy, elastic_energy(law, K, delta));
          EXPECT_GT(f.energy, 0.0);
        }
    }
}

// A mass m hitting a rigid wall at v_in, integrated with RK4 in fine steps until it leaves:
// the coefficient of restitution v_out / v_in.
class Drop : public OdeSystem {
 public:
  Drop(const NormalLaw& law, double stiffness, double mass, double v_in)
      : law_(law), k_(stiffness), m_(mass), v_in_(v_in) {}
  void derivative(int, double, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) override {
    // y = (delta, delta_dot); the wall pushes back with F_n.
    dydt[0] = y[1];
    dydt[1] = -normal_force(law_, k_, y[0], y[1], v_in_).force / m_;
  }
  double restitution() {
    const Tableau& tab = tableau(Integrator::rk4);
    Eigen::VectorXd y(2), y_new(2);
    y << 0.0, v_in_;
    RkWorkspace ws(2);
    const double h = 5e-8;  // [s], about 6000 steps per contact
    for (int n = 0; n < 1000000; ++n) {
      derivative(0, 0.0, y, ws.k[0]);
      rk_step(tab, *this, 0.0, h, y, y_new, ws);
      y = y_new;
      if (y[0] < 0.0) return -y[1] / v_in_;
    }
    return NAN;
  }

 private:
  NormalLaw law_;
  double k_, m_, v_in_;
};

double drop(const NormalLaw& law, double stiffness = 1e10) {
  return Drop(law, stiffness, 1.0, 1.0).restitution();
}

TEST(Restitution, LankaraniNikravesh) {
  NormalLaw law;
  law.law = ContactLaw::lankarani_nikravesh;
  law.restitution = 0.8;
  EXPECT_NEAR(drop(law), 0.85, 0.01);
  law.restitution = 0.98;  // the law is derived for e near 1
  EXPECT_NEAR(drop(law), 0.98, 0.002);
}

TEST(Restitution, Flores) {
  NormalLaw law;
  law.law = ContactLaw::flores;
  law.restitution = 0.8;
  EXPECT_NEAR(drop(law), 0.79, 0.01);
  law.restitution = 0.5;
  EXPECT_NEAR(drop(law), 0.5, 0.03);
}

TEST(Restitution, KelvinVoigtIsTheDampedOscillator) {
  NormalLaw law;
  law.law = ContactLaw::kelvin_voigt;
  law.kelvin_voigt_stiffness = 1e8;
  const double zeta = 0.05, omega = std::sqrt(1e8 / 1.0);
  law.damping = 2 * zeta * omega * 1.0;
  const double linear = std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta));
  // The clamp releases the mass where k delta + c delta_dot = 0, just before delta = 0:
  // delta(t) = v/w_d e^(-zeta w t) sin(w_d t) gives that instant and the exit speed.
  const double wd = omega * std::sqrt(1 - zeta * zeta);
  const double phase =
      M_PI - std::atan(2 * zeta * std::sqrt(1 - zeta * zeta) / (1 - 2 * zeta * zeta));
  const double t = phase / wd;
  const double clamped =
      -std::exp(-zeta * omega * t) * (std::cos(phase) - zeta * omega / wd * std::sin(phase));
  const double e = drop(law);
  EXPECT_NEAR(e, clamped, 2e-4);
  EXPECT_NEAR(e, linear, 0.01 * linear);
}

TEST(Restitution, HuntCrossleyFallsWithAlpha) {
  NormalLaw law;
  law.law = ContactLaw::hunt_crossley;
  law.hunt_crossley_alpha = 0.0;
  double previous = drop(law);
  EXPECT_NEAR(previous, 1.0, 1e-6);
  for (double alpha : {0.05, 0.2, 0.5, 1.0}) {
    law.hunt_crossley_alpha = alpha;
    const double e = drop(law);
    EXPECT_LT(e, previous) << alpha;
    previous = e;
  }
  // Hunt-Crossley's own estimate alpha = 3(1 - e)/(2 v_in) for e near 1.
  law.hunt_crossley_alpha = 1.5 * 0.05;
  EXPECT_NEAR(drop(law), 0.95, 0.01);
}

TEST(Restitution, ImpactLosesOnlyWithDamping) {
  NormalLaw law;  // impact
  law.damping = 0.0;
  EXPECT_NEAR(drop(law), 1.0, 1e-6);
  law.damping = 2000.0;
  const double e = drop(law);
  EXPECT_LT(e, 0.99);
  EXPECT_GT(e, 0.0);
}

// ---- stiffness -------------------------------------------------------------------------

StiffnessLaw steel() {
  return stiffness_law(StiffnessOptions{});
}

TEST(Stiffness, HertzFormula) {
  const StiffnessLaw law = steel();
  const double e_star = 2.06e11 / (2 * (1 - 0.09));
  EXPECT_DOUBLE_EQ(law.effective_modulus, e_star);
  const ContactStiffness k = external_stiffness(law, 0.02, 0.006);  // convex point
  const double r = 1 / (1 / 0.02 + 1 / 0.006);
  EXPECT_NEAR(k.effective_radius, r, 1e-15);
  EXPECT_NEAR(k.stiffness, 4.0 / 3.0 * e_star * std::sqrt(r), 1e-6 * k.stiffness);
  EXPECT_FALSE(k.radius_bounded);
  // A concave point wider than the sleeve: 1/R* = 1/q - 1/|R|.
  const ContactStiffness c = external_stiffness(law, -0.0075, 0.006);
  EXPECT_NEAR(c.effective_radius, 1 / (1 / 0.006 - 1 / 0.0075), 1e-12);
  EXPECT_GT(c.stiffness, k.stiffness);
  // Internal sleeve in its hole.
  const ContactStiffness in = internal_stiffness(law, 0.006, 0.0088);
  EXPECT_NEAR(in.effective_radius, 0.006 * 0.0088 / 0.0028, 1e-12);
}

TEST(Stiffness, BoundedAndConformal) {
  StiffnessLaw law = steel();
  const double k_max_radius = 4.0 / 3.0 * law.effective_modulus;  // sqrt(r_max = 1 m)
  // Concave just wider than the sleeve: R* = 3.6 m, bounded to r_max.
  const ContactStiffness near = external_stiffness(law, -0.00601, 0.006);
  EXPECT_TRUE(near.radius_bounded);
  EXPECT_EQ(near.effective_radius, 1.0);
  EXPECT_DOUBLE_EQ(near.stiffness, k_max_radius);
  // Conformal: 1/R* = 0 and < 0 both take r_max, never a square root of a negative.
  for (double R : {-0.006, -0.005, -0.001}) {
    const ContactStiffness c = external_stiffness(law, R, 0.006);
    EXPECT_TRUE(c.radius_bounded) << R;
    EXPECT_EQ(c.effective_radius, 1.0);
    EXPECT_TRUE(std::isfinite(c.stiffness));
  }
  law.r_max = 0.002;
  EXPECT_EQ(external_stiffness(law, 0.02, 0.006).effective_radius, 0.002);
}

TEST(Stiffness, BoundsOnK) {
  StiffnessLaw law = steel();
  const double k = external_stiffness(law, 0.02, 0.006).stiffness;
  law.k_max = 0.5 * k;
  EXPECT_EQ(external_stiffness(law, 0.02, 0.006).stiffness, 0.5 * k);
  law.k_max.reset();
  law.k_min = 2.0 * k;
  EXPECT_EQ(external_stiffness(law, 0.02, 0.006).stiffness, 2.0 * k);
  law.model = StiffnessModel::constant;
  law.k_min.reset();
  EXPECT_EQ(external_stiffness(law, 0.02, 0.006).stiffness, 31622777.0);
}

// ---- friction --------------------------------------------------------------------------

TEST(Friction, RampedCoulomb) {
  const FrictionOptions f;  // mu 0.05, v_s 5e-5
  const double fn = 200.0;
  EXPECT_EQ(friction_force(f, fn, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(friction_force(f, fn, 5e-5), -0.05 * fn);
  EXPECT_DOUBLE_EQ(friction_force(f, fn, 1.0), -0.05 * fn);
  EXPECT_DOUBLE_EQ(friction_force(f, fn, -1.0), 0.05 * fn);
  double previous = 0.0;
  for (int i = 1; i <= 100; ++i) {
    const double v = 1e-6 * i;
    const double ft = friction_force(f, fn, v);
    EXPECT_LE(ft, previous);  // opposes the slip, grows with it
    EXPECT_GE(ft, -0.05 * fn);
    EXPECT_EQ(friction_force(f, fn, -v), -ft);  // odd
    previous = ft;
  }
}

// ---- search ----------------------------------------------------------------------------

TEST(DeepestPoint, PseudoAngleIsMonotone) {
  double previous = -1.0;
  for (int i = 0; i < 1000; ++i) {
    const double a = 2 * M_PI * i / 1000;
    const double p = pseudo_angle(std::cos(a), std::sin(a));
    EXPECT_GT(p, previous);
    EXPECT_GE(p, 0.0);
    EXPECT_LT(p, 4.0);
    previous = p;
  }
}

// Sleeve centres near the path of a touching sleeve, all around the wheel, some inside the
// profile by up to 20 um (micrometre penetrations are the gearbox's), some outside by up to
// 50 um (engine/model.cpp's kHintGap: evaluate() starts from the last point that near): the
// window search finds brute force's point from the table and from a stale hint.
void expect_window_equals_brute(const ProfileOptions& options) {
  const WheelProfile profile = build_profile(GearboxOptions{}, options, 1.0);
  const ProfileIndex table = build_profile_index(profile);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> angle(0.0, 2 * M_PI), radial(-20e-6, 50e-6);
  const WheelGeometry& g = profile.geometry;
  for (int trial = 0; trial < 3000; ++trial) {
    const double t = angle(rng);
    const CurvePoint c = curve_point(g, t);
    const double norm = std::hypot(c.dx, c.dy);
    const double off = g.offset + radial(rng);  // distance from the profile along its normal
    const double sx = c.x + off * c.dy / norm, sy = c.y - off * c.dx / norm;
    const NearestPoint brute = nearest_point_brute(profile, sx, sy);
    const NearestPoint fresh = nearest_point_window(profile, table, sx, sy, -1);
    ASSERT_EQ(fresh.index, brute.index) << "t = " << t;
    ASSERT_EQ(fresh.distance2, brute.distance2);
    const int n = profile.size();
    for (int shift : {-7, -2, 3, 11}) {
      const NearestPoint hinted =
          nearest_point_window(profile, table, sx, sy, (brute.index + shift + n) % n);
      ASSERT_EQ(hinted.index, brute.index) << "t = " << t << " shift " << shift;
    }
  }
}

TEST(DeepestPoint, WindowEqualsBruteArcLength) {
  expect_window_equals_brute(ProfileOptions{});
}

TEST(DeepestPoint, WindowEqualsBruteParametric) {
  ProfileOptions p;
  p.discretization = Discretization::parametric;
  p.curvature = CurvatureMethod::circle3;
  p.points = 1000;
  expect_window_equals_brute(p);
  p.points = 16000;
  expect_window_equals_brute(p);
}

}  // namespace
}  // namespace cyclo
