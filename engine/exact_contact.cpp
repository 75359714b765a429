#include "engine/exact_contact.h"

#include <algorithm>
#include <cmath>

#include "engine/detmath.h"

// Only basic IEEE-754 operations, std::sqrt and cyclo::dm below (MODEL.md §9).

namespace cyclo {

namespace {

constexpr double kTwoPi = 2.0 * dm::pi;

// The epitrochoid at t in the frame turned by t: P = e^{it} (A + e w), P' = i e^{it}
// (A + e z_k w), P'' = -e^{it} (A + e z_k^2 w), w = e^{i z_s t}. Dot and cross products do
// not see the turn, so only the sleeve centre c is turned, by -t.
struct Local {
  double st, ct;    // sin, cos of t
  double px, py;    // P - c [m]
  double d1x, d1y;  // P' [m/rad]
  double d2x, d2y;  // P'' [m/rad^2]
  double d3x, d3y;  // P''' [m/rad^3]
};

// (cos + i sin)^n, n >= 1, by binary powering: a few multiplications instead of a second
// sincos, within a few ulp of it.
void power(double c, double s, int n, double* cn, double* sn) {
  double wc = 1.0, ws = 0.0;
  while (true) {
    if (n & 1) {
      const double r = wc * c - ws * s;
      ws = wc * s + ws * c, wc = r;
    }
    n >>= 1;
    if (n == 0) break;
    const double r = c * c - s * s;
    s = 2.0 * c * s, c = r;
  }
  *cn = wc, *sn = ws;
}

// sin and cos of t + d from those of t, for |d| <= kSmallTurn: the Taylor series of sin d
// and cos d are exact to rounding there (next terms d^7/5040, d^8/40320 below 1e-21).
constexpr double kSmallTurn = 0x1p-10;
void turn(double d, double* s, double* c) {
  const double d2 = d * d;
  const double sd = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0)));
  const double cd = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0)));
  const double s0 = *s, c0 = *c;
  *s = s0 * cd + c0 * sd, *c = c0 * cd - s0 * sd;
}

// st, ct: sin and cos of t.
Local local(const WheelGeometry& w, double st, double ct, double sx, double sy) {
  Local l;
  l.st = st, l.ct = ct;
  double ss, cs;
  power(ct, st, w.z_s, &cs, &ss);
  const double A = w.pitch, e = w.e, ek = e * w.z_k, ekk = ek * w.z_k, ekkk = ekk * w.z_k;
  l.px = A + e * cs - (l.ct * sx + l.st * sy);
  l.py = e * ss - (l.ct * sy - l.st * sx);
  l.d1x = -ek * ss;
  l.d1y = A + ek * cs;
  l.d2x = -(A + ekk * cs);
  l.d2y = -ekk * ss;
  l.d3x = ekkk * ss;
  l.d3y = -(A + ekkk * cs);
  return l;
}

}  // namespace

ExactSearch build_exact_search(const GearboxOptions& g) {
  ProfileOptions p;
  p.discretization = Discretization::parametric;
  p.points = ExactSearch::kCoarsePoints;
  p.curvature = CurvatureMethod::analytic;
  ExactSearch s;
  s.coarse = build_profile(g, p, 1.0);  // its radii are not used
  s.geometry = s.coarse.geometry;
  s.sleeve_radius = g.sleeve_radius;
  s.index = build_profile_index(s.coarse);
  const int n = s.coarse.size();
  for (int i = 0; i < n; ++i) {
    const double next = i + 1 < n ? s.coarse.s[i + 1] : s.coarse.length;
    s.reach = std::max(s.reach, next - s.coarse.s[i]);
  }
  return s;
}

ExactPoint deepest_point_exact(const ExactSearch& s, double sx, double sy, double warm_start) {
  constexpr int n = ExactSearch::kCoarsePoints;
  const WheelGeometry& w = s.geometry;
  const bool warm = warm_start >= 0.0;  // false for NaN
  const int hint = warm ? static_cast<int>(warm_start * (n / kTwoPi) + 0.5) % n : -1;
  const NearestPoint nearest = nearest_point_window(s.coarse, s.index, sx, sy, hint);
  ExactPoint out;
  // The continuous minimum is within half a coarse arc of the nearest coarse point, so
  // beyond q + reach (twice that) the sleeve cannot touch.
  const double reach = s.sleeve_radius + s.reach;
  if (nearest.distance2 > reach * reach) {
    out.distance = std::sqrt(nearest.distance2);
    return out;
  }

  // Newton on h = (P - c).P' in the lobe around the coarse point, h < 0 left of its zero:
  // h' = |P'|^2 + (P - c).P'', h'' = 3 P'.P'' + (P - c).P'''.
  const double tc = s.coarse.t[nearest.index], half_lobe = dm::pi / w.z_s;
  double a = tc - half_lobe, b = tc + half_lobe;
  double t = tc;
  if (warm) {
    double t0 = warm_start;  // the same turn as tc
    if (tc - t0 > dm::pi) t0 += kTwoPi;
    if (t0 - tc > dm::pi) t0 -= kTwoPi;
    if (t0 > a && t0 < b) t = t0;
  }
  double st, ct;
  dm::sincos(t, &st, &ct);
  Local l;
  double last_step = 0.0;  // the converged iterate's own step, taken below by Taylor
  while (true) {
    l = local(w, st, ct, sx, sy);
    ++out.iterations;
    const double h = l.px * l.d1x + l.py * l.d1y;
    const double dh = l.d1x * l.d1x + l.d1y * l.d1y + l.px * l.d2x + l.py * l.d2y;
    (h < 0.0 ? a : b) = t;
    const double ddh = 3.0 * (l.d1x * l.d2x + l.d1y * l.d2y) + l.px * l.d3x + l.py * l.d3y;
    // Newton's step h/h' with Halley's correction, 1/(1 - h h''/(2 h'^2)), where that is
    // small (cubic convergence): num/den, den > 0 where h' > 0.
    const double dh2 = dh * dh, bend = 0.5 * h * ddh;
    const bool halley = std::abs(bend) < 0.5 * dh2;
    const double num = halley ? h * dh : h, den = halley ? dh2 - bend : dh;
    if (dh > 0.0 && std::abs(num) <= ExactSearch::kParameterTolerance * den) {
      last_step = num / den;
      break;
    }
    if (out.iterations == ExactSearch::kMaxIterations) break;
    double next = t - num / den;
    if (!(dh > 0.0 && next > a && next < b)) next = 0.5 * (a + b);  // bisection
    if (next == t) break;  // the bracket holds no double between a and b
    if (std::abs(next - t) <= kSmallTurn) {
      turn(next - t, &st, &ct);
    } else {
      dm::sincos(next, &st, &ct);
    }
    t = next;
  }

  // The last step, below kParameterTolerance, by the Taylor series of P - c, P' and P''
  // in the last iterate's frame (the next terms are below 1e-20 m): t is then within
  // rounding of the zero of h (Halley's error after such a step is 1e-27 rad).
  const double tau = -last_step;
  l.px += tau * l.d1x, l.py += tau * l.d1y;
  l.d1x += tau * l.d2x, l.d1y += tau * l.d2y;
  l.d2x += tau * l.d3x, l.d2y += tau * l.d3y;
  t += tau;

  // Eq. 1 at t: r = P - (q + dq) n, n = (P'_y, -P'_x) / |P'| the outward normal. P - c
  // lies along n to rounding there (its part along P' is |P'| times the rounding of t,
  // 1e-16 m), so |r - c| = q + dq - (P - c).n and r - c points along -n to rounding: no
  // second square root. Then back from the last iterate's frame to the wheel's.
  const double speed2 = l.d1x * l.d1x + l.d1y * l.d1y, speed = std::sqrt(speed2);
  const double inverse = 1.0 / speed;
  const double nx = l.d1y * inverse, ny = -l.d1x * inverse;
  const double rx = l.px - w.offset * nx, ry = l.py - w.offset * ny;  // r - c
  out.searched = true;
  out.distance = w.offset - (l.px * nx + l.py * ny);
  out.x = sx + (l.ct * rx - l.st * ry), out.y = sy + (l.st * rx + l.ct * ry);
  out.nx = l.st * ny - l.ct * nx, out.ny = -(l.st * nx + l.ct * ny);
  out.radius = speed2 * speed / (l.d1x * l.d2y - l.d1y * l.d2x) - w.offset;
  out.t = t < 0.0 ? t + kTwoPi : (t >= kTwoPi ? t - kTwoPi : t);
  return out;
}

}  // namespace cyclo
