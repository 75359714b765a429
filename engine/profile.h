// The cycloidal wheel profile (eq. 1), its discretization (eqs. 8-15, MODEL.md §2) and
// the curvature radius at each point (eqs. 3-7 and 17-19, MODEL.md §3).
//
// All coordinates are in the wheel's own frame, metres; t is the parameter of eq. 1 in
// [0, 2 pi). The curve runs counter-clockwise, so a positive radius is convex and a
// negative one concave (a lobe's pit).
#pragma once

#include <vector>

#include "engine/case.h"

namespace cyclo {

// Eq. 1 with the backlash modifications of MODEL.md §1 applied.
struct WheelGeometry {
  double e;       // eccentricity [m]
  int z_k;        // external sleeves
  int z_s;        // lobes, z_k - 1
  double pitch;   // first-term radius of eq. 1: R_p - dRp = e z_k / m' [m]
  double m;       // short-width coefficient m' = e z_k / (R_p - dRp)
  double offset;  // q + dq [m], the offset of the sleeve-centre epitrochoid
};
WheelGeometry wheel_geometry(const GearboxOptions& g);

// A point of the continuous curve with its exact first and second derivatives in t.
struct CurvePoint {
  double x, y;      // [m]
  double dx, dy;    // [m/rad]
  double ddx, ddy;  // [m/rad^2]
};
CurvePoint curve_point(const WheelGeometry& w, double t);

// Signed curvature radius of eq. 3 from derivatives (unbounded) [m].
double curvature_radius(double dx, double dy, double ddx, double ddy);
// Eq. 3 with the exact derivatives of eq. 1.
double curvature_radius_exact(const WheelGeometry& w, double t);
// Eq. 3 with the central differences of eqs. 4-7, step h [rad], in double or with eqs. 1 and
// 4-7 all in single precision, t +- h included (Fortran's default REAL; MODEL.md §3).
double curvature_radius_fd(const WheelGeometry& w, double t, double h, Precision precision);
// Eqs. 17-19: radius of the circle through three consecutive points, signed: negative when
// the centre lies on the outer (right-hand) side of the counter-clockwise curve. single: the
// points rounded to float, the solve and the side test in float (MODEL.md §3, §10).
double curvature_radius_circle3(double x0, double y0, double x1, double y1, double x2, double y2,
                                Precision precision);
// |R| bounded by r_max, sign kept (MODEL.md §3).
double bound_radius(double R, double r_max);

// The discretized profile: structure of arrays, one entry per point i = 0..N-1.
struct WheelProfile {
  WheelGeometry geometry;
  std::vector<double> t;        // (N) rad
  std::vector<double> x, y;     // (N) m
  std::vector<double> s;        // (N) m, arc length from t = 0 (exact derivatives)
  std::vector<double> R;        // (N) m, chosen method, bounded by r_max, signed
  std::vector<double> R_exact;  // (N) m, analytic, unbounded
  std::vector<char> bounded;    // (N) 1 where |R| was bounded to r_max
  double length = 0.0;          // m, of the closed curve (exact derivatives)
  int size() const { return static_cast<int>(t.size()); }
};
// r_max is the stiffness.r_max bound on |R|.
WheelProfile build_profile(const GearboxOptions& g, const ProfileOptions& p, double r_max);

// What `cyclo profile` reports on stderr.
struct ProfileSummary {
  int points = 0;
  double length = 0.0;           // m
  double spacing_min = 0.0;      // m, shortest chord between neighbours (closing chord too)
  double spacing_max = 0.0;      // m
  double concave_share = 0.0;    // share of points with R < 0
  int bounded_points = 0;        // points whose |R| was bounded
  int wrong_sign = 0;            // points whose R is concave where R_exact is convex, or back
};
ProfileSummary summarize(const WheelProfile& profile);

}  // namespace cyclo
