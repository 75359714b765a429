// contact.search: exact (MODEL.md §4) as geometry, free of the dynamics: the deepest point
// of the continuous profile against a brute-force search of eq. 1's curve refined by
// bisection, from any warm start; and the discretized deepest point's convergence to it at
// the bound of a sampled arc.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "engine/contact.h"
#include "engine/exact_contact.h"
#include "engine/profile.h"

namespace cyclo {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr double kNone = std::numeric_limits<double>::quiet_NaN();  // no warm start

// The angle from b to a, in (-pi, pi].
double turn(double a, double b) {
  return std::remainder(a - b, kTwoPi);
}

// The deepest point by other means: the nearest of 10^6 parametric points of eq. 1
// (profile.cpp's curve_point, with its atan), then bisection of g(t) = (r - c).r' between
// that point's neighbours down to adjacent doubles.
struct Reference {
  double t;            // [rad]
  double penetration;  // q - |r(t) - c| [m]
  double nx, ny;       // from c to r(t)
  double curvature;    // 1/R of eq. 3 [1/m]
};

class DenseCurve {
 public:
  static constexpr int kPoints = 1'000'000;
  explicit DenseCurve(const GearboxOptions& g) : g_(g), w_(wheel_geometry(g)) {
    x_.resize(kPoints), y_.resize(kPoints);
    for (int i = 0; i < kPoints; ++i) {
      const CurvePoint c = curve_point(w_, kTwoPi * i / kPoints);
      x_[i] = c.x, y_[i] = c.y;
    }
  }
  const WheelGeometry& geometry() const { return w_; }

  Reference deepest(double sx, double sy) const {
    int best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (int i = 0; i < kPoints; ++i) {
      const double dx = x_[i] - sx, dy = y_[i] - sy, d2 = dx * dx + dy * dy;
      if (d2 < best_d2) best_d2 = d2, best = i;
    }
    auto g = [&](double t) {
      const CurvePoint c = curve_point(w_, t);
      return (c.x - sx) * c.dx + (c.y - sy) * c.dy;
    };
    double a = kTwoPi * (best - 1) / kPoints, b = kTwoPi * (best + 1) / kPoints;
    EXPECT_LT(g(a), 0.0);
    EXPECT_GT(g(b), 0.0);
    while (true) {
      const double mid = 0.5 * (a + b);
      if (mid == a || mid == b) break;
      (g(mid) < 0.0 ? a : b) = mid;
    }
    const double t = 0.5 * (a + b);
    const CurvePoint c = curve_point(w_, t);
    const double d = std::hypot(c.x - sx, c.y - sy);
    return {std::fmod(t + kTwoPi, kTwoPi), g_.sleeve_radius - d, (c.x - sx) / d, (c.y - sy) / d,
            1.0 / curvature_radius(c.dx, c.dy, c.ddx, c.ddy)};
  }

 private:
  GearboxOptions g_;
  WheelGeometry w_;
  std::vector<double> x_, y_;
};

// The sleeve centre whose deepest point is eq. 1's point at t0, with penetration delta:
// on the outward normal there, at q - delta from the curve.
void sleeve_at(const GearboxOptions& g, double t0, double delta, double* sx, double* sy) {
  const CurvePoint c = curve_point(wheel_geometry(g), t0);
  const double speed = std::hypot(c.dx, c.dy), d = g.sleeve_radius - delta;
  *sx = c.x + d * c.dy / speed, *sy = c.y - d * c.dx / speed;
}

// The inflection points of eq. 1 (sign changes of r' x r''), by a scan and bisection.
std::vector<double> inflections(const WheelGeometry& w) {
  auto cross = [&](double t) {
    const CurvePoint c = curve_point(w, t);
    return c.dx * c.ddy - c.dy * c.ddx;
  };
  std::vector<double> out;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double a = kTwoPi * i / n, b = kTwoPi * (i + 1) / n;
    if ((cross(a) > 0.0) == (cross(b) > 0.0)) continue;
    const bool rising = cross(a) < 0.0;
    for (int k = 0; k < 60; ++k) {
      const double mid = 0.5 * (a + b);
      ((cross(mid) < 0.0) == rising ? a : b) = mid;
    }
    out.push_back(0.5 * (a + b));
  }
  return out;
}

// Sleeve centres to test: the 16 sleeves of wheels at random cam angles, turned from their
// conjugate angle by up to +-2e-4 rad (up to about 13 um of penetration or gap, the
// paper case's are 3.5 um); sleeves placed on the normals at every inflection point and
// 1e-6 and 1e-3 rad to either side of it (0.1 um and 0.1 mm along the curve), 10 um out,
// 4 um in and at contact onset (penetrations of +-1e-10 m and 0).
struct Query {
  double sx, sy;
};
std::vector<Query> queries(const GearboxOptions& g, int wheel_positions) {
  std::vector<Query> out;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> cam(0.0, kTwoPi), lag(-2e-4, 2e-4);
  const double e = g.eccentricity, rp = e * g.sleeves / g.short_width;
  const int lobes = g.sleeves - 1;
  for (int i = 0; i < wheel_positions; ++i) {
    const double phi = cam(rng), theta = -(phi + M_PI) / lobes + lag(rng);
    const double cx = e * std::cos(phi), cy = e * std::sin(phi);
    for (int k = 0; k < g.sleeves; ++k) {
      const double a = kTwoPi * k / g.sleeves;
      const double dx = rp * std::cos(a) - cx, dy = rp * std::sin(a) - cy;
      out.push_back({std::cos(theta) * dx + std::sin(theta) * dy,
                     -std::sin(theta) * dx + std::cos(theta) * dy});
    }
  }
  const std::vector<double> turns = inflections(wheel_geometry(g));
  EXPECT_EQ(turns.size(), 2u * lobes);  // two per lobe
  for (double t : turns)
    for (double dt : {-1e-3, -1e-6, 0.0, 1e-6, 1e-3})
      for (double delta : {-1e-5, 1e-10, 0.0, -1e-10, 4e-6}) {
        Query q;
        sleeve_at(g, t + dt, delta, &q.sx, &q.sy);
        out.push_back(q);
      }
  return out;
}

void expect_exact_equals_reference(const GearboxOptions& g, int wheel_positions) {
  const DenseCurve curve(g);
  const ExactSearch search = build_exact_search(g);
  const double lobe = kTwoPi / (g.sleeves - 1);
  int contacts = 0;
  for (const Query& q : queries(g, wheel_positions)) {
    const Reference ref = curve.deepest(q.sx, q.sy);
    SCOPED_TRACE(testing::Message() << "sleeve centre (" << q.sx << ", " << q.sy << "), t* "
                                    << ref.t << ", penetration " << ref.penetration);
    ASSERT_LT(ref.penetration, 2e-5);
    contacts += ref.penetration > 0.0;
    // No warm start (a new contact), the last step's parameter, a stale one, and one a lobe
    // away (what a search that jumped would hold): the same point each time.
    for (double warm : {kNone, ref.t + 3e-5, ref.t - 4e-3, ref.t + lobe, ref.t - lobe}) {
      const double w = std::isnan(warm) ? warm : std::fmod(warm + kTwoPi, kTwoPi);
      const ExactPoint p = deepest_point_exact(search, q.sx, q.sy, w);
      SCOPED_TRACE(testing::Message() << "warm start " << w);
      ASSERT_TRUE(p.searched);
      EXPECT_GE(p.t, 0.0);
      EXPECT_LT(p.t, kTwoPi);
      // Asked: 1e-9 rad and 1e-12 m. The search is exact to rounding: the reference's
      // bisection and eq. 1's rounding (1e-17 m) are what is left.
      EXPECT_NEAR(turn(p.t, ref.t), 0.0, 1e-13);
      EXPECT_NEAR(g.sleeve_radius - p.distance, ref.penetration, 1e-16);
      EXPECT_NEAR(p.nx, ref.nx, 1e-12);
      EXPECT_NEAR(p.ny, ref.ny, 1e-12);
      EXPECT_NEAR(std::hypot(p.x - q.sx, p.y - q.sy), p.distance, 1e-16);
      // 1/R: up to 150 1/m; it changes by at most 1e4 1/m per rad (at the inflections).
      EXPECT_NEAR(1.0 / p.radius, ref.curvature, 1e-9);
      EXPECT_LE(p.iterations, warm == ref.t + 3e-5 ? 3 : 8);
    }
  }
  EXPECT_GT(contacts, wheel_positions * 3);  // about half the sleeves press on
}

TEST(ExactContact, DeepestPointIsTheCurvesOnThePaperGearbox) {
  expect_exact_equals_reference(GearboxOptions{}, 40);
}

TEST(ExactContact, DeepestPointIsTheCurvesWithBacklash) {
  GearboxOptions g;
  g.backlash.equidistant = 2e-5;
  g.backlash.offset = 3e-5;
  expect_exact_equals_reference(g, 10);
}

// Beyond the coarse table's reach the search ends early: the continuous profile is then
// farther than q from the sleeve centre, as the brute force says.
TEST(ExactContact, OutOfReachIsOutOfContact) {
  const GearboxOptions g;
  const DenseCurve curve(g);
  const ExactSearch search = build_exact_search(g);
  EXPECT_GT(search.reach, 0.41543 / ExactSearch::kCoarsePoints);          // at least the mean arc
  EXPECT_LT(search.reach, 0.2233 * kTwoPi / ExactSearch::kCoarsePoints);  // |r'| <= 0.2233
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> angle(0.0, kTwoPi), gap(0.0, 2e-3);
  int far = 0;
  for (int i = 0; i < 200; ++i) {
    double sx, sy;
    sleeve_at(g, angle(rng), -gap(rng), &sx, &sy);
    const ExactPoint p = deepest_point_exact(search, sx, sy, kNone);
    const Reference ref = curve.deepest(sx, sy);
    if (p.searched) {
      EXPECT_NEAR(g.sleeve_radius - p.distance, ref.penetration, 1e-16);
    } else {
      ++far;
      EXPECT_LT(ref.penetration, -0.5 * search.reach);
      EXPECT_GT(p.distance, g.sleeve_radius + search.reach);
      EXPECT_EQ(p.iterations, 0);
    }
  }
  EXPECT_GT(far, 50);
}

// At fixed sleeve centres (deepest point t0, penetration delta by construction), the
// penetration of the nearest of N parametric points converges to the exact one from below,
// within what a sampled arc allows: the nearest point lies at most s/2 along the curve
// from t0 (s the arc of the cell holding t0), where the distance has risen by
// (s/2)^2 / (2 R*), 1/R* = 1/q + 1/R the second derivative of the distance in arc length
// (R signed; the sleeve-centre offset of delta/q adds below 0.1% at these penetrations).
TEST(ExactContact, DiscretizedPenetrationConvergesAtTheSampledArcBound) {
  const GearboxOptions g;
  const WheelGeometry w = wheel_geometry(g);
  const ExactSearch search = build_exact_search(g);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(0.0, kTwoPi), depth(0.0, 5e-7);
  struct Position {
    double t0, delta, sx, sy, inverse_r_star;
  };
  std::vector<Position> positions(8000);
  for (Position& p : positions) {
    p.t0 = angle(rng), p.delta = depth(rng);
    sleeve_at(g, p.t0, p.delta, &p.sx, &p.sy);
    p.inverse_r_star = 1.0 / g.sleeve_radius + 1.0 / curvature_radius_exact(w, p.t0);
    const ExactPoint e = deepest_point_exact(search, p.sx, p.sy, kNone);
    ASSERT_NEAR(turn(e.t, p.t0), 0.0, 1e-13);
    ASSERT_NEAR(g.sleeve_radius - e.distance, p.delta, 1e-16);
  }
  ProfileOptions options;
  options.discretization = Discretization::parametric;
  options.curvature = CurvatureMethod::analytic;
  std::vector<double> worst;  // largest error over the positions, per N [m]
  for (int n : {1000, 2000, 4000, 8000, 16000}) {
    SCOPED_TRACE(testing::Message() << "N = " << n);
    options.points = n;
    const WheelProfile profile = build_profile(g, options, 1.0);
    double largest = 0.0, tightest = 0.0;
    for (const Position& p : positions) {
      const double discrete =
          g.sleeve_radius - std::sqrt(nearest_point_brute(profile, p.sx, p.sy).distance2);
      const double error = p.delta - discrete;
      const int cell = static_cast<int>(p.t0 / (kTwoPi / n)) % n;
      const double arc = (cell + 1 < n ? profile.s[cell + 1] : profile.length) - profile.s[cell];
      const double bound = arc * arc / 8.0 * p.inverse_r_star;
      ASSERT_GE(error, -1e-17) << "t0 " << p.t0;  // no sample lies deeper than the curve
      ASSERT_LE(error, 1.002 * bound + 1e-17) << "t0 " << p.t0;
      largest = std::max(largest, error);
      tightest = std::max(tightest, error / bound);
    }
    EXPECT_GT(tightest, 0.95);  // the bound is reached: it is the sampled arc's error
    worst.push_back(largest);
  }
  // The largest error falls as N^-2: a quarter per doubling of N (3.91-4.10 here).
  for (size_t i = 1; i < worst.size(); ++i)
    EXPECT_NEAR(worst[i - 1] / worst[i], 4.0, 0.4) << "N doubled " << i << " times";
  // 5.8 um at N = 1000, deeper than the paper case's contacts (3.5 um): the depth of the
  // point-passing ripple.
  EXPECT_GT(worst[0], 3.5e-6);
}

}  // namespace
}  // namespace cyclo
