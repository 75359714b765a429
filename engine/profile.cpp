#include "engine/profile.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "engine/detmath.h"

// Only basic IEEE-754 operations, std::sqrt and cyclo::dm below: every number here is
// bit-identical on every x86-64 machine (MODEL.md §9).

namespace cyclo {

WheelGeometry wheel_geometry(const GearboxOptions& g) {
  const int z_k = g.sleeves;
  const double e_z_k = g.eccentricity * z_k;
  const double pitch = e_z_k / g.short_width - g.backlash.offset;  // R_p - dRp
  return {.e = g.eccentricity,
          .z_k = z_k,
          .z_s = z_k - 1,
          .pitch = pitch,
          .m = e_z_k / pitch,
          .offset = g.sleeve_radius + g.backlash.equidistant};
}

namespace {

constexpr double two_pi = 2.0 * dm::pi;

// The trigonometric values of eq. 1 at t; phi = t + gamma.
struct Eq1Angles {
  double st, ct;  // sin, cos of t
  double sk, ck;  // of z_k t
  double ss, cs;  // of z_s t
  double sp, cp;  // of phi
};

Eq1Angles eq1_angles(const WheelGeometry& w, double t) {
  Eq1Angles a;
  dm::sincos(t, &a.st, &a.ct);
  dm::sincos(w.z_k * t, &a.sk, &a.ck);
  dm::sincos(w.z_s * t, &a.ss, &a.cs);
  const double gamma = dm::atan(a.ss / (1.0 / w.m + a.cs));
  dm::sincos(t + gamma, &a.sp, &a.cp);
  return a;
}

struct Point {
  double x, y;
};

// Eq. 1; curve_point() gives the same bits for x and y.
Point eq1_point(const WheelGeometry& w, const Eq1Angles& a) {
  return {w.pitch * a.ct + w.e * a.ck - w.offset * a.cp,
          w.pitch * a.st + w.e * a.sk - w.offset * a.sp};
}

Point eq1_point(const WheelGeometry& w, double t) {
  return eq1_point(w, eq1_angles(w, t));
}

struct Derivatives {
  double dx, dy, ddx, ddy;
};

// Eqs. 4-7 in double: x(t), x(t +- h) from eq. 1, their central differences; c is x(t).
Derivatives central_differences(const WheelGeometry& w, double t, double h, Point c) {
  const Point m = eq1_point(w, t - h), p = eq1_point(w, t + h);
  return {(p.x - m.x) / (2.0 * h), (p.y - m.y) / (2.0 * h), (p.x - 2.0 * c.x + m.x) / (h * h),
          (p.y - 2.0 * c.y + m.y) / (h * h)};
}

Derivatives central_differences(const WheelGeometry& w, double t, double h) {
  return central_differences(w, t, h, eq1_point(w, t));
}

// Eqs. 1 and 4-7 all in float, as the paper's Fortran with default REAL computes them
// (MODEL.md §3, §10): the parameter t +- h, the trigonometric terms (float(dm::f(double))),
// eq. 1's sums and the differences. Eq. 3 then takes the rounded derivatives in double.
float fsin(float x) { return static_cast<float>(dm::sin(x)); }
float fcos(float x) { return static_cast<float>(dm::cos(x)); }
float fatan(float x) { return static_cast<float>(dm::atan(x)); }

struct FloatPoint {
  float x, y;
};

FloatPoint eq1_point_float(const WheelGeometry& w, float t) {
  const float pitch = static_cast<float>(w.pitch), e = static_cast<float>(w.e);
  const float offset = static_cast<float>(w.offset), m = static_cast<float>(w.m);
  const float zs_t = static_cast<float>(w.z_s) * t, zk_t = static_cast<float>(w.z_k) * t;
  const float gamma = fatan(fsin(zs_t) / (1.0f / m + fcos(zs_t)));
  const float phi = t + gamma;
  return {pitch * fcos(t) + e * fcos(zk_t) - offset * fcos(phi),
          pitch * fsin(t) + e * fsin(zk_t) - offset * fsin(phi)};
}

Derivatives central_differences_float(const WheelGeometry& w, double t, double h) {
  const float tf = static_cast<float>(t), hf = static_cast<float>(h);
  const FloatPoint m = eq1_point_float(w, tf - hf), c = eq1_point_float(w, tf),
                   p = eq1_point_float(w, tf + hf);
  return {(p.x - m.x) / (2.0f * hf), (p.y - m.y) / (2.0f * hf),
          (p.x - 2.0f * c.x + m.x) / (hf * hf), (p.y - 2.0f * c.y + m.y) / (hf * hf)};
}

Derivatives fd_derivatives(const WheelGeometry& w, double t, double h, Precision precision) {
  return precision == Precision::single ? central_differences_float(w, t, h)
                                        : central_differences(w, t, h);
}

double speed(double dx, double dy) {
  return std::sqrt(dx * dx + dy * dy);
}
double speed(const CurvePoint& c) {
  return speed(c.dx, c.dy);
}
// |kappa| |W'|: the integrand of the total absolute curvature over t.
double turning_rate(const CurvePoint& c) {
  return std::abs(c.dx * c.ddy - c.dy * c.ddx) / (c.dx * c.dx + c.dy * c.dy);
}

// Cumulative trapezoid rule (eq. 8) of a positive integrand f of the curve's shape. Every
// lobe is alike (f has period 2 pi / z_s), so one lobe is tabulated, on 2^14 cells; the
// integral from 0 to t is whole lobes, the table up to t's cell and one trapezoid step over
// the rest of that cell (no interpolation). Its error is the table's: on the paper profile
// with exact derivatives below 4e-10 m at every t (checked in tests/test_profile.cpp), a
// tenth of the arc that tol = 1e-7 moves (tol times the speed, at least 3.5e-9 m); the
// total L is exact to rounding (the trapezoid rule of a smooth periodic function).
class ArcTable {
 public:
  static constexpr int cells = 1 << 14;  // per lobe

  template <class F>
  ArcTable(F&& f, int lobes)
      : lobes_(lobes),
        period_(two_pi / lobes),
        dt_(period_ / cells),
        f_(cells + 1),
        cum_(cells + 1) {
    for (int j = 0; j <= cells; ++j) f_[j] = f(j * dt_);
    for (int j = 0; j < cells; ++j) cum_[j + 1] = cum_[j] + 0.5 * dt_ * (f_[j] + f_[j + 1]);
  }

  double total() const { return lobes_ * lobe(); }

  // Integral from 0 to t in [0, 2 pi]; f_t = f(t).
  double to(double t, double f_t) const {
    const int k = std::clamp(static_cast<int>(t / period_), 0, lobes_ - 1);
    const double tau = t - k * period_;
    const int j = std::clamp(static_cast<int>(tau / dt_), 0, cells - 1);
    return k * lobe() + in_cell(j, tau, f_t);
  }

  // f at the centres of the table's cells, as bisect() needs them: computed on first use.
  // Every lobe's bisections run in the first lobe, so at N = 64 000 points each centre
  // serves about 4 of them (16 384 cells a lobe): the same bits, a quarter of the work.
  struct CentreCache {
    std::vector<double> f = std::vector<double>(cells);
    std::vector<char> known = std::vector<char>(cells);
  };

  // Eqs. 11-15: t where the integral from 0 reaches `target` (< total). The bracket (a, b)
  // starts as the whole lobe holding the target, so that tol alone decides where halving
  // stops. Its first 14 halvings end in the table cell holding the target, found at once
  // by a search of the table when tol asks for more. Eq. 14 reduces to "b = f when the
  // arc at f exceeds the target, else a = f", as the arc at a stays below it.
  template <class F>
  double bisect(F&& f, double target, double tol, CentreCache& centres) const {
    const int k = std::min(static_cast<int>(target / lobe()), lobes_ - 1);
    const double rest = target - k * lobe();
    double a = 0, b = period_;
    int cell = -1;  // the table cell (a, b) is, until the first halving
    if (0.5 * dt_ >= tol) {
      const auto above = std::upper_bound(cum_.begin(), cum_.end() - 1, rest);
      cell = std::max(static_cast<int>(above - cum_.begin()) - 1, 0);  // rest >= -0
      a = cell * dt_, b = (cell + 1) * dt_;
    }
    while (0.5 * (b - a) >= tol) {
      const double mid = 0.5 * (a + b);
      if (mid == a || mid == b) break;  // a and b adjacent doubles: no finer t exists
      const int j = std::clamp(static_cast<int>(mid / dt_), 0, cells - 1);
      double f_mid;
      if (cell >= 0) {
        if (!centres.known[cell]) centres.f[cell] = f(mid), centres.known[cell] = 1;
        f_mid = centres.f[cell];
        cell = -1;
      } else {
        f_mid = f(mid);
      }
      (in_cell(j, mid, f_mid) > rest ? b : a) = mid;
    }
    return k * period_ + 0.5 * (a + b);
  }

 private:
  double lobe() const { return cum_[cells]; }
  // Integral from 0 to tau in cell j of the first lobe; f_tau = f(tau).
  double in_cell(int j, double tau, double f_tau) const {
    return cum_[j] + 0.5 * (tau - j * dt_) * (f_[j] + f_tau);
  }

  int lobes_;
  double period_, dt_;
  std::vector<double> f_;    // integrand at the grid points j dt, j = 0..cells
  std::vector<double> cum_;  // integral from 0 to j dt
};

// t_0 = 0 and t_i at the absolute integral i total/N (MODEL.md §2).
template <class F>
std::vector<double> equal_increments(const ArcTable& table, F&& f, int n, double tol) {
  std::vector<double> t(n, 0.0);
  ArcTable::CentreCache centres;
  for (int i = 1; i < n; ++i) t[i] = table.bisect(f, i * table.total() / n, tol, centres);
  return t;
}

std::vector<double> parametric(int n) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = two_pi * i / n;
  return t;
}

// Equal arcs of eq. 8 with the derivatives of the curvature method (MODEL.md §2).
std::vector<double> arc_length(const WheelGeometry& w, const ProfileOptions& p,
                               const ArcTable& exact) {
  if (p.curvature != CurvatureMethod::fd) {
    auto exact_speed = [&](double t) { return speed(curve_point(w, t)); };
    return equal_increments(exact, exact_speed, p.points, p.bisection_tol);
  }
  auto fd_speed = [&](double t) {
    const Derivatives d = fd_derivatives(w, t, p.fd_step, p.fd_precision);
    return speed(d.dx, d.dy);
  };
  return equal_increments(ArcTable(fd_speed, w.z_s), fd_speed, p.points, p.bisection_tol);
}

// Equal increments of the integral of (1 + |kappa|/mean|kappa|) ds, exact curvature; the
// mean is over arc length: the total absolute curvature over L.
std::vector<double> adaptive(const WheelGeometry& w, const ProfileOptions& p,
                             const ArcTable& exact) {
  const ArcTable kappa([&](double t) { return turning_rate(curve_point(w, t)); }, w.z_s);
  const double weight = exact.total() / kappa.total();  // 1 / mean|kappa|
  auto density = [&](double t) {
    const CurvePoint c = curve_point(w, t);
    return speed(c) + weight * turning_rate(c);
  };
  return equal_increments(ArcTable(density, w.z_s), density, p.points, p.bisection_tol);
}

std::vector<double> parameters(const WheelGeometry& w, const ProfileOptions& p,
                               const ArcTable& exact) {
  switch (p.discretization) {
    case Discretization::parametric:
      return parametric(p.points);
    case Discretization::arc_length:
      return arc_length(w, p, exact);
    case Discretization::adaptive:
      return adaptive(w, p, exact);
  }
  return {};
}

double method_radius(const WheelProfile& out, const ProfileOptions& p, int i) {
  const int n = out.size();
  switch (p.curvature) {
    case CurvatureMethod::analytic:
      return out.R_exact[i];
    case CurvatureMethod::fd: {
      if (p.fd_precision == Precision::single)
        return curvature_radius_fd(out.geometry, out.t[i], p.fd_step, p.fd_precision);
      // x(t_i) is eq. 1's point, computed already (the same bits).
      const Derivatives d =
          central_differences(out.geometry, out.t[i], p.fd_step, {out.x[i], out.y[i]});
      return curvature_radius(d.dx, d.dy, d.ddx, d.ddy);
    }
    case CurvatureMethod::circle3: {
      const int prev = (i + n - 1) % n, next = (i + 1) % n;
      return curvature_radius_circle3(out.x[prev], out.y[prev], out.x[i], out.y[i], out.x[next],
                                      out.y[next], p.circle3_precision);
    }
  }
  return 0.0;
}

// Gauss elimination with partial pivoting of the augmented 3x3 system m (as the paper's
// Fortran), in Real arithmetic; false when it is singular.
template <class Real>
bool gauss_solve(Real m[3][4], Real x[3]) {
  for (int col = 0; col < 3; ++col) {
    int pivot = col;
    for (int r = col + 1; r < 3; ++r) {
      if (std::abs(m[r][col]) > std::abs(m[pivot][col])) pivot = r;
    }
    if (m[pivot][col] == Real(0)) return false;
    std::swap(m[col], m[pivot]);
    for (int r = col + 1; r < 3; ++r) {
      const Real f = m[r][col] / m[col][col];
      for (int k = col; k < 4; ++k) m[r][k] -= f * m[col][k];
    }
  }
  for (int r = 2; r >= 0; --r) {
    Real sum = m[r][3];
    for (int k = r + 1; k < 3; ++k) sum -= m[r][k] * x[k];
    x[r] = sum / m[r][r];
  }
  return true;
}

// Eqs. 17-19 and the side test in Real arithmetic on the points rounded to Real.
template <class Real>
double circle3(double x0d, double y0d, double x1d, double y1d, double x2d, double y2d) {
  const Real x0 = static_cast<Real>(x0d), y0 = static_cast<Real>(y0d);
  const Real x1 = static_cast<Real>(x1d), y1 = static_cast<Real>(y1d);
  const Real x2 = static_cast<Real>(x2d), y2 = static_cast<Real>(y2d);
  // Eq. 18 as written, in absolute coordinates.
  Real m[3][4] = {{2 * x0, 2 * y0, 1, -(x0 * x0 + y0 * y0)},
                  {2 * x1, 2 * y1, 1, -(x1 * x1 + y1 * y1)},
                  {2 * x2, 2 * y2, 1, -(x2 * x2 + y2 * y2)}};
  Real abc[3];
  if (!gauss_solve(m, abc)) return std::numeric_limits<double>::infinity();  // collinear
  // Eq. 19; the centre on the right of the chord 0 -> 2 means a concave (negative) radius.
  const Real xc = -abc[0], yc = -abc[1];
  const Real r = std::sqrt(std::max(Real(0), xc * xc + yc * yc - abc[2]));
  const Real side = (x2 - x0) * (yc - y1) - (y2 - y0) * (xc - x1);
  return side < Real(0) ? -static_cast<double>(r) : static_cast<double>(r);
}

}  // namespace

CurvePoint curve_point(const WheelGeometry& w, double t) {
  const Eq1Angles a = eq1_angles(w, t);
  const Point p = eq1_point(w, a);
  // phi = t + gamma; with c = 1/m and theta = z_s t:
  // gamma' = z_s (1 + c cos theta) / D, gamma'' = z_s^2 c (1 - c^2) sin theta / D^2,
  // D = 1 + c^2 + 2 c cos theta.
  const double c = 1.0 / w.m;
  const double D = 1.0 + c * c + 2.0 * c * a.cs;
  const double dphi = 1.0 + w.z_s * (1.0 + c * a.cs) / D;
  const double ddphi = w.z_s * w.z_s * c * (1.0 - c * c) * a.ss / (D * D);
  const double ek = w.e * w.z_k, ekk = ek * w.z_k, q = w.offset;
  return {p.x,
          p.y,
          -w.pitch * a.st - ek * a.sk + q * dphi * a.sp,
          w.pitch * a.ct + ek * a.ck - q * dphi * a.cp,
          -w.pitch * a.ct - ekk * a.ck + q * (ddphi * a.sp + dphi * dphi * a.cp),
          -w.pitch * a.st - ekk * a.sk + q * (dphi * dphi * a.sp - ddphi * a.cp)};
}

double curvature_radius(double dx, double dy, double ddx, double ddy) {
  const double v2 = dx * dx + dy * dy;
  return v2 * std::sqrt(v2) / (dx * ddy - dy * ddx);
}

double curvature_radius_exact(const WheelGeometry& w, double t) {
  const CurvePoint c = curve_point(w, t);
  return curvature_radius(c.dx, c.dy, c.ddx, c.ddy);
}

double curvature_radius_fd(const WheelGeometry& w, double t, double h, Precision precision) {
  const Derivatives d = fd_derivatives(w, t, h, precision);
  return curvature_radius(d.dx, d.dy, d.ddx, d.ddy);
}

double curvature_radius_circle3(double x0, double y0, double x1, double y1, double x2, double y2,
                                Precision precision) {
  return precision == Precision::single ? circle3<float>(x0, y0, x1, y1, x2, y2)
                                        : circle3<double>(x0, y0, x1, y1, x2, y2);
}

double bound_radius(double R, double r_max) {
  return std::abs(R) > r_max ? std::copysign(r_max, R) : R;
}

WheelProfile build_profile(const GearboxOptions& g, const ProfileOptions& p, double r_max) {
  WheelProfile out;
  out.geometry = wheel_geometry(g);
  const WheelGeometry& w = out.geometry;
  auto exact_speed = [&](double t) { return speed(curve_point(w, t)); };
  const ArcTable exact(exact_speed, w.z_s);
  out.t = parameters(w, p, exact);
  out.length = exact.total();
  const int n = out.size();
  out.x.resize(n), out.y.resize(n), out.s.resize(n), out.R_exact.resize(n);
  for (int i = 0; i < n; ++i) {
    const CurvePoint c = curve_point(w, out.t[i]);
    out.x[i] = c.x, out.y[i] = c.y;
    out.s[i] = exact.to(out.t[i], speed(c));
    out.R_exact[i] = curvature_radius(c.dx, c.dy, c.ddx, c.ddy);
  }
  out.R.resize(n), out.bounded.resize(n);
  for (int i = 0; i < n; ++i) {
    const double R = method_radius(out, p, i);
    out.R[i] = bound_radius(R, r_max);
    out.bounded[i] = out.R[i] != R;
  }
  return out;
}

ProfileSummary summarize(const WheelProfile& profile) {
  ProfileSummary sum;
  const int n = profile.size();
  sum.points = n;
  sum.length = profile.length;
  sum.spacing_min = std::numeric_limits<double>::infinity();
  int concave = 0;
  for (int i = 0; i < n; ++i) {
    const int next = (i + 1) % n;
    const double chord = speed(profile.x[next] - profile.x[i], profile.y[next] - profile.y[i]);
    sum.spacing_min = std::min(sum.spacing_min, chord);
    sum.spacing_max = std::max(sum.spacing_max, chord);
    concave += profile.R[i] < 0.0;
    sum.bounded_points += profile.bounded[i];
    sum.wrong_sign += (profile.R[i] < 0.0) != (profile.R_exact[i] < 0.0);
  }
  sum.concave_share = n > 0 ? static_cast<double>(concave) / n : 0.0;
  return sum;
}

double undercut_limit(const GearboxOptions& g) {
  // The epitrochoid A e^{it} + E/z_k e^{i z_k t} (E = e z_k) has the radius
  // R(u) = (a + b u)^{3/2} / (c + d u) with u = cos(z_s t): |P'|^2 = a + b u and
  // P' x P'' = c + d u. On the convex range (c + d u > 0) dR/du has the sign of
  // b d u / 2 + 3 b c / 2 - a d, increasing in u: R falls to one minimum, at u* clamped
  // to [-1, 1] (u* lies right of the pole, where dR/du < 0). Exact, no search needed.
  const WheelGeometry w = wheel_geometry(g);
  const double A = w.pitch, E = w.e * w.z_k;
  const double a = A * A + E * E, b = 2.0 * A * E;
  const double c = A * A + E * E * w.z_k, d = A * E * (w.z_k + 1);
  const double u = std::clamp((2.0 * a * d - 3.0 * b * c) / (b * d), -1.0, 1.0);
  const double v2 = a + b * u;
  return v2 * std::sqrt(v2) / (c + d * u);
}

}  // namespace cyclo
