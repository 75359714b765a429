// The wheel profile (eq. 1), its discretizations (eqs. 8-15) and curvature radii (eqs. 3-7,
// 17-19), checked against geometry (MODEL.md §1-3) and independent numerical references.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <vector>

#include "engine/profile.h"

namespace cyclo {
namespace {

constexpr double pi = std::numbers::pi;
constexpr double R_p = 0.064;  // e z_k / m, where the sleeve centres sit
constexpr double q = 0.006;
// Largest |W'| [m/rad], at the pits (a scan gives 0.22320): a t error dt moves the arc by
// at most speed_max dt.
constexpr double speed_max = 0.2233;

struct Vec {
  double x, y;
};
Vec operator-(Vec a, Vec b) {
  return {a.x - b.x, a.y - b.y};
}
Vec operator+(Vec a, Vec b) {
  return {a.x + b.x, a.y + b.y};
}
double dot(Vec a, Vec b) {
  return a.x * b.x + a.y * b.y;
}
double cross(Vec a, Vec b) {
  return a.x * b.y - a.y * b.x;
}
double norm(Vec a) {
  return std::hypot(a.x, a.y);
}
struct Rotation {
  double c, s;
  explicit Rotation(double angle) : c(std::cos(angle)), s(std::sin(angle)) {}
  Vec operator()(Vec a) const { return {c * a.x - s * a.y, s * a.x + c * a.y}; }
};

const WheelGeometry& paper() {
  static const WheelGeometry w = wheel_geometry(GearboxOptions{});
  return w;
}
Vec point(const WheelGeometry& w, double t) {
  const CurvePoint c = curve_point(w, t);
  return {c.x, c.y};
}
double speed(const WheelGeometry& w, double t) {
  const CurvePoint c = curve_point(w, t);
  return std::hypot(c.dx, c.dy);
}
// The sleeve-centre path seen from the wheel: pitch e^{it} + e e^{i z_k t}.
Vec epitrochoid(const WheelGeometry& w, double t) {
  return {w.pitch * std::cos(t) + w.e * std::cos(w.z_k * t),
          w.pitch * std::sin(t) + w.e * std::sin(w.z_k * t)};
}

ProfileOptions options(Discretization d, CurvatureMethod c, int n = 4000) {
  ProfileOptions p;
  p.discretization = d;
  p.curvature = c;
  p.points = n;
  return p;
}
WheelProfile build(const ProfileOptions& p, double r_max = 1.0) {
  return build_profile(GearboxOptions{}, p, r_max);
}

std::vector<double> chords(const WheelProfile& w) {
  std::vector<double> c(w.size());
  for (int i = 0; i < w.size(); ++i) {
    const int next = (i + 1) % w.size();
    c[i] = std::hypot(w.x[next] - w.x[i], w.y[next] - w.y[i]);
  }
  return c;
}
// Chord spread as +-: (max - min) / (max + min).
double half_spread(const WheelProfile& w) {
  const auto c = chords(w);
  const auto [lo, hi] = std::minmax_element(c.begin(), c.end());
  return (*hi - *lo) / (*hi + *lo);
}

// Golden-section minimum of f on [a, b].
double golden_min(const std::function<double(double)>& f, double a, double b) {
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  for (int k = 0; k < 80; ++k) {
    if (fc < fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
    }
  }
  return std::min(fc, fd);
}
// Global minimum of a function of t over one turn: a fine scan, then golden section.
double min_over_turn(const std::function<double(double)>& f, int scan = 4000) {
  int best = 0;
  double f_best = f(0.0);
  for (int i = 1; i < scan; ++i) {
    const double v = f(2 * pi * i / scan);
    if (v < f_best) best = i, f_best = v;
  }
  const double dt = 2 * pi / scan;
  return golden_min(f, (best - 1) * dt, (best + 1) * dt);
}

// ---------------------------------------------------------------- geometry

TEST(WheelGeometry, AppliesBacklash) {
  GearboxOptions g;
  g.backlash.equidistant = 1e-5;
  g.backlash.offset = 2e-4;
  const WheelGeometry w = wheel_geometry(g);
  EXPECT_EQ(w.z_k, 16);
  EXPECT_EQ(w.z_s, 15);
  EXPECT_DOUBLE_EQ(w.pitch, R_p - 2e-4);
  EXPECT_DOUBLE_EQ(w.m, 0.0028 * 16 / (R_p - 2e-4));
  EXPECT_DOUBLE_EQ(w.offset, q + 1e-5);
  EXPECT_DOUBLE_EQ(paper().pitch, R_p);
  EXPECT_DOUBLE_EQ(paper().m, 0.7);
}

TEST(Profile, IsClosed) {
  const CurvePoint a = curve_point(paper(), 0.0), b = curve_point(paper(), 2 * pi);
  EXPECT_NEAR(a.x, b.x, 1e-15);
  EXPECT_NEAR(a.y, b.y, 1e-15);
  EXPECT_NEAR(a.dx, b.dx, 1e-14);
  EXPECT_NEAR(a.dy, b.dy, 1e-14);
}

TEST(Profile, HasFifteenFoldSymmetry) {
  const double lobe = 2 * pi / 15;
  for (double t : {0.0, 0.1, 0.77, 2.5, 4.0, 6.0}) {
    const Vec turned = Rotation(lobe)(point(paper(), t)), next = point(paper(), t + lobe);
    EXPECT_NEAR(turned.x, next.x, 1e-14) << t;
    EXPECT_NEAR(turned.y, next.y, 1e-14) << t;
    EXPECT_NEAR(curvature_radius_exact(paper(), t), curvature_radius_exact(paper(), t + lobe),
                1e-12)
        << t;
  }
}

TEST(Profile, RadiusRunsFrom0552To0608) {
  double lo = 1.0, hi = 0.0;
  for (int i = 0; i < 60000; ++i) {
    const double r = norm(point(paper(), 2 * pi * i / 60000));
    lo = std::min(lo, r), hi = std::max(hi, r);
  }
  // Lobe tip at t = 0: R_p + e - q; pit at t = pi/15: R_p - e - q (gamma = 0 at both).
  EXPECT_NEAR(hi, 0.0608, 1e-12);
  EXPECT_NEAR(lo, 0.0552, 1e-12);
  EXPECT_NEAR(norm(point(paper(), pi / 15)), 0.0552, 1e-15);
}

TEST(Profile, LengthIs041543) {
  // Reference: composite Simpson on 2^16 panels, independent of the engine's table.
  const int n = 1 << 16;
  const double h = 2 * pi / n;
  double sum = speed(paper(), 0.0) + speed(paper(), 2 * pi);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * speed(paper(), i * h);
  const double reference = sum * h / 3;
  const WheelProfile w = build(ProfileOptions{});
  std::printf("profile length %.10f m (Simpson reference %.10f m)\n", w.length, reference);
  EXPECT_NEAR(w.length, 0.41543, 1e-5);
  EXPECT_NEAR(w.length, reference, 1e-12);
  EXPECT_EQ(summarize(w).length, w.length);
}

TEST(Profile, IsInnerOffsetOfEpitrochoid) {
  for (int i = 0; i < 997; ++i) {
    const double t = 2 * pi * i / 997;
    const CurvePoint c = curve_point(paper(), t);
    const Vec to_centre = epitrochoid(paper(), t) - Vec{c.x, c.y};
    const Vec tangent{c.dx, c.dy};
    EXPECT_NEAR(norm(to_centre), q, 1e-15) << t;
    // Along the normal, and on its outer (right-hand) side of the counter-clockwise curve.
    EXPECT_NEAR(dot(to_centre, tangent) / (norm(to_centre) * norm(tangent)), 0.0, 1e-12) << t;
    EXPECT_LT(cross(tangent, to_centre), 0.0) << t;
  }
  // Counter-clockwise: positive signed area (shoelace).
  const WheelProfile w = build(options(Discretization::parametric, CurvatureMethod::analytic));
  double area = 0;
  for (int i = 0; i < w.size(); ++i) {
    const int j = (i + 1) % w.size();
    area += 0.5 * (w.x[i] * w.y[j] - w.x[j] * w.y[i]);
  }
  EXPECT_GT(area, 0.9 * pi * 0.0552 * 0.0552);
}

TEST(Profile, ArcLengthFromZeroIsExact) {
  // Reference: Simpson with 32 panels between consecutive points, summed from t = 0.
  for (auto d : {Discretization::parametric, Discretization::arc_length}) {
    const WheelProfile w = build(options(d, CurvatureMethod::fd));
    double s = 0.0, worst = 0.0;
    for (int i = 0; i < w.size(); ++i) {
      worst = std::max(worst, std::abs(w.s[i] - s));
      const double a = w.t[i], b = i + 1 < w.size() ? w.t[i + 1] : 2 * pi, h = (b - a) / 32;
      double sum = speed(paper(), a) + speed(paper(), b);
      for (int k = 1; k < 32; ++k) sum += (k % 2 ? 4.0 : 2.0) * speed(paper(), a + k * h);
      s += sum * h / 3;
    }
    EXPECT_EQ(w.s[0], 0.0);
    EXPECT_LT(worst, 4e-10) << enum_name(d);  // the accuracy documented in profile.cpp
    EXPECT_NEAR(s, w.length, 1e-12);
  }
}

// ---------------------------------------------------------------- conjugate assembly

// Gap of each sleeve to the continuous profile of a wheel whose centre is at
// e (cos phi, sin phi) and whose frame is turned by theta.
std::vector<double> sleeve_gaps(const WheelGeometry& w, double phi, double theta) {
  const Vec centre{0.0028 * std::cos(phi), 0.0028 * std::sin(phi)};
  const Rotation rotate(theta);
  std::vector<double> gaps;
  for (int k = 0; k < 16; ++k) {
    const Vec sleeve{R_p * std::cos(2 * pi * k / 16), R_p * std::sin(2 * pi * k / 16)};
    auto distance = [&](double t) { return norm(centre + rotate(point(w, t)) - sleeve); };
    gaps.push_back(min_over_turn(distance) - q);
  }
  return gaps;
}
double largest_gap(const std::vector<double>& gaps) {
  double m = 0;
  for (double g : gaps) m = std::max(m, std::abs(g));
  return m;
}

TEST(Conjugacy, WheelTouchesAllSixteenSleeves) {
  for (double phi : {0.3, 1.1, 2.7, -0.9}) {
    const auto gaps = sleeve_gaps(paper(), phi, -(phi + pi) / 15);
    for (int k = 0; k < 16; ++k) EXPECT_LT(std::abs(gaps[k]), 1e-9) << phi << " sleeve " << k;
  }
}

TEST(Conjugacy, DiscretePointsStayWithinHalfAMicrometre) {
  // The points of the paper's N = 4000 profile miss each sleeve by at most the chord's sagitta.
  const WheelProfile w = build(options(Discretization::arc_length, CurvatureMethod::analytic));
  double worst = 0;
  for (double phi : {0.3, 2.7}) {
    const Vec centre{0.0028 * std::cos(phi), 0.0028 * std::sin(phi)};
    const Rotation rotate(-(phi + pi) / 15);
    for (int k = 0; k < 16; ++k) {
      const Vec sleeve{R_p * std::cos(2 * pi * k / 16), R_p * std::sin(2 * pi * k / 16)};
      double nearest = 1.0;
      for (int i = 0; i < w.size(); ++i) {
        nearest = std::min(nearest, norm(centre + rotate({w.x[i], w.y[i]}) - sleeve));
      }
      EXPECT_GT(nearest - q, -1e-12);  // never inside: the points lie on the profile
      worst = std::max(worst, nearest - q);
    }
  }
  std::printf("conjugate assembly, N = 4000 arc_length points: largest gap %.3e m\n", worst);
  EXPECT_LT(worst, 0.5e-6);
}

TEST(Conjugacy, WrongRotationSignFails) {
  // At phi = 0 the wrong sign is off by exactly one lobe, so it passes there...
  EXPECT_LT(largest_gap(sleeve_gaps(paper(), 0.0, +pi / 15)), 1e-9);
  // ...but nowhere else.
  for (double phi : {0.3, 1.1}) {
    EXPECT_GT(largest_gap(sleeve_gaps(paper(), phi, (phi + pi) / 15)), 1e-5) << phi;
  }
}

TEST(Conjugacy, BacklashOpensClearance) {
  GearboxOptions g;
  g.backlash.equidistant = 2e-5;  // offset q + dq of the same epitrochoid: gap dq everywhere
  for (double gap : sleeve_gaps(wheel_geometry(g), 1.1, -(1.1 + pi) / 15)) {
    EXPECT_NEAR(gap, 2e-5, 1e-9);
  }
  g.backlash = {0.0, 5e-5};  // smaller pitch radius
  for (double gap : sleeve_gaps(wheel_geometry(g), 1.1, -(1.1 + pi) / 15)) {
    EXPECT_GT(gap, 1e-6);
    EXPECT_LT(gap, 5e-5);
  }
}

// ---------------------------------------------------------------- discretizations

TEST(Discretization, ParametricIsEqualInT) {
  const WheelProfile w = build(options(Discretization::parametric, CurvatureMethod::fd, 1000));
  ASSERT_EQ(w.size(), 1000);
  for (int i = 0; i < w.size(); ++i) EXPECT_DOUBLE_EQ(w.t[i], 2 * pi * i / 1000);
  const Vec p = point(paper(), w.t[123]);
  EXPECT_EQ(w.x[123], p.x);
  EXPECT_EQ(w.y[123], p.y);
}

TEST(Discretization, ArcLengthExactDerivativesIsUniform) {
  ProfileOptions p = options(Discretization::arc_length, CurvatureMethod::analytic);
  p.bisection_tol = 1e-7;
  const WheelProfile w = build(p);
  const auto c = chords(w);
  const auto [lo, hi] = std::minmax_element(c.begin(), c.end());
  std::printf("arc_length, exact derivatives, tol 1e-7: chords max/min - 1 = %.3e\n",
              *hi / *lo - 1);
  EXPECT_LT(*hi / *lo - 1, 1e-3);
  // Aimed at the absolute arc i L/N: off by at most tol times the largest speed.
  for (int i = 0; i < w.size(); ++i) {
    EXPECT_NEAR(w.s[i], i * w.length / w.size(), 1e-7 * speed_max + 4e-10) << i;
  }
}

TEST(Discretization, ArcLengthPaperSettingsSpread) {
  const WheelProfile fd = build(ProfileOptions{});  // fd, h = 1e-2, tol = 1e-5
  ProfileOptions p = options(Discretization::arc_length, CurvatureMethod::analytic);
  const WheelProfile exact = build(p);
  std::printf(
      "arc_length chord spread: paper (fd h=1e-2, tol 1e-5) +-%.2f%%, "
      "exact derivatives tol 1e-5 +-%.2f%%\n",
      100 * half_spread(fd), 100 * half_spread(exact));
  EXPECT_GT(half_spread(fd), 0.05);  // the paper's method is not exactly uniform...
  EXPECT_LT(half_spread(fd), 0.09);  // ...MODEL.md: about +-7%
  // tol alone: each t_i within tol, i.e. within tol * max speed of its arc (MODEL.md: +-4%).
  EXPECT_LT(half_spread(exact), 2 * 1e-5 * speed_max / (exact.length / 4000));
  EXPECT_GT(half_spread(exact), 1e-3);
}

// tol decides where the halving stops at every value (eq. 15), not only below some bracket
// width: each t_i is within tol of its exact value, so its arc is within tol times the
// largest speed, and a coarser tol leaves larger errors.
TEST(Discretization, BisectionToleranceSetsThePrecisionAtEveryValue) {
  double previous = 0;
  for (double tol : {1e-7, 1e-6, 1e-5, 1e-4}) {
    ProfileOptions p = options(Discretization::arc_length, CurvatureMethod::analytic);
    p.bisection_tol = tol;
    const WheelProfile w = build(p);
    double worst = 0;
    for (int i = 0; i < w.size(); ++i)
      worst = std::max(worst, std::abs(w.s[i] - i * w.length / w.size()));
    std::printf("tol %.0e: largest arc error %.3e m\n", tol, worst);
    EXPECT_LE(worst, tol * speed_max + 4e-10) << tol;
    EXPECT_GT(worst, 3 * previous) << tol;  // a tenfold tol: several times the error
    previous = worst;
  }
}

// The finest tol accepted, 1e-15, ends (halving stops at adjacent doubles) with distinct,
// increasing t; the coarsest, just below a quarter of the spacing, too.
TEST(Discretization, ExtremeBisectionTolerancesFinishWithDistinctPoints) {
  for (double tol : {1e-15, 0.99 * pi / (2 * 4000)}) {
    for (Discretization d : {Discretization::arc_length, Discretization::adaptive}) {
      ProfileOptions p = options(d, CurvatureMethod::analytic);
      p.bisection_tol = tol;
      const WheelProfile w = build(p);
      ASSERT_EQ(w.size(), 4000);
      for (int i = 1; i < w.size(); ++i) ASSERT_GT(w.t[i], w.t[i - 1]) << tol << " " << i;
      double worst = 0;
      for (int i = 0; i < w.size() && d == Discretization::arc_length; ++i)
        worst = std::max(worst, std::abs(w.s[i] - i * w.length / w.size()));
      EXPECT_LE(worst, tol * speed_max + 4e-10) << tol;
    }
  }
}

// Point i of N and point 8i of 8N aim at the same arc (i L/N and 8i L/8N are the same
// double): they are the same t, whatever the points before them. The bisections of N =
// 64 000 reuse the integrand at most cells' centres (computed once, by whichever point
// first needs it), those of 8000 at few. (A wrong reuse moves a point only where the arc
// lies within rounding of a half cell's end, too rare for this test: the reuse was checked
// bit for bit against the profiles before it, 18 of them, N = 1000 to 64 000.) And the fd
// radius, whose x(t) is the profile point's, is eq. 3 of eqs. 4-7 at t.
TEST(Discretization, EqualTargetsGiveEqualPointsAtAnyN) {
  for (double tol : {1e-5, 1e-7}) {
    ProfileOptions p = options(Discretization::arc_length, CurvatureMethod::fd, 8000);
    p.bisection_tol = tol;
    const WheelProfile coarse = build(p);
    p.points = 64'000;
    const WheelProfile fine = build(p);
    for (int i = 0; i < coarse.size(); ++i)
      ASSERT_EQ(fine.t[8 * i], coarse.t[i]) << tol << " " << i;
    for (int i = 0; i < fine.size(); i += 7) {
      const double R = curvature_radius_fd(fine.geometry, fine.t[i], p.fd_step, Precision::double_);
      ASSERT_EQ(fine.R[i], bound_radius(R, 1.0)) << i;
    }
  }
}

// Total absolute curvature over the length: the mean |kappa| of the adaptive density.
double mean_abs_curvature(const WheelGeometry& w) {
  const int n = 1 << 16;
  double turning = 0, length = 0;
  for (int i = 0; i < n; ++i) {
    const CurvePoint c = curve_point(w, 2 * pi * i / n);
    const double v2 = c.dx * c.dx + c.dy * c.dy;
    turning += std::abs(c.dx * c.ddy - c.dy * c.ddx) / v2;
    length += std::sqrt(v2);
  }
  return turning / length;
}

TEST(Discretization, AdaptiveDensityFollowsCurvature) {
  ProfileOptions p = options(Discretization::adaptive, CurvatureMethod::analytic);
  p.bisection_tol = 1e-7;
  const WheelProfile w = build(p);
  const double kappa_mean = mean_abs_curvature(paper());
  auto density = [&](double t) {  // (1 + |kappa|/mean|kappa|) ds/dt
    return speed(paper(), t) * (1 + 1 / std::abs(curvature_radius_exact(paper(), t)) / kappa_mean);
  };
  const double step = 2 * w.length / w.size();  // the density integrates to 2 L
  const auto c = chords(w);
  double sharp = 0, flat = 0;
  int n_sharp = 0, n_flat = 0;
  for (int i = 0; i < w.size(); ++i) {
    // Equal increments of the density's integral (Simpson, 16 panels), to the tolerance.
    const double a = w.t[i], b = i + 1 < w.size() ? w.t[i + 1] : 2 * pi, h = (b - a) / 16;
    double sum = density(a) + density(b);
    for (int k = 1; k < 16; ++k) sum += (k % 2 ? 4.0 : 2.0) * density(a + k * h);
    EXPECT_NEAR(sum * h / 3, step, 2 * 1e-7 * 2.3 * speed_max + 1e-9) << i;  // density <= 2.3
    const double kappa = 1 / std::abs(curvature_radius_exact(paper(), 0.5 * (a + b)));
    if (kappa > 1.2 * kappa_mean) sharp += c[i], ++n_sharp;
    if (kappa < 0.5 * kappa_mean) flat += c[i], ++n_flat;
  }
  // Closer points where the curvature is high...
  ASSERT_GT(n_sharp, 100);
  ASSERT_GT(n_flat, 100);
  EXPECT_LT(sharp / n_sharp, 0.75 * flat / n_flat);
  // ...and never a gap at the inflection points wider than density 1 would give.
  EXPECT_LT(*std::max_element(c.begin(), c.end()), step * (1 + 1e-3));
}

// ---------------------------------------------------------------- curvature

// Relative error of a curvature radius against the exact one.
double rel_error(double R, double R_exact) {
  return std::abs(R - R_exact) / std::abs(R_exact);
}
// Relative errors of R(t) at N parametric points away from the inflections.
std::vector<double> rel_errors(const std::function<double(double)>& R, int n = 4000) {
  std::vector<double> errors;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * pi * i / n, exact = curvature_radius_exact(paper(), t);
    if (std::abs(exact) < 0.5) errors.push_back(rel_error(R(t), exact));
  }
  return errors;
}
double max_rel_error(const std::function<double(double)>& R, int n = 4000) {
  const auto e = rel_errors(R, n);
  return *std::max_element(e.begin(), e.end());
}
double median_rel_error(const std::function<double(double)>& R) {
  auto e = rel_errors(R);
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2];
}

TEST(Curvature, AnalyticMatchesEighthOrderDifferences) {
  // Central differences of order 8 on the positions of eq. 1.
  const double d1[] = {1.0 / 280, -4.0 / 105, 1.0 / 5,   -4.0 / 5,  0,
                       4.0 / 5,   -1.0 / 5,   4.0 / 105, -1.0 / 280};
  const double d2[] = {-1.0 / 560, 8.0 / 315, -1.0 / 5,  8.0 / 5,   -205.0 / 72,
                       8.0 / 5,    -1.0 / 5,  8.0 / 315, -1.0 / 560};
  const double h = 1e-3;
  auto reference = [&](double t) {
    double dx = 0, dy = 0, ddx = 0, ddy = 0;
    for (int k = -4; k <= 4; ++k) {
      const Vec p = point(paper(), t + k * h);
      dx += d1[k + 4] * p.x / h, dy += d1[k + 4] * p.y / h;
      ddx += d2[k + 4] * p.x / (h * h), ddy += d2[k + 4] * p.y / (h * h);
    }
    return curvature_radius(dx, dy, ddx, ddy);
  };
  EXPECT_LT(max_rel_error(reference, 2000), 1e-8);
}

TEST(Curvature, AnalyticIsEpitrochoidRadiusMinusOffset) {
  // Closed form of the epitrochoid's radius in u = cos(15 t); the inner offset by q
  // shortens every signed radius by q.
  const double A = R_p, E = 0.0028 * 16;
  for (int i = 0; i < 1000; ++i) {
    const double t = 2 * pi * i / 1000, u = std::cos(15 * t);
    const double v2 = A * A + E * E + 2 * A * E * u;
    const double R_P = v2 * std::sqrt(v2) / (A * A + E * E * 16 + A * E * 17 * u);
    if (std::abs(R_P) < 0.5) {
      EXPECT_NEAR(curvature_radius_exact(paper(), t), R_P - q, 1e-12 * std::abs(R_P)) << t;
    }
  }
}

TEST(Curvature, FdConvergesInDouble) {
  auto fd = [](double h) {
    return max_rel_error(
        [h](double t) { return curvature_radius_fd(paper(), t, h, Precision::double_); });
  };
  const double e2 = fd(1e-2), e3 = fd(1e-3), e4 = fd(1e-4);
  std::printf("fd (double) max relative error: h=1e-2 %.2e, 1e-3 %.2e, 1e-4 %.2e\n", e2, e3, e4);
  EXPECT_GT(e2, e3);
  EXPECT_GT(e3, e4);
  EXPECT_LT(e4, 1e-4);
}

TEST(Curvature, FdSinglePrecisionFailsAtSmallStep) {
  auto fd = [](double h, Precision p) {
    return [h, p](double t) { return curvature_radius_fd(paper(), t, h, p); };
  };
  const double single = median_rel_error(fd(1e-4, Precision::single));
  const double dbl = median_rel_error(fd(1e-4, Precision::double_));
  std::printf("fd at h=1e-4 median relative error: single %.2e, double %.2e\n", single, dbl);
  EXPECT_GT(single, 1e4 * dbl);
  EXPECT_GT(single, 0.1);
  EXPECT_GT(max_rel_error(fd(1e-4, Precision::single)), 1.0);
  // At the paper's h = 1e-2 single precision costs little.
  EXPECT_LT(max_rel_error(fd(1e-2, Precision::single)),
            1.1 * max_rel_error(fd(1e-2, Precision::double_)));
}

// Eqs. 1 and 4-7 all in float (MODEL.md §3, §10), written again here with libm's sin, cos
// and atan rounded to float: t +- h, eq. 1's sums and the differences in float.
double fd_single_reference(const WheelGeometry& w, double t, double h) {
  auto eq1 = [&](float u) {
    auto fs = [](float x) { return static_cast<float>(std::sin(static_cast<double>(x))); };
    auto fc = [](float x) { return static_cast<float>(std::cos(static_cast<double>(x))); };
    const float zs = static_cast<float>(w.z_s) * u, zk = static_cast<float>(w.z_k) * u;
    const float gamma = static_cast<float>(
        std::atan(static_cast<double>(fs(zs) / (1.0f / static_cast<float>(w.m) + fc(zs)))));
    const float pitch = static_cast<float>(w.pitch), e = static_cast<float>(w.e);
    const float off = static_cast<float>(w.offset);
    return std::pair{pitch * fc(u) + e * fc(zk) - off * fc(u + gamma),
                     pitch * fs(u) + e * fs(zk) - off * fs(u + gamma)};
  };
  const float tf = static_cast<float>(t), hf = static_cast<float>(h);
  const auto [xm, ym] = eq1(tf - hf);
  const auto [xc, yc] = eq1(tf);
  const auto [xp, yp] = eq1(tf + hf);
  return curvature_radius((xp - xm) / (2.0f * hf), (yp - ym) / (2.0f * hf),
                          (xp - 2.0f * xc + xm) / (hf * hf), (yp - 2.0f * yc + ym) / (hf * hf));
}

TEST(Curvature, FdSingleComputesEverythingInFloat) {
  const WheelProfile w = build(options(Discretization::parametric, CurvatureMethod::analytic));
  for (double h : {1e-4, 1e-2}) {
    int same = 0, wrong = 0;
    for (int i = 0; i < w.size(); ++i) {
      const double R = curvature_radius_fd(w.geometry, w.t[i], h, Precision::single);
      same += R == fd_single_reference(w.geometry, w.t[i], h);
      wrong += (R < 0) != (w.R_exact[i] < 0);
    }
    std::printf("fd single, h = %g: %d of 4000 equal to the float reference, %d wrong signs\n",
                h, same, wrong);
    // libm's and cyclo's sin differ by an ulp of a double at most: rounded to float they part
    // only where the double lies that close to a rounding boundary, about once in 2^29.
    EXPECT_GE(same, 3990) << h;
    // At h = 1e-4 a quarter of the points lose their sign: about 1000 of 4000 (MODEL.md §3),
    // twice as many as rounding only the sampled coordinates gave (515 here).
    if (h == 1e-4) {
      EXPECT_GE(wrong, 900);
      EXPECT_LE(wrong, 1130);
    }
  }
}

// The three-point circle in float (eqs. 17-19 on eq. 1's points rounded to float) loses its
// sign at dense N, the paper's "non-convergent for dense discretization": counts measured
// with patched copies of the engine before the option existed (712 and 22 513).
TEST(Curvature, Circle3InFloatLosesTheSignAtDenseN) {
  for (const auto& [n, measured] : {std::pair{4000, 0}, {16000, 712}, {64000, 22513}}) {
    ProfileOptions p = options(Discretization::parametric, CurvatureMethod::circle3, n);
    EXPECT_EQ(summarize(build(p)).wrong_sign, 0) << n;  // double
    p.circle3_precision = Precision::single;
    const int wrong = summarize(build(p)).wrong_sign;
    std::printf("circle3 in float, N = %d: %d wrong signs\n", n, wrong);
    EXPECT_NEAR(wrong, measured, 0.1 * measured) << n;
  }
}

TEST(Curvature, Circle3ConvergesWithN) {
  std::vector<double> errors;
  for (int n : {1000, 4000, 16000}) {
    const WheelProfile w =
        build(options(Discretization::parametric, CurvatureMethod::circle3, n), 1e300);
    double worst = 0;
    for (int i = 0; i < n; ++i) {
      if (std::abs(w.R_exact[i]) < 0.5) worst = std::max(worst, rel_error(w.R[i], w.R_exact[i]));
    }
    errors.push_back(worst);
  }
  std::printf("circle3 (parametric) max relative error: N=1000 %.2e, 4000 %.2e, 16000 %.2e\n",
              errors[0], errors[1], errors[2]);
  EXPECT_GT(errors[0], 4 * errors[1]);
  EXPECT_GT(errors[1], 4 * errors[2]);
}

TEST(Curvature, ConcaveIsNegativeInEveryMethod) {
  for (auto [d, c] : {std::pair{Discretization::parametric, CurvatureMethod::circle3},
                      std::pair{Discretization::arc_length, CurvatureMethod::fd},
                      std::pair{Discretization::arc_length, CurvatureMethod::analytic}}) {
    const WheelProfile w = build(options(d, c));
    int concave = 0;
    for (int i = 0; i < w.size(); ++i) {
      if (std::abs(w.R_exact[i]) > 0.1) continue;  // near an inflection point
      EXPECT_EQ(w.R[i] < 0, w.R_exact[i] < 0) << enum_name(c) << " at t = " << w.t[i];
      concave += w.R[i] < 0;
    }
    EXPECT_GT(concave, 500) << enum_name(c);
  }
  // The pit (t = pi/15) is concave, the lobe tip (t = 0) convex.
  EXPECT_LT(curvature_radius_exact(paper(), pi / 15), 0.0);
  EXPECT_GT(curvature_radius_exact(paper(), 0.0), 0.0);
}

TEST(Curvature, ConcaveShareOfParameterAndLength) {
  const int n = 1 << 16;
  double concave_t = 0, concave_s = 0, length = 0;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * pi * (i + 0.5) / n, v = speed(paper(), t);
    const bool concave = curvature_radius_exact(paper(), t) < 0;
    concave_t += concave, concave_s += concave * v, length += v;
  }
  std::printf("concave: %.2f%% of the parameter range, %.2f%% of the length\n", 100 * concave_t / n,
              100 * concave_s / length);
  EXPECT_NEAR(concave_t / n, 0.233, 0.001);
  EXPECT_NEAR(concave_s / length, 0.415, 0.001);
  // Point shares of the discretizations, within the 30 inflections' rounding to points.
  const auto param =
      summarize(build(options(Discretization::parametric, CurvatureMethod::analytic)));
  EXPECT_NEAR(param.concave_share, concave_t / n, 30.0 / 4000);
  ProfileOptions p = options(Discretization::arc_length, CurvatureMethod::analytic);
  p.bisection_tol = 1e-7;
  EXPECT_NEAR(summarize(build(p)).concave_share, concave_s / length, 30.0 / 4000);
}

TEST(Curvature, ConcaveMinimumRadiusIs000656) {
  // The pit is the tightest concave point: the epitrochoid's (R_p - E)^3 / (c - d) - q.
  const double R_pit = curvature_radius_exact(paper(), pi / 15);
  EXPECT_NEAR(R_pit, -0.00656, 1e-5);
  const double A = R_p, E = 0.0028 * 16;
  EXPECT_NEAR(R_pit, std::pow(A - E, 3) / (A * A + E * E * 16 - A * E * 17) - q, 1e-15);
  const WheelProfile w =
      build(options(Discretization::parametric, CurvatureMethod::analytic, 30000));
  double tightest = -1e300;
  for (double R : w.R_exact) {
    if (R < 0) tightest = std::max(tightest, R);
  }
  EXPECT_NEAR(tightest, R_pit, 1e-12);
}

int wrong_signs(const WheelProfile& w, double h) {
  int wrong = 0;
  for (int i = 0; i < w.size(); ++i) {
    const double R = curvature_radius_fd(w.geometry, w.t[i], h, Precision::double_);
    wrong += (R < 0) != (w.R_exact[i] < 0);
  }
  return wrong;
}

TEST(Curvature, LargeStepAliasesTheSign) {
  ProfileOptions p = options(Discretization::parametric, CurvatureMethod::fd);
  p.fd_step = 0.1;
  const WheelProfile param = build(p);
  p.discretization = Discretization::arc_length;
  const WheelProfile arc_fd = build(p);  // placed by the fd arc length, as in the paper
  const WheelProfile arc_exact =
      build(options(Discretization::arc_length, CurvatureMethod::analytic));
  std::printf(
      "h = 0.1 wrong signs of 4000: parametric %d, arc_length placed with fd %d, "
      "placed with exact derivatives %d\n",
      wrong_signs(param, 0.1), wrong_signs(arc_fd, 0.1), wrong_signs(arc_exact, 0.1));
  EXPECT_GE(wrong_signs(param, 0.1), 600);
  EXPECT_LE(wrong_signs(param, 0.1), 800);
  EXPECT_GE(wrong_signs(arc_exact, 0.1), 300);
  EXPECT_LE(wrong_signs(arc_exact, 0.1), 480);
  // At h = 1 the cos(16 t) term aliases away: nothing is concave.
  for (auto d : {Discretization::parametric, Discretization::arc_length}) {
    p.discretization = d;
    p.fd_step = 1.0;
    EXPECT_EQ(summarize(build(p)).concave_share, 0.0) << enum_name(d);
  }
}

TEST(Curvature, BoundRadiusKeepsSign) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(bound_radius(2.0, 1.0), 1.0);
  EXPECT_EQ(bound_radius(-2.0, 1.0), -1.0);
  EXPECT_EQ(bound_radius(0.3, 1.0), 0.3);
  EXPECT_EQ(bound_radius(-0.3, 1.0), -0.3);
  EXPECT_EQ(bound_radius(1.0, 1.0), 1.0);
  EXPECT_EQ(bound_radius(inf, 0.5), 0.5);
  EXPECT_EQ(bound_radius(-inf, 0.5), -0.5);
}

TEST(Curvature, ProfileRadiiAreBoundedWithSign) {
  const double r_max = 0.02;
  const WheelProfile w =
      build(options(Discretization::parametric, CurvatureMethod::analytic), r_max);
  int bounded = 0;
  for (int i = 0; i < w.size(); ++i) {
    const bool beyond = std::abs(w.R_exact[i]) > r_max;
    EXPECT_EQ(w.bounded[i] != 0, beyond);
    EXPECT_EQ(w.R[i], beyond ? std::copysign(r_max, w.R_exact[i]) : w.R_exact[i]);
    bounded += beyond;
  }
  EXPECT_GT(bounded, 200);
  EXPECT_EQ(summarize(w).bounded_points, bounded);
}

TEST(Curvature, Circle3OfAKnownCircle) {
  // Three points of a circle of radius 2 about (1, -1), counter-clockwise: convex.
  auto at = [](double a) { return Vec{1 + 2 * std::cos(a), -1 + 2 * std::sin(a)}; };
  const Vec a = at(0.1), b = at(0.3), c = at(0.6);
  // In float the points move by 1e-7, the radius by that over the squared angle spanned.
  for (const auto& [precision, tol] : {std::pair{Precision::double_, 1e-12}, {Precision::single, 1e-5}}) {
    EXPECT_NEAR(curvature_radius_circle3(a.x, a.y, b.x, b.y, c.x, c.y, precision), 2.0, tol);
    EXPECT_NEAR(curvature_radius_circle3(c.x, c.y, b.x, b.y, a.x, a.y, precision), -2.0, tol);
    EXPECT_TRUE(std::isinf(curvature_radius_circle3(0, 0, 1, 1, 2, 2, precision)));
  }
}

// ---------------------------------------------------------------- undercut, summary

TEST(Undercut, LimitIsSmallestConvexRadiusOfEpitrochoid) {
  for (double dRp : {0.0, 1e-3}) {
    GearboxOptions g;
    g.backlash.offset = dRp;
    const WheelGeometry w = wheel_geometry(g);
    // The profile's convex radius plus the offset is the epitrochoid's.
    auto convex = [&](double t) {
      const double R = curvature_radius_exact(w, t);
      return R > 0 ? R + w.offset : 1e300;
    };
    const double limit = undercut_limit(g);
    EXPECT_NEAR(limit, min_over_turn(convex, 30000), 1e-12) << dRp;
  }
  EXPECT_NEAR(undercut_limit(GearboxOptions{}), 0.01312, 1e-5);
}

TEST(Summary, CountsClosingChordAndShares) {
  WheelProfile w;
  w.t = {0, 1, 2};
  w.x = {0, 1, 2};
  w.y = {0, 0, 0};  // chords 1, 1 and the closing one, 2
  w.R = {-1.0, 0.5, 0.2};
  w.R_exact = {-1.1, -0.4, 0.3};  // the second point has the wrong sign
  w.bounded = {0, 1, 0};
  w.length = 4;
  const ProfileSummary s = summarize(w);
  EXPECT_EQ(s.points, 3);
  EXPECT_EQ(s.length, 4);
  EXPECT_EQ(s.spacing_min, 1);
  EXPECT_EQ(s.spacing_max, 2);
  EXPECT_DOUBLE_EQ(s.concave_share, 1.0 / 3);
  EXPECT_EQ(s.bounded_points, 1);
  EXPECT_EQ(s.wrong_sign, 1);

  const WheelProfile p = build(ProfileOptions{});
  const auto c = chords(p);
  const ProfileSummary paper_summary = summarize(p);
  EXPECT_EQ(paper_summary.points, 4000);
  EXPECT_EQ(paper_summary.spacing_min, *std::min_element(c.begin(), c.end()));
  EXPECT_EQ(paper_summary.spacing_max, *std::max_element(c.begin(), c.end()));
  EXPECT_EQ(paper_summary.wrong_sign, 10);  // next to the inflection points, at h = 1e-2
}

}  // namespace
}  // namespace cyclo
