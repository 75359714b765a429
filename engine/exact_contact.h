// contact.search: exact (MODEL.md §4): the deepest point of the continuous wheel profile of
// eq. 1 inside an external sleeve, found by Newton's method on the profile parameter.
//
// Design note. Eq. 1 is the inner offset by q + dq of the epitrochoid
// P(t) = A e^{it} + e e^{i z_k t} (A = R_p - dRp): r(t) = P(t) - (q + dq) n(t), n the
// outward unit normal of P. Offset curves share their normals, and r' = (1 - (q + dq)
// kappa_P) P' with a positive factor (no undercut), so g(t) = (r - c).r' and
// h(t) = (P - c).P' have the same zeros and signs: Newton runs on h, which needs no atan
// and is nearly linear around its zero (h' = |P'|^2 + (P - c).P'', |P - c| micrometres),
// where g' = |r'|^2 (1 + d/R) falls to 0.085 |r'|^2 in the pits. Halley's correction (h''
// as well: cubic convergence) makes two iterates the rule from a warm start, where plain
// Newton takes three. An iterate costs one dm::sincos (of t; e^{i z_s t} is its z_s-th
// power, a few multiplications) or none (a step below 2^-10 rad turns the last sin and cos
// by the Taylor series of the step, exact to rounding there). The last iterate's own step,
// below kParameterTolerance, is taken by the Taylor series of P and its derivatives, which
// leaves the parameter within rounding of the zero; the penetration q - |r - c|, the
// contact point, the normal (from c to r) and the curvature radius R = R_P - (q + dq) are
// those of that point.
//
// Where to look. A coarse table (kCoarsePoints parametric points of eq. 1, a fixed number,
// so that profile.points never enters) and its window search give the nearest coarse point,
// walking from the warm start (the pair's parameter at the last accepted step) or, for a
// pair not followed, from the table's bins. The continuous minimum lies within half a
// coarse arc of it, so a sleeve centre farther than q + one arc from it cannot touch (no
// Newton). Else Newton is bracketed by the lobe centred on the coarse point
// (t_c +- pi/z_s), where |P - c| has one minimum while the gap is below the epitrochoid's
// smallest concave radius (0.56 mm for the paper's gearbox; the reach is 0.34 mm): a step
// that would leave the bracket is a bisection instead, so the search cannot leave the lobe
// that the coarse table found, whatever the warm start.
#pragma once

#include "engine/contact.h"
#include "engine/profile.h"

namespace cyclo {

struct ExactSearch {
  static constexpr int kCoarsePoints = 4096;
  static constexpr double kParameterTolerance = 1e-10;  // [rad] last step; 2e-11 m along r
  static constexpr int kMaxIterations = 100;            // bisection alone needs about 40

  WheelGeometry geometry;
  double sleeve_radius = 0.0;  // q [m]
  WheelProfile coarse;         // kCoarsePoints parametric points, t_i = 2 pi i / kCoarsePoints
  ProfileIndex index;          // start points of the coarse window search
  double reach = 0.0;          // [m] the longest arc between coarse neighbours
};
ExactSearch build_exact_search(const GearboxOptions& g);

struct ExactPoint {
  bool searched = false;      // Newton ran: the sleeve was within reach
  double t = 0.0;             // [rad] parameter of the deepest point, in [0, 2 pi)
  double x = 0.0, y = 0.0;    // [m] r(t), wheel frame
  double nx = 0.0, ny = 0.0;  // unit normal from the sleeve centre c to r(t), wheel frame
  double distance = 0.0;      // [m] |r(t) - c|; not searched: a coarse distance above q + reach
  double radius = 0.0;        // [m] signed curvature radius of eq. 1 at t, unbounded
  int iterations = 0;         // Newton iterates evaluated
};

// The point of the continuous profile nearest to the sleeve centre (sx, sy) (wheel frame
// [m]): warm_start is the parameter [rad] of the pair's last accepted search, or negative
// (or NaN) for none.
ExactPoint deepest_point_exact(const ExactSearch& search, double sx, double sy, double warm_start);

}  // namespace cyclo
